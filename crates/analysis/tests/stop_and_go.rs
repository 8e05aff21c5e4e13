//! GLS on a stop-and-go persistent walk, the simulator's ant (`sim`'s CRW
//! walker: a lognormal speed per bout, heading diffusion, exponential bouts
//! and pauses) with localisation noise, five minutes at 30 fps as the demo
//! tracks it. The MSD is ballistic up to the persistence time (4 s) and
//! bends over the default range (one step to 30 s), where no one power law
//! describes it: GLS refuses that fit (its reduced chi-square in the
//! hundreds to thousands) and fits the crossover model
//! `offset + K t^gamma g(t / tau)^(2 - gamma)` instead, whose gamma is the
//! long-time exponent, 1 for this walk (diffusive past its persistence
//! time): docs/analysis.md, "GLS on a persistent walk".

use analysis::gamma::{GammaMethod, GammaParams};
use analysis::msd_model::MsdModel;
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

/// One walk's GLS fit over the default range: `Some(covered)` where it is
/// the crossover (its interval holding the long-time gamma 1, or not),
/// `None` where it fell back to OLS (with the reason).
fn crossover_fit(seed: u64, pauses: bool) -> Option<bool> {
    let r = gls(ant(seed, POINTS, pauses), None);
    let fit = &r.gamma_fit;
    let [lo, hi] = r.gamma_ci95;
    match (&fit.gls, &fit.note) {
        (Some(g), None) => {
            assert!(g.reduced_chi2 <= analysis::gls::MAX_REDUCED_CHI2, "{fit:?}");
            // Before unsettled fits were judged by their own covariance, one
            // of these (seed 7, pauses) passed for one power law of gamma
            // 2.006, missing the MSD at 30 s threefold (docs/analysis.md).
            assert_eq!(
                g.model,
                MsdModel::Crossover,
                "one power law accepted over the crossover: {fit:?}"
            );
            let refused = g.power_law_refused.as_deref().unwrap_or_default();
            assert!(refused.contains("power law"), "{fit:?}");
            assert!(lo < r.gamma && r.gamma < hi && hi - lo < 2.0, "{fit:?}");
            assert!(g.tau_s.is_some_and(|tau| tau > 0.5 && tau < 15.0), "{fit:?}");
            Some(lo <= 1.0 && 1.0 <= hi)
        }
        (None, Some(note)) => {
            assert_eq!(fit.method, GammaMethod::Ols);
            assert!(note.contains("crossover"), "{note}");
            None
        }
        _ => panic!("a GLS fit with a note, or OLS without: {fit:?}"),
    }
}

/// Over the default range GLS refuses one power law and fits the
/// crossover: a finite gamma with an interval, not OLS. Without pauses (the
/// walk the model describes, Fürth's MSD) the interval holds the long-time
/// gamma 1 as a 95 % interval should (of 12, at least 10: a calibrated
/// interval falls short of that with probability 0.02). With pauses it
/// does not fall back either, but the pauses' own time scale bends the
/// short lags, which the fit reads as a higher gamma (about 1.2 on average,
/// the interval holding 1 in about 70 %: docs/analysis.md), so there only
/// the estimate's sanity is asserted.
#[test]
fn gls_fits_the_crossover_where_one_power_law_is_refused() {
    for pauses in [false, true] {
        let fits: Vec<Option<bool>> = (0..12).map(|seed| crossover_fit(seed, pauses)).collect();
        let crossover = fits.iter().flatten().count();
        let covered = fits.iter().flatten().filter(|&&c| c).count();
        println!("pauses {pauses}: {crossover} of 12 crossover fits, {covered} holding gamma 1");
        // Before the crossover model every one of these fell back to OLS.
        assert!(crossover >= 10, "pauses {pauses}: only {crossover} of 12 fitted");
        if !pauses {
            assert!(covered >= 10, "{covered} of 12 hold gamma 1");
        }
    }
}

/// The coverage of the crossover's interval on the ant's walk, with and
/// without pauses (docs/analysis.md): `COVERAGE_RUNS` walks of each
/// (default 100).
#[test]
#[ignore = "a minute: the crossover's coverage (run with -- --ignored --nocapture)"]
fn crossover_coverage() {
    let runs: u64 = std::env::var("COVERAGE_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    println!("| walk | walks | crossover fits | power law | coverage | mean gamma | sd | mean CI half-width | mean tau (s) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for pauses in [false, true] {
        let (mut gammas, mut halfwidths, mut taus, mut covered, mut power_law) =
            (vec![], vec![], vec![], 0, 0);
        for seed in 1000..1000 + runs {
            let r = gls(ant(seed, POINTS, pauses), None);
            let Some(g) = r
                .gamma_fit
                .gls
                .as_ref()
                .filter(|g| g.model == MsdModel::Crossover)
            else {
                power_law += usize::from(r.gamma_fit.gls.is_some());
                continue;
            };
            let [lo, hi] = r.gamma_ci95;
            covered += usize::from(lo <= 1.0 && 1.0 <= hi);
            gammas.push(g.gamma);
            halfwidths.push(0.5 * (hi - lo));
            taus.push(g.tau_s.unwrap_or(f64::NAN));
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let m = mean(&gammas);
        let sd = (gammas.iter().map(|g| (g - m).powi(2)).sum::<f64>() / (gammas.len() as f64 - 1.0)).sqrt();
        println!(
            "| ant{} | {runs} | {} | {power_law} | {:.1} % | {m:.3} | {sd:.3} | {:.3} | {:.2} |",
            if pauses { ", pauses" } else { ", no pauses" },
            gammas.len(),
            100.0 * covered as f64 / gammas.len() as f64,
            mean(&halfwidths),
            mean(&taus)
        );
    }
}
