//! `walkertrack robot --hil`: the command a user runs, in the loop with the
//! motor board's firmware in simavr, stopped by SIGTERM and by Ctrl-C
//! (SIGINT) like a real run: the recording closed, `summary.json` and the
//! recording's `/events` saying "interrupted"; a second signal ends it at
//! once (status 130), the simulated board with it. Needs the simavr harness
//! (`firmware/ci.sh`); without it the test says so and passes.

#![cfg(unix)]

use std::path::PathBuf;
use std::process::Output;
use std::time::Duration;

mod common;
use common::{interrupted, json_file, s, scratch, stderr, Pace};

/// `robot --hil atta` for at most 60 s, sent `signals` at `pace` once its
/// recording holds a few chunks; what it printed, how long it took to end after the
/// signals, its output folder and the simavr harness it ran.
fn robot_until(name: &str, signals: &[&str], pace: Pace) -> (Output, Duration, PathBuf, Vec<u32>) {
    let out = scratch(name).join("run");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/robot.example.toml");
    let recording = out.join("recording.mcap");
    let mut board = vec![];
    let (o, after) = interrupted(
        &[
            "robot",
            "--config",
            config,
            "--hil",
            "atta",
            "--start-when-acquired",
            "--duration",
            "60",
            "--out",
            s(&out),
        ],
        "the run never got going",
        60,
        |pid| {
            let going = std::fs::metadata(&recording).map_or(0, |m| m.len()) >= 8_000_000;
            if going {
                board = harnesses_of(pid);
            }
            going
        },
        signals,
        pace,
    );
    (o, after, out, board)
}

/// The simavr harnesses (their command line names the firmware image)
/// that `parent` started.
fn harnesses_of(parent: u32) -> Vec<u32> {
    let children =
        std::fs::read_to_string(format!("/proc/{parent}/task/{parent}/children")).unwrap_or_default();
    children
        .split_whitespace()
        .filter_map(|pid| pid.parse::<u32>().ok())
        .filter(|&pid| running_harness(pid))
        .collect()
}

/// Whether `pid` is a simavr harness still running (not a zombie).
fn running_harness(pid: u32) -> bool {
    let alive = std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        stat.rsplit(')')
            .next()
            .is_some_and(|rest| !rest.trim_start().starts_with('Z'))
    });
    alive
        && std::fs::read(format!("/proc/{pid}/cmdline"))
            .is_ok_and(|c| String::from_utf8_lossy(&c).contains("walkertrack.elf"))
}

fn stopped_by(signal: &str) {
    let (o, after, out, _) = robot_until(&format!("robot-{signal}"), &[signal], Pace::EachTaken);
    let e = stderr(&o);
    // Ctrl-C is how a robot run is ended: not a failure.
    assert!(o.status.success(), "{e}");
    assert!(after < Duration::from_secs(3), "the run took {after:?} to stop");
    assert!(e.contains("Interrupted"), "{e}");
    let summary = json_file(&out.join("summary.json"));
    assert_eq!(summary["stop"]["kind"], "interrupted", "{summary:#}");
    let recording = recording::Recording::open(&out.join("recording.mcap")).unwrap();
    assert!(
        !recording.recovery().truncated,
        "the recording was closed properly"
    );
    assert_eq!(summary["frames"].as_u64(), Some(recording.frame_count() as u64));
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
    if !common::harness_built() {
        return;
    }
    stopped_by("TERM");
    stopped_by("INT");
}

#[test]
fn a_second_signal_ends_the_robot_and_its_board_at_once() {
    if !common::harness_built() {
        return;
    }
    // The robot's clean end takes less than a test needs to see it begin,
    // so the two come together, as from a user pressing Ctrl-C twice.
    let (o, after, out, board) = robot_until("robot-twice", &["INT", "TERM"], Pace::AtOnce);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(130), "{e}");
    assert!(after < Duration::from_secs(1), "it took {after:?} to end");
    assert!(!board.is_empty(), "no simavr harness was seen running");
    std::thread::sleep(Duration::from_millis(500));
    let left: Vec<u32> = board
        .iter()
        .copied()
        .filter(|&pid| running_harness(pid))
        .collect();
    assert!(left.is_empty(), "the simulated board {left:?} outlived the run");
    let recording = recording::Recording::open(&out.join("recording.mcap")).unwrap();
    assert!(recording.frame_count() > 0);
}
