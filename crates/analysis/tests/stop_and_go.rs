//! GLS on a stop-and-go persistent walk, the simulator's ant (`sim`'s CRW
//! walker: a lognormal speed per bout, heading diffusion, exponential bouts
//! and pauses) with localisation noise, five minutes at 30 fps as the demo
//! tracks it. The MSD is ballistic up to the persistence time (4 s) and
//! bends over the default range (one step to 30 s), where no one power law
//! describes it: GLS refuses such a fit (and `analyze` falls back to OLS,
//! saying why) rather than give a number the data reject (its reduced
//! chi-square in the thousands), with pauses or
//! without (docs/analysis.md: why GLS is not yet the library's default).

use analysis::gamma::{GammaMethod, GammaParams};
use analysis::{analyze, AnalysisParams, Report, Trajectory};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, LogNormal, Normal};

const DT_S: f64 = 1.0 / 30.0;

/// The demo's track: 300 s at 30 fps.
const POINTS: usize = 9000;

/// The ant of `sim::Scenario::atta` (`crates/sim/src/walker/crw.rs`): 1.87
/// cm/s while moving (cv 0.2 per bout), heading diffusion 0.25 rad^2/s, a
/// pause of 2 s on average every 20 s of walking; positions jittered by
/// 0.05 mm, about a reconstruction's error. Without `pauses`, one bout.
fn ant(seed: u64, n: usize, pauses: bool) -> Trajectory {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cv: f64 = 0.2;
    let s2 = (1.0 + cv * cv).ln();
    let speed = LogNormal::new(0.0187f64.ln() - s2 / 2.0, s2.sqrt()).unwrap();
    let bout = Exp::new(0.05).unwrap();
    let pause = Exp::new(0.5).unwrap();
    let turn = Normal::new(0.0, (2.0 * 0.25 * DT_S).sqrt()).unwrap();
    let jitter = Normal::new(0.0, 5e-5).unwrap();
    let mut heading: f64 = rng.random_range(-3.0..3.0);
    let (mut x, mut y) = (0.0, 0.0);
    let mut moving = true;
    let mut left_s = bout.sample(&mut rng);
    let mut v = speed.sample(&mut rng);
    let mut xy = Vec::with_capacity(n);
    for _ in 0..n {
        xy.push([x + jitter.sample(&mut rng), y + jitter.sample(&mut rng)]);
        left_s -= DT_S;
        if left_s <= 0.0 && pauses {
            moving = !moving;
            left_s = if moving {
                bout.sample(&mut rng)
            } else {
                pause.sample(&mut rng)
            };
            v = speed.sample(&mut rng);
        }
        if moving {
            heading += turn.sample(&mut rng);
            x += v * DT_S * heading.cos();
            y += v * DT_S * heading.sin();
        }
    }
    Trajectory::uniform(format!("ant-{seed}"), DT_S, xy).unwrap()
}

fn gls(t: Trajectory, lag_range_s: Option<(f64, f64)>) -> Report {
    let params = AnalysisParams {
        gamma: GammaParams {
            method: GammaMethod::Gls,
            lag_range_s,
            ..Default::default()
        },
        ..Default::default()
    };
    analyze(&[t], &params).unwrap()
}

/// Over the default range GLS gives no estimate the data refuse: each run
/// either a GLS fit the chi-square accepts, or OLS with the reason. The
/// crossover is the cause, not the pauses: the walk without them fares the
/// same.
#[test]
fn gls_refuses_a_power_law_over_the_crossover_with_or_without_pauses() {
    for pauses in [true, false] {
        let mut refused = 0;
        for seed in 0..6 {
            let r = gls(ant(seed, POINTS, pauses), None);
            let fit = &r.gamma_fit;
            match (&fit.gls, &fit.note) {
                (Some(g), None) => assert!(g.reduced_chi2 <= analysis::gls::MAX_REDUCED_CHI2, "{fit:?}"),
                (None, Some(note)) => {
                    assert_eq!(fit.method, GammaMethod::Ols);
                    assert!(note.contains("power law"), "{note}");
                    refused += 1;
                }
                _ => panic!("a GLS fit with a note, or OLS without: {fit:?}"),
            }
            println!(
                "pauses {pauses} seed {seed}: gamma {:.3} {:?} {:?}",
                r.gamma, r.gamma_ci95, fit.note
            );
        }
        // Before the chi-square test two of the six walks without pauses
        // came out gamma 0.07 to 0.12 with a reduced chi-square of 2000 to
        // 6000, accepted.
        assert!(refused >= 5, "pauses {pauses}: only {refused} of 6 refused");
    }
}
