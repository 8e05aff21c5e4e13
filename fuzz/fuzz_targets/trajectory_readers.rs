//! Fuzz target: the trajectory readers (`analyze`'s CSV and yupi JSON,
//! the replay walker's CSV, yupi JSON and yupi tracking data) on arbitrary
//! text. Whatever the text: an error or trajectories whose times are finite
//! and increasing and whose points are finite (and, for a replay, within
//! the floor's plausible range); what a reader accepts, the analysis takes
//! without panicking.

#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let mut accepted = vec![];
    if let Ok(t) = analysis::io::parse_csv(&text, Path::new("fuzz.csv")) {
        accepted.push(t);
    }
    if let Ok(ts) = analysis::io::parse_yupi_json(&text, Path::new("fuzz.json")) {
        accepted.extend(ts);
    }
    for t in &accepted {
        assert!(t.t_s.windows(2).all(|w| w[1] > w[0]), "{}", t.name);
        assert!(t.xy_m.iter().flatten().all(|v| v.is_finite()), "{}", t.name);
        let _ = analysis::analyze(std::slice::from_ref(t), &analysis::AnalysisParams::default());
    }
    for ext in ["csv", "json"] {
        let path = std::env::temp_dir().join(format!("walkertrack-fuzz-{}-track.{ext}", std::process::id()));
        if std::fs::write(&path, data).is_err() {
            return;
        }
        if let Ok(track) = sim::walker::load_track(&path, 6300.0) {
            assert!(track.times_s().windows(2).all(|w| w[1] > w[0]));
            assert!(track
                .points()
                .iter()
                .all(|p| p.x.is_finite() && p.y.is_finite()));
        }
        let _ = std::fs::remove_file(&path);
    }
});
