//! `walkertrack robot --hil`: the command a user runs, in the loop with the
//! motor board's firmware in simavr, stopped by SIGTERM and by Ctrl-C
//! (SIGINT) like a real run. Needs the simavr harness (`firmware/ci.sh`);
//! without it the test says so and passes.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn harness_built() -> bool {
    let build = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/build");
    let built = build.join("harness").exists() && build.join("walkertrack.elf").exists();
    if !built {
        assert!(
            std::env::var_os("WALKERTRACK_REQUIRE_SIMAVR").is_none(),
            "the simavr harness is required but missing"
        );
        eprintln!("skipped: the simavr harness is not built; run firmware/ci.sh first");
    }
    built
}

fn stopped_by(signal: &str) {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("robot-{signal}"));
    let _ = std::fs::remove_dir_all(&out);
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/robot.example.toml");
    let child = Command::new(env!("CARGO_BIN_EXE_walkertrack"))
        .args([
            "robot",
            "--config",
            config,
            "--hil",
            "atta",
            "--start-when-acquired",
            "--duration",
            "60",
            "--out",
        ])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let recording = out.join("recording.mcap");
    let started = Instant::now();
    while std::fs::metadata(&recording).map(|m| m.len()).unwrap_or(0) < 8_000_000 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the run never got going"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let sent = Instant::now();
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(
        sent.elapsed() < Duration::from_secs(3),
        "the run took {:?} to stop",
        sent.elapsed()
    );
    assert!(stderr.contains("Interrupted"), "{stderr}");
    let recording = recording::Recording::open(&recording).unwrap();
    assert!(
        !recording.recovery().truncated,
        "the recording was closed properly"
    );
    let events: Vec<_> = recording
        .frames()
        .unwrap()
        .flat_map(|f| f.unwrap().events)
        .collect();
    let kinds: Vec<&str> = events.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds, ["armed", "interrupted"]);
}

#[test]
fn sigterm_and_ctrl_c_stop_the_robot_and_close_the_recording() {
    if !harness_built() {
        return;
    }
    stopped_by("TERM");
    stopped_by("INT");
}
