//! What the live tests share: a plain HTTP client and a WebSocket client
//! on std sockets (as a station's laptop would speak), the station started
//! over a new link, a simulated run over that link, and scratch folders.

#![allow(dead_code)]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::thread::{Scope, ScopedJoinHandle};
use std::time::Duration;

use experiment::live::LiveLink;
use live::robot_link::RobotSpec;
use live::{LiveError, LiveServer, ServeOptions, Station, StationOptions, Token};

use tungstenite::protocol::Role;
use tungstenite::{Message, WebSocket};

/// A scratch folder of the tests, emptied.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("live").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A station on a free loopback port with `token`, showing the free space
/// and the recording of `dir` if given, as `configure` then sets it; the
/// loop's end of its link.
pub fn try_station(
    token: &str,
    dir: Option<&Path>,
    configure: impl FnOnce(&mut ServeOptions),
) -> Result<(LiveServer, LiveLink), LiveError> {
    let (link, end) = experiment::live::link();
    let mut options = ServeOptions::new("127.0.0.1:0".parse().unwrap(), Token::parse(token).unwrap());
    options.hub.out_dir = dir.map(Path::to_path_buf);
    options.hub.recording = dir.map(|d| d.join(experiment::RECORDING_FILE));
    configure(&mut options);
    LiveServer::start(options, end).map(|station| (station, link))
}

/// [`try_station`], which must start.
pub fn station(
    token: &str,
    dir: Option<&Path>,
    configure: impl FnOnce(&mut ServeOptions),
) -> (LiveServer, LiveLink) {
    try_station(token, dir, configure).expect("the station starts")
}

/// A simulated atta run of `duration_s` over `link` (paced to the camera,
/// its wheels still until armed), recording into `dir`, in a thread of `scope`.
pub fn simulate<'scope>(
    scope: &'scope Scope<'scope, '_>,
    link: &'scope LiveLink,
    dir: &'scope Path,
    duration_s: f64,
) -> ScopedJoinHandle<'scope, Result<experiment::Summary, experiment::ExperimentError>> {
    let mut scenario = sim::Scenario::named("atta").unwrap();
    scenario.duration_s = duration_s;
    let params = experiment::tracker_params(&scenario, None).unwrap();
    scope.spawn(move || {
        let options = experiment::SimulateOptions {
            out: Some(dir),
            overwrite: true,
            live: Some(link),
            ..Default::default()
        };
        experiment::simulate(&scenario, &params, &options, &experiment::Silent)
    })
}

/// A response: status, headers (lower-case names) and body.
#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: String,
}

impl Reply {
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.body).unwrap_or_else(|e| panic!("{e}: {}", self.body))
    }

    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Sends `raw` as it is and reads the whole answer.
pub fn raw(addr: SocketAddr, raw: &[u8]) -> Reply {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    stream.write_all(raw).unwrap();
    let mut answer = Vec::new();
    let _ = stream.read_to_end(&mut answer);
    parse(&answer)
}

fn parse(answer: &[u8]) -> Reply {
    let text = String::from_utf8_lossy(answer).into_owned();
    let (head, body) = text
        .split_once("\r\n\r\n")
        .unwrap_or_else(|| panic!("no head in {text:?}"));
    let mut lines = head.split("\r\n");
    let status = lines.next().unwrap().split(' ').nth(1).unwrap().parse().unwrap();
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    Reply {
        status,
        headers,
        body: body.to_string(),
    }
}

/// `method path` with the token (if any) and `body`.
pub fn http(addr: SocketAddr, method: &str, path: &str, token: Option<&str>, body: &str) -> Reply {
    let auth = token
        .map(|t| format!("Authorization: Bearer {t}\r\n"))
        .unwrap_or_default();
    let request = format!(
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\n{auth}Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    raw(addr, request.as_bytes())
}

/// Opens `/api/live` with the token as a subprotocol (as the page does).
pub fn viewer(addr: SocketAddr, token: &str) -> WebSocket<TcpStream> {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let request = format!(
        "GET /api/live HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n\
         Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
         Sec-WebSocket-Protocol: walkertrack.v1, walkertrack.token.{token}\r\n\r\n"
    );
    stream.write_all(request.as_bytes()).unwrap();
    // The head, byte by byte: what follows it is the socket's.
    let mut head = Vec::new();
    let mut byte = [0u8];
    while !head.ends_with(b"\r\n\r\n") {
        stream.read_exact(&mut byte).unwrap();
        head.push(byte[0]);
    }
    let reply = parse(&head);
    assert_eq!(reply.status, 101, "{reply:?}");
    assert_eq!(
        reply.header("sec-websocket-accept"),
        Some("s3pPLMBiTxaQ9kYGzzhZRbK+xOo=")
    );
    assert_eq!(reply.header("sec-websocket-protocol"), Some("walkertrack.v1"));
    WebSocket::from_raw_socket(stream, Role::Client, None)
}

/// What a viewer saw of one live image: its JSON part and the JPEG's size.
pub struct Image {
    pub meta: serde_json::Value,
    pub jpeg_bytes: usize,
}

/// The next live image on `socket` (text messages before it collected).
pub fn next_image(socket: &mut WebSocket<TcpStream>, texts: &mut Vec<serde_json::Value>) -> Image {
    loop {
        match socket.read().expect("a message") {
            Message::Binary(data) => {
                let n = u32::from_le_bytes(data[..4].try_into().unwrap()) as usize;
                let meta = serde_json::from_slice(&data[4..4 + n]).unwrap();
                let jpeg = &data[4 + n..];
                assert_eq!(&jpeg[..2], &[0xFF, 0xD8], "a JPEG starts with SOI");
                return Image {
                    meta,
                    jpeg_bytes: jpeg.len(),
                };
            }
            Message::Text(text) => texts.push(serde_json::from_str(&text).unwrap()),
            _ => {}
        }
    }
}

/// Waits until `test` holds of the status, up to `timeout`.
pub fn wait_status(
    addr: SocketAddr,
    token: &str,
    timeout: Duration,
    test: impl Fn(&serde_json::Value) -> bool,
) -> serde_json::Value {
    let start = std::time::Instant::now();
    loop {
        let status = http(addr, "GET", "/api/status", Some(token), "").json();
        if test(&status) {
            return status;
        }
        assert!(start.elapsed() < timeout, "the status never came: {status}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Stops the runs behind these robots' stations (address, token) when a
/// failing test unwinds: the simulated runs end instead of waiting out
/// their duration.
pub struct StopOnDrop(pub Vec<(SocketAddr, &'static str)>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        if std::thread::panicking() {
            for (addr, token) in &self.0 {
                let _ = std::panic::catch_unwind(|| http(*addr, "POST", "/api/stop", Some(token), ""));
            }
        }
    }
}

/// `--robot`'s robot at `addr`, its `token` written to `dir/file` as a lab
/// keeps a robot's token.
pub fn robot_spec(dir: &Path, file: &str, addr: SocketAddr, token: &str) -> RobotSpec {
    let path = dir.join(file);
    std::fs::write(&path, format!("{token}\n")).unwrap();
    RobotSpec::parse(&format!("http://{addr}#token-file={}", path.display())).unwrap()
}

/// The lab's station over `robots` on a free loopback port with `token`.
pub fn lab_station(token: &str, robots: Vec<RobotSpec>) -> Station {
    let options = StationOptions::new(
        "127.0.0.1:0".parse().unwrap(),
        Token::parse(token).unwrap(),
        robots,
    );
    Station::start(options).expect("the station starts")
}

/// A loopback address nobody listens on: a robot switched off.
pub fn nobody_there() -> SocketAddr {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}
