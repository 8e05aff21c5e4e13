//! Headless Chromium for the pages' tests: found ([`find`]; Debian's
//! `chromium`, which `.ci/run` installs when it can, or the program
//! `WALKERTRACK_CHROMIUM` names), started with the arguments every test
//! needs ([`headless_args`]), either to print a page's DOM once it settled
//! ([`dump_dom`]) or to be driven over the DevTools protocol as a hand
//! would ([`Browser`], [`Cdp`]: `--remote-debugging-port=0`, the port read
//! from `DevToolsActivePort`, the protocol on a WebSocket).
//!
//! Every browser started here is killed when its test ends, passing or
//! failing, or once its time is up: a browser that hangs never hangs the
//! suite.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tungstenite::protocol::Role;
use tungstenite::{Message, WebSocket};

/// What a test prints when it is skipped for want of a browser.
pub const SKIPPED: &str =
    "skipped: no chromium on this machine (apt-get install chromium, or set WALKERTRACK_CHROMIUM)";

/// The browser: `WALKERTRACK_CHROMIUM`, else the first of `chromium`,
/// `chromium-browser`, `google-chrome` on the `PATH`; `None` without one.
pub fn find() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("WALKERTRACK_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let paths = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&paths).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// The arguments of every headless run, with `profile` as the user data
/// folder (one per run: Chromium locks it): no sandbox (CI runs as root),
/// no GPU, nothing fetched from the network behind the test's back.
pub fn headless_args(profile: &Path) -> Vec<String> {
    [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(std::iter::once(format!("--user-data-dir={}", profile.display())))
    .collect()
}

/// Runs `browser` headless on `url` with `extra` arguments and prints the
/// DOM once the page settled (`--dump-dom`), killed after `limit`: the DOM
/// and what Chromium logged.
pub fn dump_dom(
    browser: &Path,
    url: &str,
    profile: &Path,
    extra: &[&str],
    limit: Duration,
) -> (String, String) {
    let child = Command::new(browser)
        .args(headless_args(profile))
        .args(extra)
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    let id = child.id();
    let (done, wait) = std::sync::mpsc::channel::<()>();
    let watchdog = std::thread::spawn(move || {
        if wait.recv_timeout(limit).is_err() {
            let _ = Command::new("kill").arg(id.to_string()).status();
        }
    });
    let output = child.wait_with_output().expect("chromium ran");
    let _ = done.send(());
    let _ = watchdog.join();
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// Chromium headless with its DevTools port open; killed when dropped, so
/// a failing test leaves no browser behind.
pub struct Browser {
    child: Child,
    profile: PathBuf,
}

impl Browser {
    /// Starts `browser` on a blank page with `profile` and `extra` arguments.
    pub fn launch(browser: &Path, profile: &Path, extra: &[&str]) -> Self {
        let child = Command::new(browser)
            .args(headless_args(profile))
            .args(extra)
            .args(["--remote-debugging-port=0", "about:blank"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("chromium starts");
        Self {
            child,
            profile: profile.to_path_buf(),
        }
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A DevTools connection to one new page (a flattened session on the
/// browser's socket); the events that came while waiting for answers are
/// kept in `events`.
pub struct Cdp {
    socket: WebSocket<TcpStream>,
    session: Option<String>,
    next_id: u64,
    /// The protocol's events so far (console messages, exceptions, ...).
    pub events: Vec<Value>,
}

impl Cdp {
    /// Connects to `browser` and opens a page on `about:blank`.
    pub fn connect(browser: &Browser) -> Cdp {
        // Chromium writes the port and the browser's path once it listens.
        let file = browser.profile.join("DevToolsActivePort");
        let start = Instant::now();
        let text = loop {
            if let Ok(text) = std::fs::read_to_string(&file) {
                if text.lines().count() >= 2 {
                    break text;
                }
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "chromium (pid {}) never wrote {}",
                browser.child.id(),
                file.display()
            );
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut lines = text.lines();
        let port: u16 = lines.next().unwrap().trim().parse().unwrap();
        let path = lines.next().unwrap().trim().to_string();
        let mut stream = TcpStream::connect(("127.0.0.1", port)).unwrap();
        stream.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        let request = format!(
            "GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
             Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n"
        );
        stream.write_all(request.as_bytes()).unwrap();
        let mut head = Vec::new();
        let mut byte = [0u8];
        while !head.ends_with(b"\r\n\r\n") {
            stream.read_exact(&mut byte).unwrap();
            head.push(byte[0]);
        }
        assert!(
            head.starts_with(b"HTTP/1.1 101"),
            "{}",
            String::from_utf8_lossy(&head)
        );
        let mut cdp = Cdp {
            socket: WebSocket::from_raw_socket(stream, Role::Client, None),
            session: None,
            next_id: 1,
            events: Vec::new(),
        };
        let target = cdp.call("Target.createTarget", json!({"url": "about:blank"}));
        let attached = cdp.call(
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
        );
        cdp.session = Some(attached["sessionId"].as_str().unwrap().to_string());
        cdp
    }

    /// Connects to `browser`, listens to the page's console, exceptions
    /// and log (for [`Cdp::errors`]), sizes its viewport to `width` x
    /// `height` CSS pixels and opens `url`.
    pub fn open(browser: &Browser, width: u32, height: u32, url: &str) -> Cdp {
        let mut cdp = Cdp::connect(browser);
        for domain in ["Runtime.enable", "Log.enable", "Page.enable"] {
            cdp.call(domain, json!({}));
        }
        cdp.call(
            "Emulation.setDeviceMetricsOverride",
            json!({"width": width, "height": height, "deviceScaleFactor": 1, "mobile": false}),
        );
        cdp.call("Page.navigate", json!({ "url": url }));
        cdp
    }

    /// Sends `method` to the page and waits for its answer.
    pub fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let mut message = json!({"id": id, "method": method, "params": params});
        if let Some(session) = &self.session {
            message["sessionId"] = json!(session);
        }
        self.socket.send(Message::text(message.to_string())).unwrap();
        loop {
            let text = match self.socket.read().expect("chromium answers") {
                Message::Text(text) => text,
                _ => continue,
            };
            let value: Value = serde_json::from_str(&text).unwrap();
            if value["id"] == id {
                assert!(value.get("error").is_none(), "{method}: {value}");
                return value["result"].clone();
            }
            self.events.push(value);
        }
    }

    /// The value of a JavaScript expression in the page (promises awaited).
    pub fn eval(&mut self, expression: &str) -> Value {
        let result = self.call(
            "Runtime.evaluate",
            json!({"expression": expression, "returnByValue": true, "awaitPromise": true}),
        );
        assert!(result.get("exceptionDetails").is_none(), "{expression}: {result}");
        result["result"]["value"].clone()
    }

    /// Waits until `expression` is true in the page (one that throws, as
    /// while the page is still loading, is not true yet).
    pub fn until(&mut self, expression: &str, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            let result = self.call(
                "Runtime.evaluate",
                json!({"expression": expression, "returnByValue": true}),
            );
            if result["result"]["value"] == json!(true) {
                return true;
            }
            std::thread::sleep(Duration::from_millis(100));
        }
        false
    }

    /// A left click at (`x`, `y`) CSS pixels of the viewport: the mouse
    /// moved there, pressed and released, as a hand does.
    pub fn click(&mut self, x: f64, y: f64) {
        self.call(
            "Input.dispatchMouseEvent",
            json!({"type": "mouseMoved", "x": x, "y": y}),
        );
        for kind in ["mousePressed", "mouseReleased"] {
            self.call(
                "Input.dispatchMouseEvent",
                json!({"type": kind, "x": x, "y": y, "button": "left", "clickCount": 1}),
            );
        }
    }

    /// The centre of the element with `id`'s box, in viewport pixels.
    pub fn centre_of(&mut self, id: &str) -> (f64, f64) {
        let rect = self.eval(&format!(
            "(() => {{ const b = document.getElementById('{id}').getBoundingClientRect(); \
             return [b.left + b.width / 2, b.top + b.height / 2]; }})()"
        ));
        (rect[0].as_f64().unwrap(), rect[1].as_f64().unwrap())
    }

    /// The page as it is now, as PNG, written to `out`.
    pub fn screenshot(&mut self, out: &Path) {
        let shot = self.call("Page.captureScreenshot", json!({"format": "png"}));
        let png = crate::decode_base64(shot["data"].as_str().expect("a screenshot")).expect("base64");
        std::fs::write(out, png).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
        eprintln!("screenshot: {}", out.display());
    }

    /// What the page said in its console as errors, and its uncaught
    /// exceptions (with `Runtime.enable` and `Log.enable` called first).
    pub fn errors(&self) -> Vec<String> {
        self.events
            .iter()
            .filter_map(|e| {
                let p = &e["params"];
                match e["method"].as_str()? {
                    "Runtime.consoleAPICalled" if p["type"] == "error" || p["type"] == "assert" => {
                        Some(format!("console.{}: {}", p["type"], p["args"]))
                    }
                    "Runtime.exceptionThrown" => Some(format!("exception: {}", p["exceptionDetails"])),
                    "Log.entryAdded" if p["entry"]["level"] == "error" => {
                        Some(format!("log: {}", p["entry"]))
                    }
                    _ => None,
                }
            })
            .collect()
    }
}
