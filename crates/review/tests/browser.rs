//! The review page in a real browser (headless Chromium): it loads with no
//! console error, a click on the frame corrects it and `corrections.csv`
//! holds the correction, a key marks the next frame absent, a click on the
//! timeline jumps. The page's `?selftest` dispatches the same mouse and key
//! events a person's hand would and writes what happened into the page,
//! which Chromium's `--dump-dom` prints.
//!
//! Skipped, saying so, where no Chromium is installed (`.ci/run` installs
//! Debian's `chromium` when it can; `WALKERTRACK_CHROMIUM` names another).

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Duration;

use reconstruct::{Correction, Corrections, ReconstructParams};

fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("WALKERTRACK_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let paths = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&paths).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// Runs Chromium headless on `url`; the DOM after the page settled, and
/// what Chromium logged.
fn dump_dom(browser: &PathBuf, url: &str, profile: &std::path::Path) -> (String, String) {
    let child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=30000",
            "--window-size=1400,1000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("chromium starts");
    // A browser that hangs must not hang the suite.
    let id = child.id();
    let (done, wait) = std::sync::mpsc::channel::<()>();
    let watchdog = std::thread::spawn(move || {
        if wait.recv_timeout(Duration::from_secs(90)).is_err() {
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

#[test]
fn the_page_loads_corrects_on_a_click_and_the_timeline_jumps() {
    let Some(browser) = chromium() else {
        eprintln!(
            "skipped: no chromium on this machine (apt-get install chromium, or set WALKERTRACK_CHROMIUM)"
        );
        return;
    };
    let recording = common::record("browser", 5, 3.0);
    let session = Arc::new(common::session(
        "browser",
        &recording,
        ReconstructParams::default(),
    ));
    let server = review::server::Server::start(Arc::clone(&session), "127.0.0.1:0").unwrap();
    let profile = common::scratch("browser-profile");
    let (dom, log) = dump_dom(&browser, &format!("{}?selftest", server.url()), &profile);

    let start = dom
        .find("<pre id=\"selftest\">")
        .unwrap_or_else(|| panic!("the self-test did not finish; chromium said:\n{log}\n{dom:.2000}"));
    let rest = &dom[start + "<pre id=\"selftest\">".len()..];
    let text = &rest[..rest.find("</pre>").unwrap()];
    let result: serde_json::Value = serde_json::from_str(text).unwrap_or_else(|e| panic!("{e}: {text}"));

    assert_eq!(
        result["errors"],
        serde_json::json!([]),
        "console errors: {result}"
    );
    let console_errors: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error")))
        .collect();
    assert!(console_errors.is_empty(), "{console_errors:?}");

    let frames = result["frames"].as_u64().unwrap();
    assert_eq!(frames as usize, session.frame_count());
    let jumped = result["timeline_position"].as_u64().unwrap();
    assert!(
        jumped.abs_diff(frames / 2) <= frames / 50 + 1,
        "the timeline's middle: {jumped} of {frames}"
    );
    assert_eq!(result["frame_loaded"], true);

    let u = result["corrected"]["u"].as_f64().expect("a correction");
    let v = result["corrected"]["v"].as_f64().unwrap();
    assert!(
        (u - 100.0).abs() < 1.0 && (v - 120.0).abs() < 1.0,
        "clicked (100, 120), got ({u}, {v})"
    );
    let on_disk = Corrections::load(&session.dir().join("corrections.csv")).unwrap();
    let run = session.run();
    let frame = run.frames[jumped as usize].frame;
    assert_eq!(
        on_disk.by_frame.get(&frame),
        Some(&Correction::At(geometry::Vec2::new(u, v)))
    );
    assert_eq!(result["absent_position"].as_u64(), Some(jumped + 1));
    assert_eq!(on_disk.by_frame.get(&(frame + 1)), Some(&Correction::Absent));
    drop(server);
}
