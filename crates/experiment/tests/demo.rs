//! The demo's pipeline end to end, short enough for CI: the closed loop
//! records a simulated ant, the recording is reconstructed with the three
//! camera sources, analysed, plotted and written up in `report.html`; the
//! numbers must say the instrument works.

use std::path::{Path, PathBuf};

use experiment::demo::{demo, DemoParams};

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("demo-tests")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn a_short_demo_tracks_reconstructs_analyses_and_reports() {
    let out = scratch("short");
    let params = DemoParams {
        duration_s: 15.0,
        ..DemoParams::default()
    };
    let s = demo(&params, &out).unwrap();
    assert_eq!(s.frames, 450);
    assert_eq!(s.lost_frames, 0, "{s:?}");
    assert_eq!(s.missing_frames, 0, "{s:?}");
    assert!(s.walker_path_m > 0.15, "an ant walks ~1.7 cm/s: {s:?}");
    assert!(
        (s.reconstructed_path_m / s.walker_path_m - 1.0).abs() < 0.2,
        "pixel jitter adds little to the path: {s:?}"
    );
    assert!(s.ate_m.fused < 1e-3 && s.ate_m.mvo < 1e-3, "{:?}", s.ate_m);
    assert!(s.ate_m.ro.is_finite() && s.ate_m.ro > 0.0, "{:?}", s.ate_m);
    assert!(s.gamma.is_finite() && s.gamma > 0.5 && s.gamma < 2.2, "{s:?}");
    assert!((s.gamma - s.gamma_true).abs() < 0.1, "{s:?}");
    assert!(s.turns > 20, "{s:?}");

    for file in [
        "recording.mcap",
        "log.csv",
        "trajectory.csv",
        "analysis.json",
        "demo.json",
        "mosaic.png",
        "report.html",
    ] {
        assert!(out.join(file).is_file(), "{file} missing");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(
        html.matches("src=\"data:image/png;base64,").count(),
        5,
        "four embedded figures and the mosaic"
    );
    assert!(html.contains("Where it went"), "the mosaic's section");
    assert!(std::fs::read(out.join("mosaic.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "nothing fetched from the network"
    );
    for words in ["What was tracked", "How precisely", "gamma", "Turning angles"] {
        assert!(html.contains(words), "the report says `{words}`");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("demo.json")).unwrap()).unwrap();
    assert_eq!(json["lost_frames"], 0);

    // The folder now holds a run: a second demo into it must not overwrite it.
    let again = demo(&params, &out).unwrap_err().to_string();
    assert!(again.contains("--overwrite"), "{again}");
}
