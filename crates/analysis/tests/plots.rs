//! Every plot is written as PNG and SVG, non-empty, for a single track and
//! for an ensemble (several tracks on one plot, many MSD curves on one plot).
//! The files stay in the target's temporary folder to be looked at.

use std::f64::consts::PI;
use std::path::PathBuf;

use analysis::{analyze, plot, AnalysisParams, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn walker(seed: u64, n: usize) -> Trajectory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let turn = Normal::new(0.0, 0.15).unwrap();
    let mut heading: f64 = rng.random_range(-PI..PI);
    let mut p = [0.0, 0.0];
    let xy = (0..n)
        .map(|_| {
            let q = p;
            heading += turn.sample(&mut rng);
            p = [p[0] + 6e-4 * heading.cos(), p[1] + 6e-4 * heading.sin()];
            q
        })
        .collect();
    Trajectory::uniform(format!("walker {seed}"), 1.0 / 30.0, xy).unwrap()
}

fn out_dir(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("analysis-plots")
        .join(name);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn check(files: &[PathBuf]) {
    for f in files {
        let len = std::fs::metadata(f).unwrap().len();
        assert!(len > 1000, "{} is {len} bytes", f.display());
    }
}

#[test]
fn report_plots_for_one_track() {
    let t = walker(1, 18_000);
    let params = AnalysisParams {
        turn_step_m: Some(2e-3),
        ..Default::default()
    };
    let r = analyze(std::slice::from_ref(&t), &params).unwrap();
    let files = plot::report_plots(&out_dir("single"), &r, &[t]).unwrap();
    assert_eq!(files.len(), 14);
    check(&files);
}

#[test]
fn ensemble_plots() {
    let dir = out_dir("ensemble");
    let truth = walker(10, 6_000);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let noise = Normal::new(0.0, 5e-4).unwrap();
    let noisy = |name: &str, rng: &mut ChaCha8Rng| {
        let xy = truth
            .xy_m
            .iter()
            .map(|p| [p[0] + noise.sample(rng), p[1] + noise.sample(rng)])
            .collect();
        Trajectory::new(name, truth.t_s.clone(), xy).unwrap()
    };
    let (ro, mvo) = (noisy("RO", &mut rng), noisy("MVO", &mut rng));
    let files = plot::trajectories(
        &dir.join("tracks"),
        "Truth, RO and MVO",
        &[("truth", &truth.xy_m), ("RO", &ro.xy_m), ("MVO", &mvo.xy_m)],
    )
    .unwrap();
    check(&files);
    let runs: Vec<_> = (0..10)
        .map(|s| analyze(&[walker(20 + s, 4_000)], &AnalysisParams::default()).unwrap())
        .collect();
    let labels: Vec<String> = (0..10).map(|i| format!("run {i}")).collect();
    let curves: Vec<(&str, &analysis::msd::MsdCurve)> = labels
        .iter()
        .map(String::as_str)
        .zip(runs.iter().map(|r| &r.msd))
        .collect();
    check(&plot::msd(&dir.join("msd_runs"), &curves, None).unwrap());
}
