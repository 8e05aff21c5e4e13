//! The MSD models the GLS fit of gamma ([`crate::gls`]) fits: a power law
//! with a localisation offset, `offset + K t^gamma` (Michalet 2010), and a
//! persistent walk's crossover from ballistic to `t^gamma`,
//! `offset + K t^gamma g(t / tau)^(2 - gamma)` with `g(x) = 1 - (1 - e^-x) / x`
//! (docs/analysis.md, "GLS on a persistent walk"): below `tau` it is
//! `K t^2 / (2 tau)^(2 - gamma)`, straight motion; above, `K t^gamma`; at
//! gamma 1 it is exactly Fürth's `K (t - tau (1 - e^(-t / tau)))`, the MSD of
//! a walk whose velocity decorrelates as `e^(-t / tau)` (a correlated random
//! walk, the simulator's ant).

use serde::Serialize;

/// Which MSD model a GLS fit used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum MsdModel {
    /// `offset + K t^gamma`: one power law over the fitted lags.
    PowerLaw,
    /// `offset + K t^gamma g(t / tau)^(2 - gamma)`: ballistic below `tau`,
    /// `t^gamma` (the long-time exponent) above.
    Crossover,
}

impl MsdModel {
    /// The model's name in files and messages.
    pub fn label(self) -> &'static str {
        match self {
            MsdModel::PowerLaw => "power-law",
            MsdModel::Crossover => "crossover",
        }
    }

    /// Free parameters: offset, `K`, gamma (and `tau`).
    pub fn parameters(self) -> usize {
        match self {
            MsdModel::PowerLaw => 3,
            MsdModel::Crossover => 4,
        }
    }
}

/// A model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Theta {
    /// m^2: `4 sigma^2` of localisation noise, or negative (motion blur, a
    /// persistent walk's intercept).
    pub offset: f64,
    /// `K`, m^2 / s^gamma.
    pub prefactor: f64,
    /// The exponent (the long-time one for the crossover).
    pub gamma: f64,
    /// The crossover time `tau`, seconds; `None` for the power law.
    pub tau_s: Option<f64>,
}

impl Theta {
    /// The model's MSD less its offset at lag `t_s` seconds, with the
    /// exponent `gamma` (the covariance caps it at 2), m^2.
    pub fn power_with(&self, t_s: f64, gamma: f64) -> f64 {
        let p = self.prefactor * t_s.powf(gamma);
        match self.tau_s {
            None => p,
            Some(tau) => p * crossover_g(t_s / tau).powf(2.0 - gamma),
        }
    }

    /// The model's MSD at lag `t_s` seconds, m^2.
    pub fn msd(&self, t_s: f64) -> f64 {
        self.offset + self.power_with(t_s, self.gamma)
    }
}

/// `g(x) = 1 - (1 - e^-x) / x` (`x / 2` for small `x`, `1 - 1 / x` for large),
/// computed without the cancellation of its plain form at small `x`.
pub fn crossover_g(x: f64) -> f64 {
    let (_, den) = crossover_parts(x);
    den / x
}

/// `d ln g / d ln x = x g'(x) / g(x)`: 1 where `g` is ballistic (small `x`),
/// 0 where it is flat (large `x`).
pub fn crossover_log_slope(x: f64) -> f64 {
    let (num, den) = crossover_parts(x);
    num / den
}

/// `(1 - e^-x (1 + x), x - 1 + e^-x)`, i.e. `(x^2 g'(x), x g(x))`: below 0.5
/// by their series `sum_{n >= 2} (-x)^n / n!` times `(n - 1)` and 1, whose
/// leading terms the plain forms would lose to cancellation.
fn crossover_parts(x: f64) -> (f64, f64) {
    if x >= 0.5 {
        let e = (-x).exp();
        return (1.0 - e * (1.0 + x), x - 1.0 + e);
    }
    let (mut num, mut den) = (0.0, 0.0);
    // (-x)^n / n! from n = 2.
    let mut term = 0.5 * x * x;
    for n in 2..30 {
        num += (n - 1) as f64 * term;
        den += term;
        term *= -x / (n + 1) as f64;
        if term.abs() <= 1e-18 * den.abs() {
            break;
        }
    }
    (num, den)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// At gamma 1 the crossover is Fürth's MSD `K (t - tau (1 - e^(-t/tau)))`,
    /// ballistic `K t^2 / (2 tau)` far below `tau`.
    #[test]
    fn crossover_at_gamma_one_is_fuerths_msd() {
        let theta = Theta {
            offset: 0.0,
            prefactor: 2.0,
            gamma: 1.0,
            tau_s: Some(3.0),
        };
        for t in [1e-6, 1e-3, 0.2, 1.0, 2.9, 30.0, 3e4] {
            let fuerth = 2.0 * (t - 3.0 * (1.0 - (-t / 3.0f64).exp()));
            // The plain form loses its digits far below tau: there its series.
            let want = if t < 1e-4 {
                2.0 * t * t / 6.0 * (1.0 - t / 9.0)
            } else {
                fuerth
            };
            assert!(
                (theta.msd(t) / want - 1.0).abs() < 1e-9,
                "t {t}: {} vs {want}",
                theta.msd(t)
            );
        }
    }

    /// The log slope is the numerical derivative of `ln g`, on both sides of
    /// the series' edge.
    #[test]
    fn log_slope_is_the_derivative_of_ln_g() {
        for x in [1e-5, 0.01, 0.3, 0.49, 0.51, 2.0, 40.0] {
            let h = 1e-6;
            let numeric = (crossover_g(x * (1.0 + h)).ln() - crossover_g(x * (1.0 - h)).ln())
                / ((1.0 + h).ln() - (1.0 - h).ln());
            let slope = crossover_log_slope(x);
            assert!((slope - numeric).abs() < 1e-6, "x {x}: {slope} vs {numeric}");
        }
        assert!((crossover_log_slope(1e-8) - 1.0).abs() < 1e-8);
        assert!(crossover_log_slope(1e3) < 1.1e-3);
    }

    #[test]
    fn power_law_has_no_crossover() {
        let theta = Theta {
            offset: 1e-4,
            prefactor: 3.0,
            gamma: 1.3,
            tau_s: None,
        };
        assert!((theta.msd(2.0) - (1e-4 + 3.0 * 2f64.powf(1.3))).abs() < 1e-12);
        assert_eq!(MsdModel::Crossover.parameters(), 4);
    }
}
