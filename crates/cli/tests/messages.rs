//! Issue 20's "messages that mislead", through the binary: each case
//! answered with a message naming the real problem, config errors with the
//! right file, line and key (the `[tracker]` tables included), OS errors
//! said once, yupi tracking data read as what it is, a picture with no
//! checkerboard refused. Each case takes well under a second.

use std::path::Path;

mod common;
use common::{data, s, scratch, walkertrack};

/// Fails with a message holding every one of `parts`, said once each.
fn fails(args: &[&str], parts: &[&str]) -> String {
    let o = walkertrack(args);
    let e = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
    for part in parts {
        assert!(e.contains(part), "{args:?}: `{part}` not in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

#[test]
fn config_errors_name_the_line_and_key_also_under_tracker() {
    let dir = scratch("config");
    let out = dir.join("never");
    let cases: &[(&str, &[&str])] = &[
        (
            "duration_s = 10\n\n[floor]\npattern = \"lava\"\n",
            &["bad.toml:4: floor.pattern", "`lava`"],
        ),
        (
            "[tracker.zones]\ninner = { fraction = 5 }\n",
            &["bad.toml:2: tracker.zones.inner", "inside the frame"],
        ),
        (
            "[tracker]\nroi = { min_half_px = 1 }\n",
            &["bad.toml:2: tracker.roi.min_half_px", "at least 4 px"],
        ),
        (
            "# the latency\n[tracker]\nlatency_s = \"x\"\n",
            &["bad.toml:3: tracker.latency_s", "invalid type"],
        ),
    ];
    for (text, parts) in cases {
        let path = dir.join("bad.toml");
        std::fs::write(&path, text).unwrap();
        let e = fails(
            &[
                "simulate",
                "--scenario",
                "atta",
                "--config",
                s(&path),
                "--out",
                s(&out),
            ],
            parts,
        );
        assert!(!e.contains("zones.middle"), "{text}: {e}");
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn inspect_names_a_folder_and_lists_unreadable_files_in_its_json() {
    let dir = scratch("inspect");
    fails(&["inspect", s(&dir)], &["is a folder, not a recording"]);
    let missing = dir.join("missing.mcap");
    let o = walkertrack(&["inspect", "--json", s(&dir), s(&missing)]);
    assert_eq!(o.status.code(), Some(1));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let entries = json.as_array().expect("an array for two files");
    assert_eq!(entries.len(), 2, "{json}");
    assert!(
        entries[1]["error"].as_str().unwrap().contains("No such file"),
        "{json}"
    );
    // The OS error once, not twice.
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.matches("(os error 2)").count(), 1, "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn yupi_tracking_data_is_analysed_on_the_ground_and_not_taken_for_footage() {
    let dir = scratch("tracking");
    let track = data("robot-ant-track.json");
    let out = dir.join("analysis");
    let o = walkertrack(&["analyze", s(&track), "--no-plots", "--out", s(&out)]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("yupi tracking data, rebuilt on the ground"), "{e}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("analysis.json")).unwrap()).unwrap();
    let path = report["path_length_m"].as_f64().unwrap();
    assert!(
        path > 1.0 && path < 5.0,
        "an ant's path over the recording: {path} m"
    );
    fails(
        &["reconstruct", s(&track), "--out", s(&dir.join("never"))],
        &["yupi tracking data", "not footage", "walkertrack analyze"],
    );
    assert!(!dir.join("never").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn analysis_messages_say_what_is_short_and_a_line_is_ballistic() {
    let dir = scratch("analysis");
    let short = dir.join("short.csv");
    std::fs::write(&short, "t,x,y\n0,0,0\n1,1,0\n2,2,0\n").unwrap();
    let e = fails(
        &["analyze", s(&short), "--out", s(&dir.join("a"))],
        &["3 points; 30 are needed"],
    );
    assert!(!e.contains("0.0000 s"), "{e}");
    let line = dir.join("line.csv");
    let text: String = std::iter::once("t,x,y\n".to_string())
        .chain((0..3000).map(|k| format!("{},{},0\n", k as f64 / 30.0, k as f64 * 0.001)))
        .collect();
    std::fs::write(&line, text).unwrap();
    let o = walkertrack(&["analyze", s(&line), "--no-plots", "--out", s(&dir.join("b"))]);
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success());
    assert!(o.stdout.is_empty(), "the summary is on stderr");
    // "gamma = 2.000 ... (95 % CI ..., gls; ballistic)": the regime named.
    assert!(said.contains("; ballistic)"), "{said}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_picture_without_a_checkerboard_gives_no_scale() {
    let dir = scratch("calibrate");
    let noise = dir.join("noise.png");
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let pixels: Vec<u8> = (0..256 * 256)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 56) as u8
        })
        .collect();
    let mut encoder = png::Encoder::new(std::fs::File::create(&noise).unwrap(), 256, 256);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.write_header().unwrap().write_image_data(&pixels).unwrap();
    for image in [noise, data("photos/floor-brick.png")] {
        let o = walkertrack(&["calibrate", "scale", "--image", s(&image), "--square", "0.01"]);
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{}: {e}", image.display());
        assert!(e.contains("no checkerboard found"), "{e}");
        assert!(!String::from_utf8_lossy(&o.stdout).contains("m_per_px"));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hil_without_its_firmware_says_where_it_looked() {
    let dir = scratch("hil");
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/robot.example.toml");
    let o = walkertrack(&[
        "robot",
        "--config",
        s(&config),
        "--hil",
        "atta",
        "--firmware-dir",
        s(&dir.join("nowhere")),
        "--out",
        s(&dir.join("run")),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("nowhere/harness") && e.contains("--firmware-dir"),
        "{e}"
    );
    assert!(!dir.join("run").exists(), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
