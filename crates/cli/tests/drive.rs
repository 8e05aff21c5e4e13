//! `walkertrack drive` and `walkertrack calibrate drives` through the
//! binary, in the simulated world (`--sim atta`) with docs/robot.example.toml
//! as the robot:
//!
//! - a straight run, a spin and latency steps on a robot whose true wheels
//!   are 1.5 % larger and 3 % further apart than robot.toml says (the
//!   latency steps' commands acting 0.1 s late): `calibrate drives` writes a new robot.toml
//!   with the true radius within 0.2 %, the separation within 0.5 % and the
//!   latency after the 0.1 s (the library test's tolerances), the old file
//!   kept, the new one not overwritten without `--overwrite`;
//! - the UMBmark square both ways, recorded and read back;
//! - a script's timed commands; what is refused before anything moves;
//! - the operator's page (`--serve`): 401 without the token, a command
//!   moves the robot, silence stops it (the watchdog).
//! - a straight run in the loop with the firmware in simavr (`--hil`; skipped,
//!   saying so, without the harness `firmware/ci.sh` builds).

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::{ok, s, scratch, stderr, walkertrack, Background};

/// The example robot.toml, copied into `dir`.
fn robot_toml(dir: &Path) -> PathBuf {
    let path = dir.join("robot.toml");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/robot.example.toml"),
        &path,
    )
    .unwrap();
    path
}

/// A scenario file: the simulated robot's true wheels off robot.toml's
/// (the right 2 % larger, the left 1 %, 3 % further apart), no slip, its
/// commands acting `latency_s` late.
fn wheels_off(dir: &Path, latency_s: f64) -> PathBuf {
    let path = dir.join(format!("wheels-{latency_s}.toml"));
    std::fs::write(
        &path,
        format!(
            "[robot]\ncommand_latency_s = {latency_s}\n\n[robot.physics]\nright_radius_error = 0.02\n\
             left_radius_error = 0.01\nseparation_error = 0.03\nslip_sigma = 0.0\n"
        ),
    )
    .unwrap();
    path
}

/// `drive ROUTINE... --config CONFIG --sim atta --scenario-config SCENARIO
/// -o OUT`, quick and slow enough to measure; its summary.json.
fn drive(routine: &[&str], config: &Path, scenario: &Path, out: &Path) -> serde_json::Value {
    let mut args = vec!["drive"];
    args.extend_from_slice(routine);
    args.extend_from_slice(&[
        "--config",
        s(config),
        "--sim",
        "atta",
        "--scenario-config",
        s(scenario),
        "--speed",
        "0.2",
        "--turn-rate",
        "1.5",
        "--pause",
        "1.0",
        "--quiet",
        "--json",
        "-o",
        s(out),
    ]);
    let o = walkertrack(&args);
    ok(&o);
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(printed, written);
    assert_eq!(written["stop"]["kind"], "done", "{written}");
    written
}

/// The recording's true robot poses, frame by frame.
fn true_poses(out: &Path) -> Vec<recording::PoseRecord> {
    let recording = recording::Recording::open(&out.join("recording.mcap")).unwrap();
    recording
        .frames()
        .unwrap()
        .map(|f| f.unwrap().truth.expect("a simulated frame has its truth").robot)
        .collect()
}

#[test]
fn drives_calibrate_a_robot_whose_wheels_are_off() {
    let dir = scratch("calibrate");
    let config = robot_toml(&dir);
    let before = std::fs::read_to_string(&config).unwrap();
    let nominal = calibration::RobotConfig::load(&config).unwrap().drive;
    // Commands acting soon, for the lines and turns to end where planned;
    // late, for the latency steps to measure.
    let scenario = wheels_off(&dir, 0.01);
    let late = wheels_off(&dir, 0.1);
    let true_radius = nominal.wheel_radius_m * (1.0 + 0.5 * (0.02 + 0.01));
    let true_separation = nominal.wheel_separation_m * 1.03;

    let straight = dir.join("straight");
    let summary = drive(&["straight", "--distance", "0.6"], &config, &scenario, &straight);
    // By odometry 0.6 m; on the floor (the tape measure: the truth) further.
    assert!(
        (summary["odometry_end_m"][0].as_f64().unwrap() - 0.6).abs() < 0.002,
        "{summary}"
    );
    let poses = true_poses(&straight);
    let (a, b) = (poses[0], *poses.last().unwrap());
    let distance = (b.x - a.x).hypot(b.y - a.y);
    assert!(distance > 0.606, "{distance}");

    let spin = dir.join("spin");
    drive(&["spin", "--turns", "1"], &config, &scenario, &spin);
    let turned: f64 = true_poses(&spin)
        .windows(2)
        .map(|p| geometry::wrap_angle(p[1].theta - p[0].theta))
        .sum();
    let turns = turned / std::f64::consts::TAU;
    assert!(turns < 0.99, "{turns}");

    let latency = dir.join("latency");
    drive(&["latency", "--steps", "3"], &config, &late, &latency);

    let new = dir.join("robot-calibrated.toml");
    let calibrate = |extra: &[&str]| {
        let distance = format!("{distance}");
        let turns = format!("{turns}");
        let mut args = vec![
            "calibrate",
            "drives",
            "--config",
            s(&config),
            "--straight",
            s(&straight),
            "--distance",
            &distance,
            "--spin",
            s(&spin),
            "--turns",
            &turns,
            "--latency",
            s(&latency),
            "--json",
            "-o",
            s(&new),
        ];
        args.extend_from_slice(extra);
        walkertrack(&args)
    };
    let o = calibrate(&[]);
    ok(&o);
    let found: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(found["wheel_radius_m"]["was"], nominal.wheel_radius_m);
    let written = calibration::RobotConfig::load(&new).unwrap();
    let radius_error = (written.drive.wheel_radius_m - true_radius).abs() / true_radius;
    assert!(
        radius_error < 0.002,
        "radius {} against the true {true_radius}",
        written.drive.wheel_radius_m
    );
    let separation_error = (written.drive.wheel_separation_m - true_separation).abs() / true_separation;
    assert!(
        separation_error < 0.005,
        "separation {} against the true {true_separation}",
        written.drive.wheel_separation_m
    );
    let latency_s = written.tracker.latency_s;
    eprintln!(
        "calibrated: radius {} (true {true_radius}), separation {} (true {true_separation}), latency {latency_s} s \
         (commands 0.1 s late)",
        written.drive.wheel_radius_m, written.drive.wheel_separation_m
    );
    assert!(latency_s > 0.1 && latency_s < 0.22, "latency {latency_s}");
    // The rest of robot.toml is copied; the old file is kept as it was.
    let text = std::fs::read_to_string(&new).unwrap();
    assert!(text.contains("species = \"Atta insularis\""), "{text}");
    assert!(text.contains("# calibrate drives: "), "{text}");
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
    assert_eq!(written.drive.ticks_per_rev, nominal.ticks_per_rev);

    // Not again over the new file without --overwrite, never over the old.
    let again = calibrate(&[]);
    assert!(!again.status.success());
    assert!(stderr(&again).contains("--overwrite"), "{}", stderr(&again));
    ok(&calibrate(&["--overwrite"]));
    let over_old = walkertrack(&[
        "calibrate",
        "drives",
        "--config",
        s(&config),
        "--latency",
        s(&latency),
        "--overwrite",
        "-o",
        s(&config),
    ]);
    assert!(!over_old.status.success());
    assert!(
        stderr(&over_old).contains("the old one is kept"),
        "{}",
        stderr(&over_old)
    );
    assert_eq!(std::fs::read_to_string(&config).unwrap(), before);
    // A spin's recording is no straight run.
    let wrong = walkertrack(&[
        "calibrate",
        "drives",
        "--config",
        s(&config),
        "--straight",
        s(&spin),
        "--distance",
        "0.6",
        "-o",
        s(&dir.join("wrong.toml")),
    ]);
    assert!(!wrong.status.success());
    assert!(
        stderr(&wrong).contains("not a straight drive"),
        "{}",
        stderr(&wrong)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_umbmark_square_is_driven_both_ways_and_read_back() {
    let dir = scratch("square");
    let config = robot_toml(&dir);
    let scenario = wheels_off(&dir, 0.01);
    for (flags, expected_deg) in [(&["--clockwise"][..], -360.0), (&[][..], 360.0)] {
        let out = dir.join(format!("square{}", flags.len()));
        let mut routine = vec!["square", "--side", "0.5"];
        routine.extend_from_slice(flags);
        let summary = drive(&routine, &config, &scenario, &out);
        let end = &summary["odometry_end_m"];
        let (x, y) = (end[0].as_f64().unwrap(), end[1].as_f64().unwrap());
        assert!(x.hypot(y) < 0.005, "{flags:?}: ends at {x}, {y} by odometry");
        let turned = summary["turned_rad"].as_f64().unwrap().to_degrees();
        assert!((turned - expected_deg).abs() < 0.5, "{flags:?}: {turned}");
        let record = experiment::drive_calibration::read_drive(&out.join("recording.mcap")).unwrap();
        assert_eq!(
            record.routine,
            experiment::drive::Routine::Square {
                side_m: 0.5,
                clockwise: !flags.is_empty()
            }
        );
        assert!((record.odometry_end_m[0] - x).abs() < 1e-9 && (record.odometry_end_m[1] - y).abs() < 1e-9);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_script_drives_by_hand_and_bad_drives_are_refused_before_anything_moves() {
    let dir = scratch("script");
    let config = robot_toml(&dir);
    let script = dir.join("script.csv");
    std::fs::write(
        &script,
        "# forward 1 s, then stand\n0, 0.1, 0\n1.0, 0, 0\n2.0, 0, 0\n",
    )
    .unwrap();
    let out = dir.join("manual");
    let manual = || {
        walkertrack(&[
            "drive",
            "manual",
            "--script",
            s(&script),
            "--config",
            s(&config),
            "--sim",
            "atta",
            "-o",
            s(&out),
        ])
    };
    ok(&manual());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop"]["kind"], "input_closed", "{summary}");
    let x = summary["odometry_end_m"][0].as_f64().unwrap();
    assert!((0.08..0.11).contains(&x), "{summary}");
    // The output is not written over.
    let again = manual();
    assert!(!again.status.success());
    assert!(stderr(&again).contains("--overwrite"), "{}", stderr(&again));

    let refused = |args: &[&str], says: &str| {
        let mut all = vec!["drive"];
        all.extend_from_slice(args);
        all.extend_from_slice(&["--config", s(&config), "--sim", "atta", "-o"]);
        let out = dir.join("refused");
        all.push(s(&out));
        let o = walkertrack(&all);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!out.join("recording.mcap").exists(), "{args:?}");
    };
    // Standard input is no terminal here: the keyboard cannot drive.
    refused(
        &["manual"],
        "needs a terminal on standard input, --script FILE or --serve",
    );
    refused(&["straight", "--distance", "0"], "--distance must be a non-zero");
    refused(
        &["spin", "--turns", "1", "--speed", "0"],
        "--speed must be a positive",
    );
    refused(&["square", "--side", "100"], "--side");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "0, 0.1, 0\n0.5, fast, 0\n").unwrap();
    refused(&["manual", "--script", s(&bad)], "bad.csv:2: forward_m_s `fast`");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `METHOD PATH` to `addr` with `token` (if any) and `body`: the status and
/// the body.
fn http(addr: &str, method: &str, path: &str, token: Option<&str>, body: &str) -> (u16, String) {
    let mut stream = TcpStream::connect(addr).unwrap();
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    write!(
        stream,
        "{method} {path} HTTP/1.1\r\nHost: {addr}\r\n{auth}Content-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    let mut text = String::new();
    stream.read_to_string(&mut text).unwrap();
    let status = text.split(' ').nth(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let body = text.split_once("\r\n\r\n").map_or("", |(_, b)| b).to_string();
    (status, body)
}

#[test]
fn the_page_drives_the_robot_and_silence_stops_it() {
    let dir = scratch("page");
    let config = robot_toml(&dir);
    let token_file = dir.join("token");
    let out = dir.join("page");
    let mut run = Background::start(&[
        "drive",
        "manual",
        "--serve",
        "127.0.0.1:0",
        "--token-file",
        s(&token_file),
        "--linger",
        "0",
        "--config",
        s(&config),
        "--sim",
        "atta",
        "--duration",
        "6",
        "-o",
        s(&out),
    ]);
    let marker = "the operator's station: http://";
    // The token is written as the station starts, its address said after.
    run.wait_until("the station did not start", 60, |_| token_file.exists());
    let waited = Instant::now();
    while !run.said().contains(marker) && waited.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let said = run.said();
    let addr = said
        .split(marker)
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap()
        .to_string();
    let token = std::fs::read_to_string(&token_file).unwrap().trim().to_string();
    let forward = r#"{"forward_m_s": 0.1, "turn_rad_s": 0.0}"#;
    assert_eq!(http(&addr, "POST", "/api/drive", None, forward).0, 401);
    let (status, page) = http(&addr, "GET", "/drive", None, "");
    assert_eq!(status, 200);
    assert!(page.contains("/api/drive"), "{page}");
    let (status, body) = http(
        &addr,
        "POST",
        "/api/drive",
        Some(&token),
        r#"{"forward_m_s": 0.1}"#,
    );
    assert_eq!(status, 400, "{body}");
    // Held for a second and a half, as the page repeats a held key; then silence.
    let started = Instant::now();
    while started.elapsed() < Duration::from_millis(1500) {
        let (status, body) = http(&addr, "POST", "/api/drive", Some(&token), forward);
        assert_eq!(status, 200, "{body}");
        std::thread::sleep(Duration::from_millis(200));
    }
    let o = run.finish();
    ok(&o);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop"]["kind"], "duration", "{summary}");
    let x = summary["odometry_end_m"][0].as_f64().unwrap();
    assert!(x > 0.05, "the page's command did not move the robot: {summary}");
    // After the silence the watchdog stopped the wheels: the last second's
    // commands are zero and the robot stands.
    let recording = recording::Recording::open(&out.join("recording.mcap")).unwrap();
    let frames: Vec<_> = recording.frames().unwrap().map(|f| f.unwrap()).collect();
    let last = &frames[frames.len() - 30..];
    assert!(
        last.iter()
            .flat_map(|f| &f.commands)
            .all(|c| c.right_m_s == 0.0 && c.left_m_s == 0.0),
        "the wheels still turned after the page went quiet"
    );
    let (a, b) = (
        last[0].truth.as_ref().unwrap().robot,
        last[29].truth.as_ref().unwrap().robot,
    );
    assert!((b.x - a.x).hypot(b.y - a.y) < 1e-4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_straight_run_in_the_loop_with_the_firmware_is_recorded_and_read_back() {
    if !common::harness_built() {
        return;
    }
    let dir = scratch("hil");
    let config = robot_toml(&dir);
    let out = dir.join("straight");
    let o = walkertrack(&[
        "drive",
        "straight",
        "--distance",
        "0.3",
        "--config",
        s(&config),
        "--hil",
        "atta",
        "--speed",
        "0.2",
        "--pause",
        "0.5",
        "--json",
        "-q",
        "-o",
        s(&out),
    ]);
    ok(&o);
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["stop"]["kind"], "done", "{summary}");
    let x = summary["odometry_end_m"][0].as_f64().unwrap();
    assert!((x - 0.3).abs() < 0.005, "{summary}");
    // The board's ticks, as recorded, are the drive's.
    let record = experiment::drive_calibration::read_drive(&out.join("recording.mcap")).unwrap();
    assert_eq!(
        (record.ticks_right, record.ticks_left),
        (
            summary["ticks_right"].as_i64().unwrap(),
            summary["ticks_left"].as_i64().unwrap()
        )
    );
    assert!(record.ticks_right > 0);
    let _ = std::fs::remove_dir_all(&dir);
}
