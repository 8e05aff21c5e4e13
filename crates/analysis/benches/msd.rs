//! Benchmarks: the time-averaged MSD of 10^6 points over all lags, and the
//! whole analysis (and its plots) of a 10-minute trajectory at 30 fps.

use analysis::{analyze, msd::tamsd, plot, AnalysisParams, Trajectory};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn main() {
    divan::main();
}

fn walk(n: usize) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let turn = Normal::new(0.0, 0.15).unwrap();
    let (mut h, mut p) = (0.0f64, [0.0, 0.0]);
    (0..n)
        .map(|_| {
            h += turn.sample(&mut rng);
            p = [p[0] + 6e-4 * h.cos(), p[1] + 6e-4 * h.sin()];
            p
        })
        .collect()
}

#[divan::bench(sample_count = 10)]
fn tamsd_1e6_points_all_lags(bencher: divan::Bencher) {
    let xy = walk(1_000_000);
    bencher.bench(|| tamsd(divan::black_box(&xy), xy.len() - 1).unwrap());
}

#[divan::bench(sample_count = 10)]
fn analyze_10_minutes_30_fps(bencher: divan::Bencher) {
    let t = Trajectory::uniform("ten minutes", 1.0 / 30.0, walk(18_000)).unwrap();
    bencher.bench(|| {
        analyze(
            divan::black_box(std::slice::from_ref(&t)),
            &AnalysisParams::default(),
        )
        .unwrap()
    });
}

#[divan::bench(sample_count = 5)]
fn analyze_and_plot_10_minutes_30_fps(bencher: divan::Bencher) {
    let t = Trajectory::uniform("ten minutes", 1.0 / 30.0, walk(18_000)).unwrap();
    let dir = std::env::temp_dir().join("walkertrack-analysis-bench");
    std::fs::create_dir_all(&dir).unwrap();
    bencher.bench(|| {
        let r = analyze(std::slice::from_ref(&t), &AnalysisParams::default()).unwrap();
        plot::report_plots(&dir, &r, std::slice::from_ref(&t)).unwrap()
    });
}
