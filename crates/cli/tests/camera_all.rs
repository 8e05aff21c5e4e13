//! `reconstruct --camera all`: the walker under each camera source in its
//! own file, and `compare` setting RO against MVO as the paper does (its
//! ant's two tracks, and "no appreciable differences between the variables
//! computed using both trajectories"); `analyze --separate` of them puts
//! the pauses into runs.csv.

mod common;

use common::{json_file, ok, s, scratch, simulate, walkertrack};

/// The `x,y` of a trajectory file's rows, `None` where the walker has none.
fn positions(path: &std::path::Path) -> Vec<Option<[f64; 2]>> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..3], ["t", "x", "y"], "{}", path.display());
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (!f[1].is_empty()).then(|| [f[1].parse().unwrap(), f[2].parse().unwrap()])
        })
        .collect()
}

#[test]
fn camera_all_writes_three_walkers_that_compare_reproduces() {
    let dir = scratch("camera-all");
    let run = dir.join("run");
    ok(&simulate(&run, 3, "20"));
    let rec = dir.join("rec");
    ok(&walkertrack(&[
        "reconstruct",
        s(&run.join("recording.mcap")),
        "--camera",
        "all",
        "--quiet",
        "--out",
        s(&rec),
    ]));
    let [ro, mvo, fused] =
        ["ro", "mvo", "fused"].map(|c| positions(&rec.join(format!("trajectory_{c}.csv"))));
    let main = positions(&rec.join("trajectory.csv"));
    // The default camera is the fused one: its file is trajectory.csv's walker.
    assert_eq!(fused, main);
    assert_eq!(ro.len(), main.len());
    let placed = main.iter().filter(|p| p.is_some()).count();
    assert!(placed > 500, "{placed} of {} frames placed", main.len());
    let largest_gap = |a: &[Option<[f64; 2]>], b: &[Option<[f64; 2]>]| {
        a.iter()
            .zip(b)
            .filter_map(|(p, q)| {
                let (p, q) = (p.as_ref()?, q.as_ref()?);
                Some((p[0] - q[0]).hypot(p[1] - q[1]))
            })
            .fold(0.0, f64::max)
    };
    // RO drifts (slip, wheel errors) where MVO does not.
    assert!(
        largest_gap(&ro, &mvo) > 1e-4,
        "RO and MVO alike: {}",
        largest_gap(&ro, &mvo)
    );
    assert!(largest_gap(&mvo, &fused) > 0.0, "MVO and fused identical");

    // Each against the truth, as docs/reconstruction.md has them: the walker
    // within 1 mm RMS with MVO or fused (0.15 to 0.19 mm over 40 s), with RO
    // within its drift (0.3 to 2.3 % of the camera's path) and worse.
    let summary = json_file(&rec.join("reconstruction.json"));
    let by = &summary["walker_by_camera"];
    let ate = |c: &str| by[c]["ate_m"].as_f64().unwrap_or_else(|| panic!("{summary}"));
    let path_m = summary["camera_path_m"].as_f64().unwrap();
    assert!(ate("mvo") < 1e-3 && ate("fused") < 1e-3, "{by}");
    assert!(
        ate("ro") < 0.025 * path_m + 1e-3,
        "RO {} over {path_m} m",
        ate("ro")
    );
    assert!(ate("ro") > ate("mvo"), "{by}");
    assert_eq!(ate("fused"), summary["walker"]["ate_m"].as_f64().unwrap());

    let cmp = dir.join("compare");
    ok(&walkertrack(&[
        "compare",
        s(&rec.join("trajectory_ro.csv")),
        "--vs",
        s(&rec.join("trajectory_mvo.csv")),
        "--names",
        "RO,MVO",
        "--permutations",
        "99",
        "--out",
        s(&cmp),
    ]));
    for f in [
        "comparison.json",
        "msd.png",
        "turn_angles.png",
        "trajectories.png",
        "trajectories.svg",
    ] {
        assert!(cmp.join(f).is_file(), "{f}");
    }
    let c = json_file(&cmp.join("comparison.json"));
    let gamma = |k: usize| c["groups"][k]["ensemble_gamma"].as_f64().unwrap();
    assert_eq!(c["groups"][0]["label"], "RO");
    // The local features agree (the paper): the same gamma, MSD, speeds and
    // turns (by Kolmogorov-Smirnov; Watson's U^2 does tell the frame-by-frame
    // turns apart, p 0.0005 on this run: RO's heading noise enters each).
    assert!((gamma(0) - gamma(1)).abs() < 0.05, "{} vs {}", gamma(0), gamma(1));
    let pair = &c["pairs"][0];
    let p = |test: &str| pair[test]["p_value"].as_f64().unwrap();
    assert!(
        p("gamma_z") > 0.05 && p("speed_ks") > 0.01 && p("turn_ks") > 0.01,
        "{pair}"
    );
    assert!(pair["msd_log_rms_decades"].as_f64().unwrap() < 0.02, "{pair}");

    // The pauses reach runs.csv through `analyze --separate`.
    let an = dir.join("analyses");
    ok(&walkertrack(&[
        "analyze",
        s(&rec.join("trajectory_ro.csv")),
        s(&rec.join("trajectory_mvo.csv")),
        "--separate",
        "--quiet",
        "--out",
        s(&an),
    ]));
    let table = std::fs::read_to_string(an.join("runs.csv")).unwrap();
    let header = table.lines().next().unwrap();
    for column in [
        "analysis.pauses.fraction_moving",
        "analysis.pauses.speed_moving_m_s.mean",
        "analysis.gamma_ci95.0",
        "analysis.gamma_method",
    ] {
        assert!(header.split(',').any(|h| h == column), "no {column} in {header}");
    }
}
