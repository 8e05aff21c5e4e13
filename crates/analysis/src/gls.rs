//! Generalised least squares of the time-averaged MSD: gamma with an honest
//! interval. The TAMSD points at different lags are strongly correlated and
//! their variances grow with the lag, so an ordinary fit of `ln MSD` weighs
//! them wrongly and its error bar means little. Here the model
//! `MSD(t) = offset + K t^gamma` (the offset is the localisation noise,
//! `4 sigma^2` in 2-D, as in Michalet 2010, or the negative intercept of a
//! persistent walk past its persistence time) is fitted to the TAMSD points
//! with the covariance those points have when the walk is a Gaussian process
//! with stationary increments whose structure function is that model (exact
//! for Brownian and fractional Brownian motion with noise, asymptotically for
//! a correlated random walk), iterated until gamma settles. The covariance of
//! the estimate, `(J^T C^-1 J)^-1`, gives the interval.

use serde::Serialize;

use crate::error::AnalysisError;
use crate::gamma::log_spaced_lags;

/// Lags per decade fitted by GLS: the covariance carries the information
/// that more points would add, and nearer lags are almost collinear.
pub const GLS_LAGS_PER_DECADE: usize = 8;

/// At most this many re-weightings (each recomputes the covariance at the
/// latest estimate); gamma settles to 1e-6 in three or four.
const MAX_ITERATIONS: usize = 8;

/// The two-sided 95 % normal quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// One trajectory's time-averaged MSD, for [`fit_gls`].
#[derive(Debug, Clone, Copy)]
pub struct GlsInput<'a> {
    /// TAMSD at lags 0, 1, 2, ... steps (m^2), at least up to the fit range's end.
    pub tamsd_by_lag: &'a [f64],
    /// Points of the trajectory (its TAMSD at lag `m` averages `points - m` terms).
    pub points: usize,
}

/// The GLS fit of `MSD(t) = offset + K t^gamma`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GlsFit {
    /// The MSD exponent.
    pub gamma: f64,
    /// Its standard error from the model covariance.
    pub gamma_stderr: f64,
    /// `K`, m^2 / s^gamma.
    pub prefactor: f64,
    /// The fitted offset, m^2 (`4 sigma^2` of localisation noise in 2-D;
    /// negative for motion blur or a persistent walk's intercept).
    pub offset_m2: f64,
    /// Standard error of the offset, m^2.
    pub offset_stderr_m2: f64,
    /// The lags fitted, steps.
    pub lags: Vec<usize>,
    /// Re-weightings until gamma settled.
    pub iterations: usize,
    /// The whitened residual sum of squares over its degrees of freedom
    /// (near 1 when the model and its covariance describe the data).
    pub reduced_chi2: f64,
    /// The chance of a whitened residual at least that large were the walk
    /// the fitted power law: `P(chi^2_dof > reduced_chi2 * dof)`, `dof` the
    /// lags less 3 (tiny: the MSD is not one power law over the lags).
    pub p_value: f64,
}

/// The largest reduced chi-square of a fit [`fit_gls`] returns: the model
/// off by about three of its standard errors at every lag.
pub const MAX_REDUCED_CHI2: f64 = 10.0;

/// Fits `offset + K t^gamma` to the ensemble mean of `inputs`' TAMSD at
/// log-spaced lags from `range.0` to `range.1` steps of `dt_s` seconds.
/// Fails with fewer than 4 lags, or when no increasing power law fits.
pub fn fit_gls(inputs: &[GlsInput], range: (usize, usize), dt_s: f64) -> Result<GlsFit, AnalysisError> {
    let lags = log_spaced_lags(range.0, range.1, GLS_LAGS_PER_DECADE);
    let shortest = inputs
        .iter()
        .map(|i| i.points)
        .min()
        .ok_or(AnalysisError::Empty)?;
    if lags.len() < 4 || range.1 >= shortest || inputs.iter().any(|i| i.tamsd_by_lag.len() <= range.1) {
        return Err(AnalysisError::param(
            "lag_range",
            format!("{}:{} steps", range.0, range.1),
            format!(
                "a GLS fit of gamma needs at least 4 distinct lags inside the shortest trajectory ({shortest} points)"
            ),
        ));
    }
    let n = inputs.len() as f64;
    let mean_at = |k: usize| inputs.iter().map(|i| i.tamsd_by_lag[k]).sum::<f64>() / n;
    let y: Vec<f64> = lags.iter().map(|&l| mean_at(l)).collect();
    let t: Vec<f64> = lags.iter().map(|&l| l as f64 * dt_s).collect();
    // Below the fit range the structure function is the measured TAMSD (the
    // model need not hold there: ballistic or noisy short lags).
    let below: Vec<f64> = (0..range.0).map(mean_at).collect();
    if y.iter().any(|&v| config::limits::positive(v).is_err()) {
        return Err(degenerate(
            "the MSD is zero at a fitted lag (a walker that does not move)",
        ));
    }
    let log_y: Vec<f64> = y.iter().map(|v| v.ln()).collect();
    let mut theta = start_from_ols(&t, &y)?;
    // The log-log line's gamma has no error yet: near 2 it starts from
    // straight motion's covariance.
    let mut theta_cov = if theta.gamma >= COVARIANCE_GAMMA_MAX - crate::gamma::MIN_REGIME_BAND {
        Theta {
            gamma: COVARIANCE_GAMMA_MAX,
            offset: ((4.0 * mean_at(1) - mean_at(2)) / 3.0).max(0.0),
            ..theta
        }
    } else {
        theta
    };
    let mut iterations = 0;
    let mut fit;
    loop {
        iterations += 1;
        let mean = model(theta_cov, &t);
        let (rest, scale_part) = ensemble_covariance(inputs, &lags, &below, theta_cov, dt_s);
        let w: Vec<f64> = scale_part.iter().zip(&mean).map(|(v, m)| v / m).collect();
        // Without noise a straight walk of known velocity has no
        // fluctuation left (`R` zero): the first estimate's, offset 0.
        let metric = match cholesky(&log_covariance(&rest, &mean)) {
            Ok(chol) => Metric::new(chol, &w),
            Err(_) => {
                let whole: Vec<Vec<f64>> = rest
                    .iter()
                    .enumerate()
                    .map(|(a, row)| {
                        row.iter()
                            .enumerate()
                            .map(|(b, v)| v + scale_part[a] * scale_part[b])
                            .collect()
                    })
                    .collect();
                Metric::new(cholesky(&log_covariance(&whole, &mean))?, &vec![0.0; w.len()])
            }
        };
        fit = marquardt(&metric, &t, &log_y, theta, y[0])?;
        let settled = (fit.theta.gamma - theta.gamma).abs() < 1e-7;
        theta = fit.theta;
        // The covariance's own scale from the data: the fit leaves `ln K`
        // free along the walk's random overall scale (where the split puts
        // nearly all of its variance), so its `K` may wander by percents
        // with no change in the fit, and the weights with it.
        // And straight motion's covariance wherever the data cannot tell
        // the walk from straight (gamma within the narrowest band that
        // counts as ballistic, and known to a third of it: a walk known
        // less well, a short correlated walk, is not taken for straight
        // motion by its covariance): a power law
        // just below 2 is a walk whose velocity drifts over the track, and
        // that drift, not the localisation noise, would then set the
        // weights, so that the interval would widen the further the
        // estimate strays from 2.
        // Straight motion's noise is then read off the two shortest lags,
        // `(4 MSD(1) - MSD(2)) / 3` (the power law cancels at gamma 2), not
        // taken from the fit, whose offset may come out near zero and give
        // a covariance of no noise, which holds the fit where it is.
        let band = crate::gamma::MIN_REGIME_BAND;
        theta_cov =
            if theta.gamma >= COVARIANCE_GAMMA_MAX - band && 3.0 * fit.cov[2][2].max(0.0).sqrt() <= band {
                Theta {
                    prefactor: data_prefactor(&t, &y, theta),
                    gamma: COVARIANCE_GAMMA_MAX,
                    offset: ((4.0 * mean_at(1) - mean_at(2)) / 3.0).max(0.0),
                }
            } else {
                theta
            };
        if settled || iterations == MAX_ITERATIONS {
            break;
        }
    }
    if theta.gamma <= GAMMA_MIN + 1e-6 || theta.gamma >= GAMMA_MAX - 1e-6 {
        return Err(degenerate(&format!(
            "gamma ran to the edge of its range ({:.2}): the MSD is not one power law over lags {}..{} steps \
             (a crossover, or stops and goes); give a --lag-range within one regime",
            theta.gamma, range.0, range.1
        )));
    }
    let dof = (lags.len() - 3) as f64;
    let p_value = crate::special::chi2_sf(fit.chi2, dof);
    // A fit that misses the data by several of its own standard errors is
    // no estimate, however narrow its interval: a persistent walk's
    // crossover (ballistic, then bending) fitted over lags 1..900 came out
    // gamma 0.07 +- 0.04, its offset a hundred times the MSD at one step,
    // its reduced chi-square 3000. The p-value is too strict a test (the
    // covariance is Gaussian and first-order in the logarithm): refusing
    // p < 0.001 (with negative offsets over half the first lag's MSD) sent
    // enough of 30 Brownian walks of 10^4 points to OLS to
    // raise GLS's spread over them from 0.016 to 0.027.
    if fit.chi2 / dof > MAX_REDUCED_CHI2 {
        return Err(degenerate(&format!(
            "one power law does not describe the MSD over lags {}..{} steps (reduced chi-square {:.0}, \
             p = {p_value:.1e}: a crossover, such as a persistent walk's from ballistic to diffusive); \
             give a --lag-range within one regime",
            range.0,
            range.1,
            fit.chi2 / dof
        )));
    }
    Ok(GlsFit {
        gamma: theta.gamma,
        gamma_stderr: fit.cov[2][2].max(0.0).sqrt(),
        prefactor: theta.prefactor,
        offset_m2: theta.offset,
        offset_stderr_m2: fit.cov[0][0].max(0.0).sqrt() * y[0],
        reduced_chi2: fit.chi2 / dof,
        p_value,
        lags,
        iterations,
    })
}

/// `offset + K t^gamma` at each `t`.
fn model(theta: Theta, t: &[f64]) -> Vec<f64> {
    t.iter()
        .map(|&ti| theta.offset + theta.prefactor * ti.powf(theta.gamma))
        .collect()
}

/// The covariance of `ln TAMSD` to first order, `C_ij / (m_i m_j)`. The fit
/// is made on logarithms: a walk's random overall scale (a straight walk's
/// speed, a fractional walk's long memory) is then one constant that `ln K`
/// absorbs, where on the MSD itself the covariance it adds would make "all
/// of it is noise" a cheap fit; and the logarithm of a TAMSD is nearer
/// Gaussian than the TAMSD, a scaled chi-square.
fn log_covariance(c: &[Vec<f64>], mean: &[f64]) -> Vec<Vec<f64>> {
    c.iter()
        .enumerate()
        .map(|(i, row)| {
            row.iter()
                .enumerate()
                .map(|(j, v)| v / (mean[i] * mean[j]))
                .collect()
        })
        .collect()
}

/// A fit at fixed weights: the parameters, their covariance (in
/// `offset / scale`, `ln K`, `gamma`) and the whitened residual sum of squares.
struct WeightedFit {
    theta: Theta,
    cov: [[f64; 3]; 3],
    chi2: f64,
}

/// The inner product of the inverse covariance `(R + w w^T)^-1`, `R` the
/// covariance without the walk's random overall scale (of rank one, `w`):
/// vectors are whitened by `R`'s Cholesky factor and the rank-one part
/// enters by Sherman-Morrison. Exact, and stable where the plain factor of
/// `R + w w^T` is not: for a straight walk `w w^T` outweighs `R` by many
/// decades and a ridge small enough not to matter there swamps `R`.
struct Metric {
    chol: Vec<Vec<f64>>,
    /// `L^-1 w` over its length (zero where `w` is).
    unit: Vec<f64>,
    /// `1 / (1 + |L^-1 w|^2)`: the weight left along `unit`.
    along: f64,
}

impl Metric {
    fn new(chol: Vec<Vec<f64>>, w: &[f64]) -> Metric {
        let w_white = solve_lower(&chol, w);
        let norm2 = dot(&w_white, &w_white);
        let unit = if norm2 > 0.0 {
            w_white.iter().map(|v| v / norm2.sqrt()).collect()
        } else {
            w_white
        };
        Metric {
            chol,
            unit,
            along: 1.0 / (1.0 + norm2),
        }
    }

    fn whiten(&self, v: &[f64]) -> Vec<f64> {
        solve_lower(&self.chol, v)
    }

    /// `a^T (R + w w^T)^-1 b` for whitened `a` and `b`: their parts across
    /// `unit` at full weight, along it at `along`. The parts across are
    /// formed as vectors, not as `a.b - (a.u)(u.b)`, which would lose the
    /// digits of a vector nearly along `unit` (the fit's `ln K`).
    fn inner(&self, a: &[f64], b: &[f64]) -> f64 {
        let (au, bu) = (dot(a, &self.unit), dot(b, &self.unit));
        let across =
            |v: &[f64], vu: f64| -> Vec<f64> { v.iter().zip(&self.unit).map(|(x, u)| x - vu * u).collect() };
        dot(&across(a, au), &across(b, bu)) + self.along * au * bu
    }
}

/// Levenberg-Marquardt on `ln(offset + K t^gamma)` against `log_y` in the
/// inverse covariance `metric`, from `start`. Parameters `offset / scale` (so that the three are
/// of order one), `ln K` (K stays positive) and `gamma`.
fn marquardt(
    metric: &Metric,
    t: &[f64],
    log_y: &[f64],
    start: Theta,
    scale: f64,
) -> Result<WeightedFit, AnalysisError> {
    let to_theta = |p: [f64; 3]| Theta {
        offset: p[0] * scale,
        prefactor: p[1].exp(),
        gamma: p[2],
    };
    // Whitened residuals and Jacobian at p; None where the model is not
    // positive at every lag or gamma leaves its range.
    let evaluate = |p: [f64; 3]| -> Option<(Vec<f64>, [Vec<f64>; 3])> {
        let th = to_theta(p);
        if !(GAMMA_MIN..=GAMMA_MAX).contains(&th.gamma) {
            return None;
        }
        let m = model(th, t);
        if m.iter().any(|&v| config::limits::positive(v).is_err()) {
            return None;
        }
        let r: Vec<f64> = log_y.iter().zip(&m).map(|(ly, mi)| ly - mi.ln()).collect();
        let power: Vec<f64> = t
            .iter()
            .zip(&m)
            .map(|(&ti, mi)| th.prefactor * ti.powf(th.gamma) / mi)
            .collect();
        let jac = [
            m.iter().map(|mi| scale / mi).collect::<Vec<f64>>(),
            power.clone(),
            power.iter().zip(t).map(|(pw, ti)| pw * ti.ln()).collect(),
        ];
        Some((metric.whiten(&r), jac.map(|c| metric.whiten(&c))))
    };
    let normal = |jac: &[Vec<f64>; 3]| {
        let mut n = [[0.0; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                n[a][b] = metric.inner(&jac[a], &jac[b]);
            }
        }
        n
    };
    let mut p = [start.offset / scale, start.prefactor.ln(), start.gamma];
    let (mut r, mut jac) = evaluate(p).ok_or_else(|| degenerate("the starting power law does not fit"))?;
    let mut q = metric.inner(&r, &r);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let n = normal(&jac);
        let g: Vec<f64> = jac.iter().map(|c| metric.inner(c, &r)).collect();
        let mut damped = n;
        for (a, row) in damped.iter_mut().enumerate() {
            row[a] += lambda * n[a][a].max(1e-300);
        }
        let Some(inv) = invert3(&damped) else {
            lambda *= 10.0;
            continue;
        };
        let step: Vec<f64> = (0..3).map(|a| (0..3).map(|b| inv[a][b] * g[b]).sum()).collect();
        let trial = [p[0] + step[0], p[1] + step[1], p[2] + step[2]];
        match evaluate(trial) {
            Some((tr, tj)) if metric.inner(&tr, &tr) <= q => {
                let qt = metric.inner(&tr, &tr);
                let small = step[2].abs() < 1e-10 && q - qt <= 1e-14 * q.max(1e-300);
                (p, r, jac, q) = (trial, tr, tj, qt);
                lambda = (lambda / 10.0).max(1e-12);
                if small {
                    break;
                }
            }
            _ => {
                lambda *= 10.0;
                if lambda > 1e12 {
                    break;
                }
            }
        }
    }
    let cov = invert3(&normal(&jac)).ok_or_else(|| degenerate("the fit's information matrix is singular"))?;
    Ok(WeightedFit {
        theta: to_theta(p),
        cov,
        chi2: q,
    })
}

/// Model parameters.
#[derive(Debug, Clone, Copy)]
struct Theta {
    offset: f64,
    prefactor: f64,
    gamma: f64,
}

fn degenerate(why: &str) -> AnalysisError {
    AnalysisError::param("gamma_method", "gls", format!("the GLS fit failed: {why}"))
}

/// `K` such that `offset + K t^gamma` meets the measured `y` on average in
/// logarithm (one Newton step from `theta`'s, where the model is positive).
fn data_prefactor(t: &[f64], y: &[f64], theta: Theta) -> f64 {
    let (mut grad, mut curv) = (0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let power = theta.prefactor * ti.powf(theta.gamma);
        let m = theta.offset + power;
        if m > 0.0 {
            // d ln m / d ln K.
            let d = power / m;
            grad += d * (yi.ln() - m.ln());
            curv += d * d;
        }
    }
    if curv > 0.0 {
        theta.prefactor * (grad / curv).exp()
    } else {
        theta.prefactor
    }
}

/// The starting point: a log-log least-squares line, no offset.
fn start_from_ols(t: &[f64], y: &[f64]) -> Result<Theta, AnalysisError> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(_, &yi)| yi > 0.0)
        .map(|(&ti, &yi)| (ti.ln(), yi.ln()))
        .collect();
    if pts.len() < 3 {
        return Err(degenerate("the MSD is zero at most fitted lags"));
    }
    let k = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / k;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / k;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let gamma = (sxy / sxx).clamp(GAMMA_MIN, GAMMA_MAX);
    Ok(Theta {
        offset: 0.0,
        prefactor: (my - gamma * mx).exp(),
        gamma,
    })
}

/// The range gamma is searched in: past 3 the MSD grows faster than any
/// physical walk's, below 0.01 it is flat.
const GAMMA_MIN: f64 = 0.01;
const GAMMA_MAX: f64 = 3.0;

/// The covariance of the ensemble-mean TAMSD at `lags` as `R + w w^T`, `w
/// w^T` the part of one group of equally long trajectories' random overall
/// scale (see [`ScaleSplit`]), `R` the rest: the trajectories are
/// independent, so it is `sum_i C_i / n^2`, `C_i` depending only on the
/// trajectory's length. Returns `(R, w)`.
fn ensemble_covariance(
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
struct ScaleSplit {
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
const COVARIANCE_GAMMA_MAX: f64 = 2.0;

/// The structure function of one coordinate, `S(k) = E[(x_{t+k} - x_t)^2]`:
/// half the 2-D MSD, measured below the fit range, the model from it on.
struct Structure {
    table: Vec<f64>,
    theta: Theta,
    dt_s: f64,
}

impl Structure {
    fn new(below: &[f64], theta: Theta, dt_s: f64, lags: &[usize]) -> Structure {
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
        0.5 * (t.offset.max(0.0)
            + t.prefactor * (k as f64 * self.dt_s).powf(t.gamma.min(COVARIANCE_GAMMA_MAX)))
    }

    fn at(&self, k: i64) -> f64 {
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
fn covariance_entry(s: &Structure, m1: usize, m2: usize, points: usize, kappa: f64) -> f64 {
    let (m1, m2, n) = (m1 as i64, m2 as i64, points as i64);
    let (n1, n2) = (n - m1, n - m2);
    // Near the kinks, the plain second difference of the structure function
    // (measured below the fit range, the model above).
    let c_near = |u: i64| 0.5 * (s.at(u + m1) + s.at(u - m2) - s.at(u + m1 - m2) - s.at(u));
    // Far from them, the model's power law alone (the offset's second
    // difference is zero), by a series that does not cancel: the plain
    // difference of four values of size u^gamma loses (u / m)^2 of its digits,
    // and a straight walk's covariance is nearly of rank one, its information
    // in the last digits.
    let gamma = s.theta.gamma.min(COVARIANCE_GAMMA_MAX);
    let scale = 0.25 * s.theta.prefactor * s.dt_s.powf(gamma);
    let (h1, h2) = (m1 as f64, m2 as f64);
    let c_far = |u: i64| {
        let x0 = if u > 0 { u - m2 } else { -u - m1 } as f64;
        scale * power_second_difference(x0, h1, h2, gamma)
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

/// Lower Cholesky factor of `c`, through its correlation matrix with a tiny
/// ridge: neighbouring lags are nearly collinear, and a straight walk's
/// TAMSD covariance is nearly of rank one, its variances spanning many
/// decades, so the ridge is relative to each lag's own variance.
fn cholesky(c: &[Vec<f64>]) -> Result<Vec<Vec<f64>>, AnalysisError> {
    let k = c.len();
    let sd: Vec<f64> = (0..k).map(|i| c[i][i].sqrt()).collect();
    if !sd.iter().all(|&s| config::limits::positive(s).is_ok()) {
        return Err(degenerate("the MSD's covariance is zero or not finite"));
    }
    for ridge in [1e-12, 1e-9, 1e-6, 1e-4] {
        let mut l = vec![vec![0.0; k]; k];
        let mut ok = true;
        'rows: for i in 0..k {
            for j in 0..=i {
                let mut v = c[i][j] / (sd[i] * sd[j]) + if i == j { ridge } else { 0.0 };
                v -= dot(&l[i][..j], &l[j][..j]);
                if i == j {
                    if v <= 0.0 {
                        ok = false;
                        break 'rows;
                    }
                    l[i][i] = v.sqrt();
                } else {
                    l[i][j] = v / l[j][j];
                }
            }
        }
        if ok {
            // C = D R D with D the standard deviations: L_C = D L_R.
            for (i, row) in l.iter_mut().enumerate() {
                for v in row.iter_mut() {
                    *v *= sd[i];
                }
            }
            return Ok(l);
        }
    }
    Err(degenerate("the MSD's covariance is not positive definite"))
}

/// `L^-1 v` by forward substitution.
fn solve_lower(l: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
    let mut x = vec![0.0; v.len()];
    for i in 0..v.len() {
        let s: f64 = (0..i).map(|p| l[i][p] * x[p]).sum();
        x[i] = (v[i] - s) / l[i][i];
    }
    x
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let cof = |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let det = m[0][0] * cof(1, 2, 1, 2) - m[0][1] * cof(1, 2, 0, 2) + m[0][2] * cof(1, 2, 0, 1);
    if !(det.is_finite() && det != 0.0) {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            // The (j, i) cofactor, signed.
            let rows: Vec<usize> = (0..3).filter(|&r| r != j).collect();
            let cols: Vec<usize> = (0..3).filter(|&c| c != i).collect();
            let minor = cof(rows[0], rows[1], cols[0], cols[1]);
            *v = if (i + j) % 2 == 0 { minor } else { -minor } / det;
        }
    }
    Some(inv)
}

/// The variance of one trajectory's TAMSD at each of `lags` over its square
/// mean, as the fitted Gaussian model predicts it: the ergodicity breaking
/// parameter an ensemble of such walks would show.
pub fn model_ergodicity_breaking(
    fit: &GlsFit,
    below: &[f64],
    lags: &[usize],
    points: usize,
    dt_s: f64,
) -> Vec<f64> {
    let theta = Theta {
        offset: fit.offset_m2,
        prefactor: fit.prefactor,
        gamma: fit.gamma,
    };
    let s = Structure::new(below, theta, dt_s, lags);
    lags.iter()
        .map(|&m| {
            let mean = 2.0 * s.at(m as i64);
            covariance_entry(&s, m, m, points, 0.0) / (mean * mean)
        })
        .collect()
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

    #[test]
    fn exact_power_law_with_offset_is_recovered() {
        let dt = 0.1;
        let n = 10_000;
        let tamsd: Vec<f64> = (0..2000)
            .map(|k| {
                if k == 0 {
                    0.0
                } else {
                    2e-4 + 3.0 * (k as f64 * dt).powf(1.3)
                }
            })
            .collect();
        let fit = fit_gls(
            &[GlsInput {
                tamsd_by_lag: &tamsd,
                points: n,
            }],
            (10, 1000),
            dt,
        )
        .unwrap();
        assert!((fit.gamma - 1.3).abs() < 1e-6, "{fit:?}");
        assert!((fit.offset_m2 - 2e-4).abs() < 1e-6, "{fit:?}");
        assert!(fit.gamma_stderr > 0.0 && fit.gamma_stderr < 0.1, "{fit:?}");
    }

    #[test]
    fn too_few_lags_is_an_error_naming_the_range() {
        let tamsd = vec![0.0, 1.0, 2.0, 3.0];
        let err = fit_gls(
            &[GlsInput {
                tamsd_by_lag: &tamsd,
                points: 4,
            }],
            (1, 2),
            1.0,
        )
        .unwrap_err();
        assert!(err.to_string().contains("1:2 steps"), "{err}");
    }
}
