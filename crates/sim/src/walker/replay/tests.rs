//! Tests of the replay walker: file formats, malformed input, placement,
//! heading and pauses, and the real ant track of `shared/data`.

use super::*;
use crate::rng::splitmix64;
use std::f64::consts::{FRAC_PI_2, PI};

fn csv_path() -> PathBuf {
    PathBuf::from("trajectory.csv")
}

fn parse_csv_text(text: &str) -> Result<Track, SimError> {
    parse_track(text, &csv_path(), 6300.0)
}

/// `(line, field, message)` of a replay parse error.
fn parse_failure(r: Result<Track, SimError>) -> (usize, String, String) {
    match r {
        Err(SimError::ReplayParse {
            line, field, message, ..
        }) => (line, field, message),
        Err(other) => panic!("expected ReplayParse, got {other:?}"),
        Ok(t) => panic!("expected an error, parsed {} samples", t.times_s().len()),
    }
}

fn params() -> ReplayParams {
    ReplayParams {
        path: csv_path(),
        ..ReplayParams::default()
    }
}

/// A uniform number in [-1, 1) from an index (deterministic jitter).
fn jitter(i: u64) -> f64 {
    (splitmix64(i) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Real data shipped with the project (`data/`, see its README).
fn data_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name)
}

fn path_length_m(points: &[Vec2]) -> f64 {
    points.windows(2).map(|w| w[1].distance(w[0])).sum()
}

#[test]
fn csv_replay_reproduces_its_file_after_placement() {
    let text = "# a walker\r\nx, \"T\" ,label,y\r\n\r\n0.10,5.0,a,0.20\r\n0.11,5.5,b,0.20\r\n# pause\r\n0.11,6.0,c,0.23\r\n0.09,7.25,d,0.24\r\n";
    let track = parse_csv_text(text).unwrap();
    assert_eq!(track.times_s(), &[5.0, 5.5, 6.0, 7.25]);
    let p = ReplayParams {
        time_scale: 2.0,
        rotation_rad: Some(0.7),
        ..params()
    };
    let start = Pose2::new(3.0, -1.0, 2.0);
    let mut w = ReplayWalker::from_track(&track, &p, start).unwrap();
    let (c, s) = (0.7f64.cos(), 0.7f64.sin());
    let p0 = track.points()[0];
    for (&t, &q) in track.times_s().iter().zip(track.points()) {
        w.advance_to(2.0 * (t - 5.0));
        let d = q - p0;
        let expected = Vec2::new(3.0 + c * d.x - s * d.y, -1.0 + s * d.x + c * d.y);
        let got = w.state().position;
        assert!(got.distance(expected) < 1e-12, "t {t}: {got:?} vs {expected:?}");
    }
    assert_eq!(w.duration_s(), 4.5);
}

/// A reconstruction's `trajectory.csv` quotes a reason holding a comma: one
/// field, the row still as wide as the header.
#[test]
fn a_quoted_field_with_a_comma_is_one_field() {
    let text = "t,x,y,frame,reason\n0,0,0,0,\n1,0.1,0,1,\"not moving, and not yet seen moving from here\"\n";
    let track = parse_csv_text(text).unwrap();
    assert_eq!(track.times_s(), &[0.0, 1.0]);
}

#[test]
fn interpolates_between_samples_and_stops_at_the_end() {
    let track = parse_csv_text("t,x,y\n0,0,0\n1,0.1,0\n2,0.1,0.2\n").unwrap();
    let p = ReplayParams {
        rotation_rad: Some(0.0),
        ..params()
    };
    let mut w = ReplayWalker::from_track(&track, &p, Pose2::IDENTITY).unwrap();
    w.advance_to(0.25);
    assert!(w.state().position.distance(Vec2::new(0.025, 0.0)) < 1e-15);
    assert!(w.state().moving);
    w.advance_to(1.5);
    assert!(w.state().position.distance(Vec2::new(0.1, 0.1)) < 1e-15);
    w.advance_to(10.0);
    let s = w.state();
    assert_eq!(
        (s.time_s, s.position, s.moving),
        (10.0, Vec2::new(0.1, 0.2), false)
    );
    assert!((s.heading_rad - FRAC_PI_2).abs() < 1e-12);
}

#[test]
fn default_rotation_turns_the_initial_motion_onto_the_start_heading() {
    // The file walks along +y; the start faces -x.
    let track = parse_csv_text("t,x,y\n0,1,1\n1,1,1.01\n2,1,1.02\n").unwrap();
    let mut w = ReplayWalker::from_track(&track, &params(), Pose2::new(0.5, 0.5, PI)).unwrap();
    assert!((wrap_angle(w.state().heading_rad - PI)).abs() < 1e-12);
    w.advance_to(2.0);
    let end = w.state().position;
    assert!(end.distance(Vec2::new(0.48, 0.5)) < 1e-12, "{end:?}");
}

#[test]
fn heading_ignores_jitter_and_holds_through_pauses() {
    // 60 fps: 2 s east at 2 cm/s, 3 s paused at (0.04, 0), 2 s north; all
    // with +-0.2 mm of tracking jitter.
    let mut text = String::from("t,x,y\n");
    for i in 0..=420u64 {
        let t = i as f64 / 60.0;
        let (x, y) = if t < 2.0 {
            (0.02 * t, 0.0)
        } else if t < 5.0 {
            (0.04, 0.0)
        } else {
            (0.04, 0.02 * (t - 5.0))
        };
        let (jx, jy) = (2e-4 * jitter(2 * i), 2e-4 * jitter(2 * i + 1));
        text.push_str(&format!("{t},{},{}\n", x + jx, y + jy));
    }
    let track = parse_csv_text(&text).unwrap();
    let p = ReplayParams {
        rotation_rad: Some(0.0),
        ..params()
    };
    let mut w = ReplayWalker::from_track(&track, &p, Pose2::IDENTITY).unwrap();
    let mut pause_heading = None;
    let mut positions_in_pause = Vec::new();
    for k in 1..700 {
        let t = k as f64 / 100.0;
        w.advance_to(t);
        let s = w.state();
        if t < 1.7 {
            assert!(s.moving, "t {t}");
            assert!(s.heading_rad.abs() < 0.2, "t {t}: heading {}", s.heading_rad);
        } else if (2.2..4.8).contains(&t) {
            assert!(!s.moving, "t {t}");
            let h = *pause_heading.get_or_insert(s.heading_rad);
            assert_eq!(s.heading_rad, h, "t {t}");
            positions_in_pause.push(s.position);
        } else if (5.3..6.8).contains(&t) {
            assert!(s.moving, "t {t}");
            assert!(
                (s.heading_rad - FRAC_PI_2).abs() < 0.2,
                "t {t}: {}",
                s.heading_rad
            );
        }
    }
    // It kept the heading it arrived with, although it jittered.
    assert!(pause_heading.is_some_and(|h| h.abs() < 0.2));
    let spread = positions_in_pause
        .windows(2)
        .map(|w| w[1].distance(w[0]))
        .fold(0.0, f64::max);
    assert!(spread > 5e-5, "no jitter to ignore: {spread}");
}

#[test]
fn yupi_trajectory_json_with_dt_or_t() {
    let path = PathBuf::from("walk.json");
    let three_d = r#"{"axes": [[0.0, 0.1], [0, 0.2], [9, 9]], "dt": 0.5}"#;
    let e = parse_track(three_d, &path, 6300.0).unwrap_err().to_string();
    assert!(e.contains("3 axis/axes") && e.contains("exactly two"), "{e}");
    let far = r#"{"axes": [[0.0, 1e308], [0, 0.2]], "dt": 0.5}"#;
    let e = parse_track(far, &path, 6300.0).unwrap_err().to_string();
    assert!(e.contains("x[1] = 1e308") && e.contains("1000 m"), "{e}");
    let e = parse_track("t,x,y\n0,0,0\n1,0,2e5\n", Path::new("w.csv"), 6300.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains(":3") || e.contains("line 3"), "{e}");
    assert!(e.contains("1000 m"), "{e}");
    let far_tracking =
        r#"{"fps": 30, "r_ac": [[0, 0], [1e12, 0]], "affine_params": [[0, 0, 0, 1], [0, 0, 0, 1]]}"#;
    let e = parse_track(far_tracking, &path, 6300.0).unwrap_err().to_string();
    assert!(e.contains("r_ac") && e.contains("1000 m"), "{e}");
    let with_dt = r#"{"axes": [[0.0, 0.1, 0.3], [0, 0.2, 0.2]], "id": "ant 3",
        "diff_est": {"method": 0, "window_type": 0, "accuracy": 1}, "dt": 0.5, "t_0": 2.0}"#;
    let t = parse_track(with_dt, &path, 6300.0).unwrap();
    assert_eq!(t.times_s(), &[2.0, 2.5, 3.0]);
    assert_eq!(t.points()[2], Vec2::new(0.3, 0.2));
    let with_t = r#"{"axes": [[0.0, 0.1], [0.0, 0.2]], "id": null, "t": [0.0, 0.04], "dt": null}"#;
    let t = parse_track(with_t, &path, 6300.0).unwrap();
    assert_eq!(t.times_s(), &[0.0, 0.04]);
    // No extension: recognised by content.
    let t = parse_track(with_t, Path::new("walk"), 6300.0).unwrap();
    assert_eq!(t.points()[1], Vec2::new(0.1, 0.2));
}

#[test]
fn malformed_csv_names_line_and_field() {
    let cases: &[(&str, usize, &str, &str)] = &[
        ("t,x,y\n0,0,0\n1,abc,0\n", 3, "x", "`abc` is not a number"),
        ("t,x,y\n0,0,0\n1,0,NaN\n", 3, "y", "`NaN` is not a finite number"),
        ("t,x,y\n0,0,0\n1,0,inf\n", 3, "y", "not a finite number"),
        (
            "t,x,y\n0,0,0\n# c\n1,0,0\n1,0,0\n",
            5,
            "t",
            "not after the previous",
        ),
        ("t,x,y\n0,0,0\n-1,0,0\n", 3, "t", "not after the previous"),
        ("# only\nt,x,z\n0,0,0\n1,0,0\n", 2, "y", "missing column `y`"),
        ("t,x,x,y\n0,0,0,0\n", 1, "x", "appears twice"),
        ("", 1, "header", "empty"),
        ("# nothing\n\n", 2, "header", "empty"),
        ("t,x,y\n", 1, "rows", "0 data row"),
        ("t,x,y\n0,0,0\n\n", 3, "rows", "1 data row"),
        ("t,x,y,label\n0,0,0,a\n1,0\n", 3, "y", "2 fields, the header 4"),
        ("t,x,y\n0,0,0\n1,0,0,7\n", 3, "columns", "4 fields, the header 3"),
        ("t,x,y\n0,0,0\n1,,0\n", 3, "x", "`` is not a number"),
    ];
    for &(text, line, field, fragment) in cases {
        let (l, f, m) = parse_failure(parse_csv_text(text));
        assert_eq!((l, f.as_str()), (line, field), "{text:?}: {m}");
        assert!(m.contains(fragment), "{text:?}: {m}");
    }
}

#[test]
fn parse_errors_read_like_compiler_messages() {
    let mut text = String::from("t,x,y\n");
    for i in 0..15 {
        text.push_str(&format!("{i},0,0\n"));
    }
    text.push_str("15,abc,0\n");
    let err = parse_csv_text(&text).unwrap_err();
    assert_eq!(
        err.to_string(),
        "trajectory.csv:17: field `x`: `abc` is not a number"
    );
}

#[test]
fn malformed_json_names_line_and_field() {
    let path = PathBuf::from("walk.json");
    let cases: &[(&str, usize, &str, &str)] = &[
        // A syntax error on line 3, inside `axes`.
        (
            "{\n \"dt\": 1,\n \"axes\": [[0, 1], [0, ]]\n}",
            3,
            "axes",
            "trailing comma",
        ),
        // Python writes NaN, which JSON does not have.
        (
            "{\"dt\": 1,\n\"axes\": [[0, NaN], [0, 1]]}",
            2,
            "axes",
            "expected value",
        ),
        (
            "{\"axes\": [[0, 1], [0, \"a\"]], \"dt\": 1}",
            1,
            "axes",
            "invalid type",
        ),
        (
            "{\"dt\": 1,\n \"axes\": [[0, 1], [0]]}",
            2,
            "axes",
            "axis 1 has 1 values",
        ),
        (
            "{\"dt\": 1, \"axes\": [[0, 1]]}",
            1,
            "axes",
            "exactly two, x and y",
        ),
        ("{\"dt\": 1, \"axes\": [[0], [0]]}", 1, "axes", "at least 2"),
        ("{\"axes\": [[0, 1], [0, 1]]}", 1, "t", "no time data"),
        ("{\"axes\": [[0, 1], [0, 1]],\n\"dt\": -1}", 2, "dt", "positive"),
        (
            "{\"axes\": [[0, 1, 2], [0, 1, 2]],\n\n\"t\": [0, 1, 1]}",
            3,
            "t",
            "t[2] = 1 is not after t[1] = 1",
        ),
        (
            "{\"axes\": [[0, 1], [0, 1]], \"t\": [0]}",
            1,
            "t",
            "1 times for 2 points",
        ),
        ("{\"x\": [0, 1]}", 1, "axes", "neither"),
        (
            "[{\"axes\": [[0, 1], [0, 1]], \"dt\": 1}]",
            1,
            "json",
            "one JSON object",
        ),
        (
            "{\"fps\": 30, \"r_ac\": [[1, 2], [3, 4]],\n \"affine_params\": [[0, 0, 0, 1]]}",
            2,
            "affine_params",
            "1 rows for 2",
        ),
        (
            "{\"fps\": 0, \"r_ac\": [[1, 2], [3, 4]], \"affine_params\": [[0, 0, 0, 1], [0, 0, 0, 1]]}",
            1,
            "fps",
            "positive",
        ),
        (
            "{\"r_ac\": [[1, 2], [3, 4]], \"affine_params\": [[0, 0, 0, 1], [0, 0, 0, 1]]}",
            1,
            "fps",
            "missing field",
        ),
        (
            "{\"fps\": 30,\n \"r_ac\": [[1, 2, 3]], \"affine_params\": [[0, 0, 0, 1]]}",
            2,
            "r_ac",
            "r_ac[0] has 3 values, expected [column, row]",
        ),
        ("", 1, "json", "one JSON object"),
    ];
    for &(text, line, field, fragment) in cases {
        let (l, f, m) = parse_failure(parse_track(text, &path, 6300.0));
        assert_eq!((l, f.as_str()), (line, field), "{text:?}: {m}");
        assert!(m.contains(fragment), "{text:?}: {m}");
    }
}

#[test]
fn files_are_read_and_unreadable_ones_reported() {
    let dir = std::env::temp_dir();
    let file = dir.join(format!("walkertrack-replay-{}.csv", std::process::id()));
    std::fs::write(&file, "t,x,y\n0,0,0\n1,0.5,0\n").unwrap();
    let p = ReplayParams {
        path: file.clone(),
        ..ReplayParams::default()
    };
    let w = ReplayWalker::new(&p, Pose2::new(1.0, 1.0, 0.0));
    std::fs::remove_file(&file).unwrap();
    assert_eq!(w.unwrap().duration_s(), 1.0);
    match ReplayWalker::new(&p, Pose2::IDENTITY) {
        Err(SimError::Io { path, .. }) => assert_eq!(path, file),
        other => panic!("{:?}", other.map(|w| w.state())),
    }
}

#[test]
fn bad_parameters_name_their_field() {
    let cases = [
        (
            ReplayParams {
                time_scale: 0.0,
                ..params()
            },
            "walker.time_scale",
        ),
        (
            ReplayParams {
                heading_lookahead_m: -1.0,
                ..params()
            },
            "walker.heading_lookahead_m",
        ),
        (
            ReplayParams {
                pause_min_s: f64::NAN,
                ..params()
            },
            "walker.pause_min_s",
        ),
        (
            ReplayParams {
                pixels_per_m: 0.0,
                ..params()
            },
            "walker.pixels_per_m",
        ),
        (
            ReplayParams {
                rotation_rad: Some(f64::INFINITY),
                ..params()
            },
            "walker.rotation_rad",
        ),
        (ReplayParams::default(), "walker.path"),
    ];
    for (p, field) in cases {
        match p.validate() {
            Err(SimError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{p:?}: {other:?}"),
        }
    }
}

#[test]
fn the_real_ant_track_reconstructs_to_the_published_figures() {
    let path = data_file("robot-ant-track.json");
    let track = load_track(&path, 6300.0).unwrap();
    assert_eq!(track.points()[0], Vec2::ZERO);
    let n = track.points().len();
    assert_eq!(n, 4371);
    let duration = track.times_s()[n - 1];
    let walked = path_length_m(track.points());
    let net = track.points()[n - 1].norm();
    let camera = path_length_m(track.camera_points().unwrap());
    // shared/data/README.md: about 2.25 m in 73 s, net 0.52 m, camera 1.94 m.
    assert!((duration - 73.0).abs() < 0.5, "duration {duration} s");
    assert!((walked - 2.25).abs() < 0.01, "path length {walked} m");
    assert!((net - 0.52).abs() < 0.005, "net displacement {net} m");
    assert!((camera - 1.94).abs() < 0.01, "camera path {camera} m");

    // The second processing of the same video: 0.7 mm RMS apart, 1.7 mm at most.
    let other = load_track(&data_file("robot-ant-track-2.json"), 6300.0).unwrap();
    let d: Vec<f64> = track
        .points()
        .iter()
        .zip(other.points())
        .map(|(a, b)| a.distance(*b))
        .collect();
    let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
    let max = d.iter().copied().fold(0.0, f64::max);
    assert!((rms - 0.7e-3).abs() < 0.05e-3, "rms {rms}");
    assert!((max - 1.7e-3).abs() < 0.1e-3, "max {max}");
}

#[test]
fn the_real_ant_track_replays() {
    let p = ReplayParams {
        path: data_file("robot-ant-track.json"),
        ..ReplayParams::default()
    };
    let track = load_track(&p.path, p.pixels_per_m).unwrap();
    let start = Pose2::new(5.0, 5.0, 1.0);
    let mut w = ReplayWalker::new(&p, start).unwrap();
    assert_eq!(w.state().position, Vec2::new(5.0, 5.0));
    assert!(wrap_angle(w.state().heading_rad - 1.0).abs() < 1e-12);
    let mut states = Vec::new();
    for &t in track.times_s() {
        w.advance_to(t);
        states.push(w.state());
    }
    // A rigid placement keeps the path length.
    let replayed: Vec<Vec2> = states.iter().map(|s| s.position).collect();
    assert!((path_length_m(&replayed) - path_length_m(track.points())).abs() < 1e-9);
    // The heading points along the motion of the next 0.25 s (15 frames).
    let (mut agree, mut moving) = (0.0, 0);
    for (i, s) in states.iter().enumerate().take(states.len() - 15) {
        let ahead = states[i + 15].position - s.position;
        if s.moving && ahead.norm() > 3e-3 {
            agree += (ahead.angle() - s.heading_rad).cos();
            moving += 1;
        }
    }
    assert!(moving > states.len() / 2, "moving in {moving} frames");
    assert!(agree / moving as f64 > 0.9, "mean cos {}", agree / moving as f64);
    assert_eq!(w.duration_s(), track.times_s()[track.times_s().len() - 1]);
}
