//! Does the 95 % interval of gamma hold the true value 95 % of the time?
//! Seeded simulations of walks whose gamma is known: Brownian motion,
//! fractional Brownian motion (gamma 0.5 and 1.5, generated exactly by
//! circulant embedding), a correlated random walk past its persistence time
//! (gamma 1) and straight motion with localisation noise (gamma 2). The normal
//! suite runs a reduced size; `cargo test -p walkertrack-analysis
//! --test gamma_coverage -- --ignored --nocapture` runs the full table of
//! docs/analysis.md (200 walks of each kind at 10^3, 10^4 and 10^5 points).

use std::f64::consts::PI;

use analysis::gamma::{GammaMethod, GammaParams};
use analysis::{analyze, AnalysisParams, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal, StandardNormal};
use rustfft::{num_complex::Complex64, FftPlanner};

const DT_S: f64 = 0.1;

/// A kind of walk with a known gamma over the lags it is fitted at.
#[derive(Debug, Clone, Copy)]
enum Walk {
    Brownian,
    /// Fractional Brownian motion of this gamma (= 2 H).
    Fbm(f64),
    /// Constant step, Gaussian turns of 1.5 rad: persistence about 1.5 steps.
    /// Fitted from 20 steps on, where the MSD is `4 D t - c` to 1e-6:
    /// gamma 1 with a negative offset.
    Crw,
    /// Constant velocity with localisation noise of a tenth of a step: gamma
    /// 2, the noise a positive offset.
    Ballistic,
}

impl Walk {
    fn true_gamma(self) -> f64 {
        match self {
            Walk::Brownian | Walk::Crw => 1.0,
            Walk::Fbm(g) => g,
            Walk::Ballistic => 2.0,
        }
    }

    fn name(self) -> String {
        match self {
            Walk::Brownian => "Brownian".into(),
            Walk::Fbm(g) => format!("fBm gamma {g}"),
            Walk::Crw => "correlated random walk".into(),
            Walk::Ballistic => "ballistic + noise".into(),
        }
    }

    /// The lag range (steps) the walk is fitted over: the default (0.1 % to
    /// 10 % of the duration), except the CRW, whose asymptotic gamma is only
    /// reached well past its persistence time.
    fn lag_range_s(self, n: usize) -> Option<(f64, f64)> {
        match self {
            Walk::Crw => Some((20.0 * DT_S, (n / 10) as f64 * DT_S)),
            _ => None,
        }
    }

    fn generate(self, seed: u64, n: usize) -> Trajectory {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let xy = match self {
            Walk::Brownian => {
                cumulative((0..n).map(|_| [rng.sample::<f64, _>(StandardNormal), rng.sample(StandardNormal)]))
            }
            Walk::Fbm(g) => fbm(&mut rng, n, g / 2.0),
            Walk::Crw => {
                let turn = Normal::new(0.0, 1.5).unwrap();
                let mut heading: f64 = rng.random_range(-PI..PI);
                cumulative((0..n).map(|_| {
                    heading += turn.sample(&mut rng);
                    [heading.cos(), heading.sin()]
                }))
            }
            Walk::Ballistic => {
                let heading: f64 = rng.random_range(-PI..PI);
                let noise = Normal::new(0.0, 0.1).unwrap();
                (0..n)
                    .map(|k| {
                        let s = k as f64;
                        [
                            s * heading.cos() + noise.sample(&mut rng),
                            s * heading.sin() + noise.sample(&mut rng),
                        ]
                    })
                    .collect()
            }
        };
        // Millimetres, so the numbers look like a walker's.
        let xy = xy.into_iter().map(|p| [p[0] * 1e-3, p[1] * 1e-3]).collect();
        Trajectory::uniform(format!("{}-{seed}", self.name()), DT_S, xy).unwrap()
    }
}

/// Positions from steps, starting at the origin.
fn cumulative(steps: impl Iterator<Item = [f64; 2]>) -> Vec<[f64; 2]> {
    let mut p = [0.0, 0.0];
    let mut out = vec![p];
    for s in steps {
        p = [p[0] + s[0], p[1] + s[1]];
        out.push(p);
    }
    out.pop();
    out
}

/// Fractional Brownian motion of Hurst exponent `h`, `n` points, unit
/// variance per step and coordinate: fractional Gaussian noise by the
/// Davies-Harte circulant embedding (exact), whose complex FFT gives the
/// two coordinates independently (real and imaginary parts), summed.
fn fbm(rng: &mut ChaCha8Rng, n: usize, h: f64) -> Vec<[f64; 2]> {
    let m = (2 * n).next_power_of_two();
    let acov = |k: usize| {
        let k = k as f64;
        0.5 * ((k + 1.0).powf(2.0 * h) - 2.0 * k.powf(2.0 * h) + (k - 1.0).abs().powf(2.0 * h))
    };
    let mut row: Vec<Complex64> = (0..m).map(|j| Complex64::new(acov(j.min(m - j)), 0.0)).collect();
    let mut planner = FftPlanner::new();
    let fft = planner.plan_fft_forward(m);
    fft.process(&mut row);
    let mut w: Vec<Complex64> = row
        .iter()
        .map(|l| {
            // The eigenvalues are non-negative for fGn; rounding can leave -1e-15.
            let scale = (l.re.max(0.0) / m as f64).sqrt();
            Complex64::new(
                rng.sample::<f64, _>(StandardNormal),
                rng.sample::<f64, _>(StandardNormal),
            ) * scale
        })
        .collect();
    fft.process(&mut w);
    cumulative(w[..n].iter().map(|z| [z.re, z.im]))
}

/// Coverage and spread of one walk at one length.
struct Row {
    covered: usize,
    runs: usize,
    mean: f64,
    sd: f64,
    mean_halfwidth: f64,
}

fn run(walk: Walk, n: usize, runs: usize, method: GammaMethod, seed0: u64) -> Row {
    let truth = walk.true_gamma();
    let mut gammas = vec![];
    let mut covered = 0;
    let mut halfwidth = 0.0;
    for k in 0..runs {
        let t = walk.generate(seed0 + k as u64, n);
        let params = AnalysisParams {
            gamma: GammaParams {
                lag_range_s: walk.lag_range_s(n),
                method,
                ..Default::default()
            },
            ..Default::default()
        };
        let r = analyze(&[t], &params).unwrap_or_else(|e| panic!("{} n={n} seed {k}: {e}", walk.name()));
        let [lo, hi] = r.gamma_ci95;
        if lo <= truth && truth <= hi {
            covered += 1;
        }
        halfwidth += 0.5 * (hi - lo);
        gammas.push(r.gamma);
    }
    let mean = gammas.iter().sum::<f64>() / runs as f64;
    let sd = (gammas.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / (runs as f64 - 1.0)).sqrt();
    Row {
        covered,
        runs,
        mean,
        sd,
        mean_halfwidth: halfwidth / runs as f64,
    }
}

const WALKS: [Walk; 5] = [
    Walk::Brownian,
    Walk::Fbm(0.5),
    Walk::Fbm(1.5),
    Walk::Crw,
    Walk::Ballistic,
];

/// The normal suite's size: 100 walks of each kind of 1000 points. With a
/// true coverage of 95 %, 100 walks cover 89 or more with probability 0.99.
#[test]
fn gls_interval_covers_the_true_gamma() {
    for walk in WALKS {
        let row = run(walk, 1000, 100, GammaMethod::Gls, 1);
        if let Walk::Ballistic = walk {
            // The interval is as wide as the estimates spread (it was a
            // twentieth of it, held by a covariance of no noise).
            assert!(
                row.mean_halfwidth > 1.5 * row.sd && row.mean_halfwidth < 2.5 * row.sd,
                "ballistic: sd {} against half-width {}",
                row.sd,
                row.mean_halfwidth
            );
        }
        assert!(
            (89..=99).contains(&row.covered),
            "{}: {}/{} covered, gamma {:.4} +- {:.4}",
            walk.name(),
            row.covered,
            row.runs,
            row.mean,
            row.sd
        );
        assert!(
            (row.mean - walk.true_gamma()).abs() < 4.0 * row.sd / 10.0 + 0.01,
            "{}: mean {} sd {}",
            walk.name(),
            row.mean,
            row.sd
        );
    }
}

/// GLS is at least twice as precise as OLS on long Brownian walks (reduced:
/// 30 walks of 10^4 points).
#[test]
fn gls_is_more_precise_than_ols_on_brownian_motion() {
    let gls = run(Walk::Brownian, 10_000, 30, GammaMethod::Gls, 500);
    let ols = run(Walk::Brownian, 10_000, 30, GammaMethod::Ols, 500);
    assert!(gls.sd <= 0.5 * ols.sd, "gls sd {} vs ols sd {}", gls.sd, ols.sd);
}

/// The full table of docs/analysis.md.
#[test]
#[ignore = "35 minutes: the full coverage table (run with -- --ignored --nocapture)"]
fn coverage_table() {
    // A part of the table: COVERAGE_POINTS=1000,10000 COVERAGE_WALKS=4 (the
    // first four walks) COVERAGE_RUNS=50.
    let env = |name: &str| std::env::var(name).ok();
    let runs = env("COVERAGE_RUNS").and_then(|v| v.parse().ok()).unwrap_or(200);
    let sizes: Vec<usize> = env("COVERAGE_POINTS")
        .map(|v| v.split(',').filter_map(|n| n.trim().parse().ok()).collect())
        .unwrap_or(vec![1_000, 10_000, 100_000]);
    let walks: Vec<Walk> = match env("COVERAGE_WALKS").and_then(|v| v.parse::<usize>().ok()) {
        Some(k) => WALKS[..k.min(WALKS.len())].to_vec(),
        None => WALKS.to_vec(),
    };
    let only_last = env("COVERAGE_LAST_WALK").is_some();
    let walks = if only_last {
        WALKS[WALKS.len() - 1..].to_vec()
    } else {
        walks
    };
    println!("| walk | points | method | coverage | mean gamma | sd | mean CI half-width |");
    println!("|---|---|---|---|---|---|---|");
    for &n in &sizes {
        for &walk in &walks {
            for method in [GammaMethod::Gls, GammaMethod::Ols] {
                let row = run(walk, n, runs, method, 10_000);
                // Straight walks' spreads are below 1e-4: digits, not 0.0000.
                let small = |x: f64| {
                    if x < 1e-3 {
                        format!("{x:.1e}")
                    } else {
                        format!("{x:.4}")
                    }
                };
                println!(
                    "| {} | {n} | {} | {:.1} % | {:.4} | {} | {} |",
                    walk.name(),
                    method.label(),
                    100.0 * row.covered as f64 / row.runs as f64,
                    row.mean,
                    small(row.sd),
                    small(row.mean_halfwidth)
                );
            }
        }
    }
}

/// An ensemble by GLS: its interval holds 1, each walk has its own
/// estimate, and the ergodicity breaking parameter of alike Brownian walks
/// is what the fitted model predicts (within the spread of 20 walks).
#[test]
fn gls_ensemble_gives_individuals_and_ergodicity_breaking() {
    let trajs: Vec<Trajectory> = (0..20).map(|s| Walk::Brownian.generate(900 + s, 2000)).collect();
    let params = AnalysisParams {
        gamma: GammaParams {
            method: GammaMethod::Gls,
            ..Default::default()
        },
        ..Default::default()
    };
    let r = analyze(&trajs, &params).unwrap();
    let [lo, hi] = r.gamma_ci95;
    assert!(lo <= 1.0 && 1.0 <= hi, "{:?}", r.gamma_fit);
    let ind = r.gamma_fit.individual.as_ref().unwrap();
    assert_eq!(ind.gamma.len(), 20);
    assert!(ind.mean_ci95[0] <= 1.0 && 1.0 <= ind.mean_ci95[1], "{ind:?}");
    assert_eq!(r.inputs[3].gamma, Some(ind.gamma[3]));
    let eb = r.ergodicity_breaking.as_ref().unwrap();
    let model = eb.eb_model.as_ref().unwrap();
    // At 10 steps: 2-D Brownian, EB about 2 m / (3 N) = 0.0033.
    let k = eb
        .lag_s
        .iter()
        .position(|&l| (l / DT_S - 10.0).abs() < 0.5)
        .unwrap();
    assert!(
        (model[k] / (2.0 * 10.0 / (3.0 * 2000.0)) - 1.0).abs() < 0.2,
        "{model:?}"
    );
    assert!(
        eb.eb[k] > model[k] / 3.0 && eb.eb[k] < model[k] * 3.0,
        "{:?} vs {model:?}",
        eb.eb
    );
    assert_eq!(r.gamma_method, GammaMethod::Gls);
}
