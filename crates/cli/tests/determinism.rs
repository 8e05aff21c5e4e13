//! `reconstruct` gives the same bytes whatever `--threads` (issue 20,
//! item 7): the visual odometry's segments, which decide its keyframes, are
//! fixed by the frame count, not by the number of threads that runs them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn walkertrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_walkertrack"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn scratch(name: &str) -> PathBuf {
    // In cargo's scratch folder for tests, one per test name, as the
    // other CLI tests: a rerun replaces the last run's files.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("walkertrack-det-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn reconstruct_gives_the_same_bytes_on_one_two_and_three_threads() {
    let dir = scratch("threads");
    let run = dir.join("run");
    // 21 s at 30 fps: 630 frames, so more than one segment of visual
    // odometry, where the thread count used to change the keyframes.
    ok(&walkertrack(&[
        "simulate",
        "--scenario",
        "atta",
        "--seed",
        "11",
        "--duration",
        "21",
        "--out",
        path(&run),
        "--quiet",
    ]));
    let recording = run.join("recording.mcap");
    let mut outputs = vec![];
    for threads in ["1", "2", "3"] {
        let out = dir.join(format!("rec-{threads}"));
        ok(&walkertrack(&[
            "reconstruct",
            path(&recording),
            "--out",
            path(&out),
            "--threads",
            threads,
            "--quiet",
        ]));
        let csv = std::fs::read(out.join("trajectory.csv")).unwrap();
        let camera = std::fs::read(out.join("camera.csv")).unwrap();
        outputs.push((threads, csv, camera));
    }
    for (threads, csv, camera) in &outputs[1..] {
        assert!(
            *csv == outputs[0].1,
            "trajectory.csv on {threads} threads differs from 1 thread"
        );
        assert!(
            *camera == outputs[0].2,
            "camera.csv on {threads} threads differs from 1 thread"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
