//! The covariance of time-averaged MSD points (`analysis::gls`'s weights):
//! `Cov(TAMSD(m1), TAMSD(m2))` of a 2-D Gaussian process with stationary
//! increments whose structure function is the fitted MSD model (measured
//! below the fit range), summed exactly near its kinks and on a geometric
//! grid beyond, with the walk's random overall scale kept apart as a rank-one
//! part (docs/analysis.md, gamma).

use crate::gls::GlsInput;
use crate::msd_model::Theta;

/// The covariance of the ensemble-mean TAMSD at `lags` as `R + w w^T`, `w
/// w^T` the part of one group of equally long trajectories' random overall
/// scale (see [`ScaleSplit`]), `R` the rest: the trajectories are
/// independent, so it is `sum_i C_i / n^2`, `C_i` depending only on the
/// trajectory's length. Returns `(R, w)`.
pub(crate) fn ensemble_covariance(
    inputs: &[GlsInput],
    lags: &[usize],
    below: &[f64],
    theta: Theta,
    dt_s: f64,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let k = lags.len();
    let n = inputs.len() as f64;
    let mut lengths: Vec<usize> = inputs.iter().map(|i| i.points).collect();
    lengths.sort_unstable();
    let mut total = vec![vec![0.0; k]; k];
    let mut w = vec![0.0; k];
    let mut i = 0;
    let structure = Structure::new(below, theta, dt_s, lags);
    while i < lengths.len() {
        let len = lengths[i];
        let same = lengths[i..].iter().take_while(|&&l| l == len).count();
        let split = ScaleSplit::new(&structure, lags, len);
        let c = tamsd_covariance(&structure, lags, len, &split);
        // The first group's scale stays apart (`w`); the others' join `R`
        // (an ensemble of unequal lengths is rarely of straight walks).
        let first = i == 0;
        let share = same as f64 / (n * n);
        for a in 0..k {
            for b in 0..k {
                let scale = if first { 0.0 } else { split.w[a] * split.w[b] };
                total[a][b] += share * (c[a][b] + scale);
            }
            if first {
                w[a] = share.sqrt() * split.w[a];
            }
        }
        i += same;
    }
    (total, w)
}

/// The walk's random overall scale, split from the TAMSD covariance: where
/// the model's exponent exceeds 1 the increments' covariance `c(u)` keeps,
/// far from the kinks, a part `kappa(m1, m2) = s(m1) s(m2)` that every pair
/// of increments of the trajectory shares (for a straight walk, gamma 2,
/// exactly: its random velocity, `c = K dt^2 m1 m2 / 2` at every `u`). Its
/// share of `sum_u pairs(u) c(u)^2` is `N1 N2 kappa^2`, so the covariance is
/// `R + w w^T` with `w(m) = 2 s(m)^2` and `R` summing `c^2 - kappa^2`.
/// Where gamma is at most 1 nothing is split (`s = 0`).
pub(crate) struct ScaleSplit {
    /// `s(m)` at each lag.
    s: Vec<f64>,
    /// `w(m) = 2 s(m)^2`.
    w: Vec<f64>,
}

impl ScaleSplit {
    fn new(st: &Structure, lags: &[usize], points: usize) -> ScaleSplit {
        let g = st.theta.gamma.min(COVARIANCE_GAMMA_MAX);
        // The leading term of the power law's second difference,
        // `K dt^g g (g - 1) h1 h2 x^(g - 2) / 4`, at twice the track's
        // length: below `c` wherever the sums reach (equal at gamma 2).
        let x = 2.0 * points as f64;
        let coefficient = if g > 1.0 {
            0.25 * st.theta.prefactor * st.dt_s.powf(g) * g * (g - 1.0) * x.powf(g - 2.0)
        } else {
            0.0
        };
        let s: Vec<f64> = lags.iter().map(|&m| m as f64 * coefficient.sqrt()).collect();
        let w = s.iter().map(|v| 2.0 * v * v).collect();
        ScaleSplit { s, w }
    }
}

/// The largest exponent of the structure function the covariance is
/// computed for.
pub(crate) const COVARIANCE_GAMMA_MAX: f64 = 2.0;

/// The structure function of one coordinate, `S(k) = E[(x_{t+k} - x_t)^2]`:
/// half the 2-D MSD, measured below the fit range, the model from it on.
pub(crate) struct Structure {
    table: Vec<f64>,
    theta: Theta,
    dt_s: f64,
}

impl Structure {
    pub(crate) fn new(below: &[f64], theta: Theta, dt_s: f64, lags: &[usize]) -> Structure {
        let mut s = Structure {
            table: vec![],
            theta,
            dt_s,
        };
        // The plain sums reach lags up to about 7 m; tabulate those.
        let reach = 8 * lags.last().copied().unwrap_or(0) + 8;
        s.table = (0..=reach)
            .map(|k| match k {
                0 => 0.0,
                k if k < below.len() => 0.5 * below[k],
                k => s.model(k),
            })
            .collect();
        s
    }

    /// The model's half MSD, its exponent at most 2 (no process with
    /// stationary increments grows faster: past 2 the "covariance" is not
    /// positive definite). A negative offset (a persistent walk's
    /// intercept, or an estimate of no noise that came out below zero) is
    /// not noise, and as a structure function it would be invalid (no
    /// process has it): the covariance is that of the walk without noise.
    fn model(&self, k: usize) -> f64 {
        let t = self.theta;
        0.5 * (t.offset.max(0.0) + t.power_with(k as f64 * self.dt_s, t.gamma.min(COVARIANCE_GAMMA_MAX)))
    }

    /// The crossover's half MSD less its power law `K t^gamma` (and less
    /// the offset) at `x` steps: what the power law's series leaves to
    /// plain differences, small and smooth far from the kinks (at gamma 1 the
    /// velocity's correlation, decaying as `e^(-t / tau)`). Zero for the
    /// power law.
    fn bend(&self, x: f64) -> f64 {
        let t = self.theta;
        if t.tau_s.is_none() {
            return 0.0;
        }
        let g = t.gamma.min(COVARIANCE_GAMMA_MAX);
        let t_s = x * self.dt_s;
        0.5 * (t.power_with(t_s, g) - t.prefactor * t_s.powf(g))
    }

    pub(crate) fn at(&self, k: i64) -> f64 {
        let k = k.unsigned_abs() as usize;
        match self.table.get(k) {
            Some(&v) => v,
            None => self.model(k),
        }
    }
}

/// `Cov(TAMSD(m1), TAMSD(m2))` for one trajectory of `points` points of a
/// 2-D Gaussian process with independent, identical coordinates and
/// stationary increments of structure function `s`:
/// `4 / ((N - m1)(N - m2)) sum_{i, j} c(i - j)^2`, `c` the covariance of one
/// coordinate's increments over `m1` and `m2`. The double sum is a single sum
/// over `u = i - j` weighted by how many pairs share it; it is exact where `c`
/// has its kinks (`|u| <= m1 + m2`) and a trapezoid on a geometric grid beyond,
/// where `c` is smooth.
fn tamsd_covariance(s: &Structure, lags: &[usize], points: usize, split: &ScaleSplit) -> Vec<Vec<f64>> {
    let k = lags.len();
    let mut c = vec![vec![0.0; k]; k];
    for a in 0..k {
        for b in a..k {
            let v = covariance_entry(s, lags[a], lags[b], points, split.s[a] * split.s[b]);
            c[a][b] = v;
            c[b][a] = v;
        }
    }
    c
}

/// One entry of [`tamsd_covariance`] less its shared scale `4 kappa^2`
/// (`kappa` 0: the whole entry).
pub(crate) fn covariance_entry(s: &Structure, m1: usize, m2: usize, points: usize, kappa: f64) -> f64 {
    let (m1, m2, n) = (m1 as i64, m2 as i64, points as i64);
    let (n1, n2) = (n - m1, n - m2);
    // Near the kinks, the plain second difference of the structure function
    // (measured below the fit range, the model above).
    let c_near = |u: i64| 0.5 * (s.at(u + m1) + s.at(u - m2) - s.at(u + m1 - m2) - s.at(u));
    // Far from them, the model's power law alone (the offset's second
    // difference is zero), by a series that does not cancel: the plain
    // difference of four values of size u^gamma loses (u / m)^2 of its digits,
    // and a straight walk's covariance is nearly of rank one, its information
    // in the last digits. A crossover's bend from that power law, small and
    // decaying, keeps its digits in plain differences.
    let gamma = s.theta.gamma.min(COVARIANCE_GAMMA_MAX);
    let scale = 0.25 * s.theta.prefactor * s.dt_s.powf(gamma);
    let (h1, h2) = (m1 as f64, m2 as f64);
    let c_far = |u: i64| {
        let x0 = if u > 0 { u - m2 } else { -u - m1 } as f64;
        let bend = 0.5 * (s.bend(x0 + h1 + h2) - s.bend(x0 + h1) - s.bend(x0 + h2) + s.bend(x0));
        scale * power_second_difference(x0, h1, h2, gamma) + bend
    };
    let pairs = |u: i64| (n1.min(n2 + u) - u.max(0)).max(0) as f64;
    let (lo, hi) = (-(n2 - 1), n1 - 1);
    // From here on `x0 >= 2 (m1 + m2)`: the series converges as 2^-j.
    let edge = 3 * (m1 + m2) + 2;
    // `c^2 - kappa^2` as a product, which keeps its digits where `c` is
    // nearly `kappa` (a straight walk far from the kinks).
    let square = |c: f64| (c - kappa) * (c + kappa);
    let mut sum: f64 = ((-edge).max(lo)..=edge.min(hi))
        .map(|u| pairs(u) * square(c_near(u)))
        .sum();
    let far = |u: i64| pairs(u) * square(c_far(u));
    if hi > edge {
        sum += smooth_sum(far, edge + 1, hi);
    }
    if -lo > edge {
        sum += smooth_sum(|u| far(-u), edge + 1, -lo);
    }
    4.0 * sum / (n1 as f64 * n2 as f64)
}

/// `(x + h1 + h2)^g - (x + h1)^g - (x + h2)^g + x^g` for `x >= 2 (h1 + h2)`,
/// by the binomial series `sum_{j >= 2} C(g, j) x^(g - j) ((h1 + h2)^j - h1^j - h2^j)`,
/// whose terms shrink at least as 2^-j (exact, two terms, for g = 2).
fn power_second_difference(x: f64, h1: f64, h2: f64, g: f64) -> f64 {
    let h12 = h1 + h2;
    // C(g, j) x^(g - j) by recurrence from j = 1.
    let mut coef = g * x.powf(g - 1.0);
    let (mut p12, mut p1, mut p2) = (h12, h1, h2);
    let mut sum = 0.0;
    for j in 2..200 {
        coef *= (g - (j - 1) as f64) / (j as f64 * x);
        p12 *= h12;
        p1 *= h1;
        p2 *= h2;
        let term = coef * (p12 - p1 - p2);
        sum += term;
        if term == 0.0 || term.abs() <= 1e-17 * sum.abs() {
            break;
        }
    }
    sum
}

/// `sum_{u=a}^{b} f(u)` for a smooth `f`: trapezoid over integer points
/// spaced 1/64 of their distance from 0, plus the end corrections, so that
/// it is exact where the spacing is 1.
fn smooth_sum(f: impl Fn(i64) -> f64, a: i64, b: i64) -> f64 {
    let (mut u, mut fu) = (a, f(a));
    let mut total = 0.5 * fu;
    while u < b {
        let next = (u + (u / 64).max(1)).min(b);
        let fnext = f(next);
        total += (next - u) as f64 * 0.5 * (fu + fnext);
        (u, fu) = (next, fnext);
    }
    total + 0.5 * fu
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Qian et al. (1991): for 1-D Brownian motion without noise,
    /// `Var(TAMSD(m)) / MSD(m)^2 = (2 m^2 + 1) / (3 m (N - m + 1))`-ish for
    /// `m << N`: about `4 m / (3 N)` in 1-D, half of that in 2-D. The sum
    /// here must reproduce it.
    #[test]
    fn brownian_tamsd_variance_matches_the_known_formula() {
        let theta = Theta {
            offset: 0.0,
            prefactor: 1.0,
            gamma: 1.0,
            tau_s: None,
        };
        let n = 100_000;
        let lags = [10usize, 100, 1000];
        let s = Structure::new(&[0.0], theta, 1.0, &lags);
        for &m in &lags {
            let var = covariance_entry(&s, m, m, n, 0.0);
            let rel = var / (m as f64).powi(2);
            let want = 2.0 * m as f64 / (3.0 * n as f64);
            assert!((rel / want - 1.0).abs() < 0.02, "lag {m}: {rel} vs {want}");
        }
    }

    /// The geometric-grid sum agrees with the plain sum for fractional
    /// Brownian motion, where the covariance has a long tail.
    #[test]
    fn smooth_sum_matches_the_exact_sum() {
        let theta = Theta {
            offset: 1e-3,
            prefactor: 1.0,
            gamma: 1.5,
            tau_s: None,
        };
        let lags = [3usize, 40];
        let s = Structure::new(&[0.0, 1.0, 2.0], theta, 1.0, &lags);
        let f = |u: i64| (u as f64).powf(-0.7);
        let exact: f64 = (10..=50_000).map(f).sum();
        assert!((smooth_sum(f, 10, 50_000) / exact - 1.0).abs() < 1e-4);
        let v = covariance_entry(&s, 3, 40, 20_000, 0.0);
        assert!(v.is_finite() && v > 0.0);
    }

    #[test]
    fn power_series_equals_the_plain_difference() {
        for g in [0.5, 1.0, 1.5, 2.0, 2.7] {
            let (x, h1, h2) = (50.0f64, 7.0, 13.0);
            let plain = (x + h1 + h2).powf(g) - (x + h1).powf(g) - (x + h2).powf(g) + x.powf(g);
            let series = power_second_difference(x, h1, h2, g);
            assert!(
                (series - plain).abs() <= 1e-10 * plain.abs().max(1e-12),
                "g {g}: {series} vs {plain}"
            );
        }
    }
}
