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
//! a correlated random walk; [`crate::gls_covariance`]), iterated until gamma
//! settles. The covariance of the estimate, `(J^T C^-1 J)^-1`, gives the
//! interval. Where the data refuse one power law over the lags (a persistent
//! walk's crossover from ballistic to diffusive), the crossover model
//! `offset + K t^gamma g(t / tau)^(2 - gamma)` ([`crate::msd_model`]) is
//! fitted the same way, gamma its long-time exponent.

use serde::Serialize;

use crate::error::AnalysisError;
use crate::gamma::log_spaced_lags;
use crate::gls_covariance::{covariance_entry, ensemble_covariance, Structure, COVARIANCE_GAMMA_MAX};
use crate::msd_model::{crossover_g, crossover_log_slope, MsdModel, Theta};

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

/// The GLS fit of `MSD(t) = offset + K t^gamma`, or of the crossover
/// `offset + K t^gamma g(t / tau)^(2 - gamma)` where the power law is refused.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GlsFit {
    /// The model fitted (`power-law`, or `crossover` where the data refused
    /// the power law: `power_law_refused` says why).
    pub model: MsdModel,
    /// The MSD exponent (the crossover's: the long-time one, past `tau`).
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
    /// The crossover time `tau`, seconds (`crossover` only): ballistic below
    /// it, `t^gamma` well above (a correlated random walk's persistence time
    /// at gamma 1).
    pub tau_s: Option<f64>,
    /// Standard error of `tau`, seconds (`crossover` only).
    pub tau_stderr_s: Option<f64>,
    /// Why one power law was refused over these lags (`crossover` only).
    pub power_law_refused: Option<String>,
    /// The lags fitted, steps.
    pub lags: Vec<usize>,
    /// Re-weightings until gamma settled.
    pub iterations: usize,
    /// The whitened residual sum of squares over its degrees of freedom
    /// (near 1 when the model and its covariance describe the data).
    pub reduced_chi2: f64,
    /// The chance of a whitened residual at least that large were the walk
    /// the fitted model: `P(chi^2_dof > reduced_chi2 * dof)`, `dof` the
    /// lags less the model's parameters (3, or 4 for the crossover; tiny:
    /// the model does not describe the MSD over the lags).
    pub p_value: f64,
}

impl GlsFit {
    /// The fitted model's MSD at lag `t_s` seconds, m^2 (the line drawn over
    /// the measured MSD).
    pub fn msd_at(&self, t_s: f64) -> f64 {
        self.theta().msd(t_s)
    }

    fn theta(&self) -> Theta {
        Theta {
            offset: self.offset_m2,
            prefactor: self.prefactor,
            gamma: self.gamma,
            tau_s: self.tau_s,
        }
    }
}

/// The largest reduced chi-square of a fit [`fit_gls`] returns: the model
/// off by about three of its standard errors at every lag.
pub const MAX_REDUCED_CHI2: f64 = 10.0;

/// Fits `offset + K t^gamma` to the ensemble mean of `inputs`' TAMSD at
/// log-spaced lags from `range.0` to `range.1` steps of `dt_s` seconds; where
/// that power law fails or is refused (reduced chi-square over
/// [`MAX_REDUCED_CHI2`], gamma at the edge of its range), the crossover
/// model over the same lags. Fails with fewer than 4 lags, or when neither
/// model fits (the reasons of both in the message).
pub fn fit_gls(inputs: &[GlsInput], range: (usize, usize), dt_s: f64) -> Result<GlsFit, AnalysisError> {
    let data = Data::new(inputs, range, dt_s)?;
    // The sharpest metric first; where the power law is refused with it,
    // again with the coarser ridge (the data's last digits, which the
    // sharp metric weighs, can refuse a straight walk of 10^5 points: 1 of
    // 200, reduced chi-square 32).
    let refused = match fit_model(&data, MsdModel::PowerLaw, SHARP_RIDGE)
        .or_else(|_| fit_model(&data, MsdModel::PowerLaw, COARSE_RIDGE))
    {
        Ok(fit) => return Ok(fit),
        Err(why) => why,
    };
    // The crossover needs a degree of freedom beyond its four parameters.
    if data.lags.len() <= MsdModel::Crossover.parameters() {
        return Err(degenerate(&refused));
    }
    match fit_model(&data, MsdModel::Crossover, SHARP_RIDGE) {
        Ok(fit) => Ok(GlsFit {
            power_law_refused: Some(refused),
            ..fit
        }),
        Err(why) => Err(degenerate(&format!(
            "{refused}; nor does a crossover from ballistic to a power law (offset + K t^gamma g(t/tau)^(2-gamma)): {why}"
        ))),
    }
}

/// The measured MSD at the fitted lags, and what the covariance needs.
struct Data<'a> {
    inputs: &'a [GlsInput<'a>],
    range: (usize, usize),
    dt_s: f64,
    lags: Vec<usize>,
    /// The lags, seconds.
    t: Vec<f64>,
    /// The ensemble-mean TAMSD at `lags`, m^2, and its logarithm.
    y: Vec<f64>,
    log_y: Vec<f64>,
    /// The ensemble-mean TAMSD below the fit range (lags 0 .. range.0).
    below: Vec<f64>,
    /// Straight motion's noise, `(4 MSD(1) - MSD(2)) / 3` (where the power
    /// law cancels at gamma 2), at least 0, m^2.
    straight_noise_m2: f64,
}

impl<'a> Data<'a> {
    fn new(inputs: &'a [GlsInput<'a>], range: (usize, usize), dt_s: f64) -> Result<Data<'a>, AnalysisError> {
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
        if y.iter().any(|&v| config::limits::positive(v).is_err()) {
            return Err(degenerate(
                "the MSD is zero at a fitted lag (a walker that does not move)",
            ));
        }
        Ok(Data {
            inputs,
            range,
            dt_s,
            t: lags.iter().map(|&l| l as f64 * dt_s).collect(),
            log_y: y.iter().map(|v| v.ln()).collect(),
            // Below the fit range the structure function is the measured
            // TAMSD (the model need not hold there: ballistic or noisy
            // short lags).
            below: (0..range.0).map(mean_at).collect(),
            straight_noise_m2: ((4.0 * mean_at(1) - mean_at(2)) / 3.0).max(0.0),
            lags,
            y,
        })
    }

    /// The range `ln tau` is searched in: two decades either side of the
    /// fitted lags.
    fn ln_tau_bounds(&self) -> (f64, f64) {
        ((self.t[0] / 100.0).ln(), (100.0 * self.t[self.t.len() - 1]).ln())
    }
}

/// Fits `model` by GLS, re-weighting until gamma settles; the reason where
/// it fails or the data refuse it.
fn fit_model(d: &Data, model: MsdModel, first_ridge: f64) -> Result<GlsFit, String> {
    let mut theta = match model {
        MsdModel::PowerLaw => start_from_ols(&d.t, &d.y)?,
        MsdModel::Crossover => start_crossover(d)?,
    };
    // Straight motion's covariance (below) is the power law's: a crossover
    // is by definition not straight.
    let straight = model == MsdModel::PowerLaw;
    let band = crate::gamma::MIN_REGIME_BAND;
    // The log-log line's gamma has no error yet: near 2 it starts from
    // straight motion's covariance.
    let mut theta_cov = if straight && theta.gamma >= COVARIANCE_GAMMA_MAX - band {
        Theta {
            gamma: COVARIANCE_GAMMA_MAX,
            offset: d.straight_noise_m2,
            ..theta
        }
    } else {
        theta
    };
    let mut iterations = 0;
    let mut fit;
    let mut settled;
    loop {
        iterations += 1;
        let metric = metric_at(d, theta_cov, first_ridge)?;
        fit = marquardt(&metric, d, model, theta)?;
        settled = (fit.theta.gamma - theta.gamma).abs() < 1e-7;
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
        // not taken from the fit, whose offset may come out near zero and
        // give a covariance of no noise, which holds the fit where it is.
        theta_cov = if straight
            && theta.gamma >= COVARIANCE_GAMMA_MAX - band
            && 3.0 * fit.cov[2][2].max(0.0).sqrt() <= band
        {
            Theta {
                prefactor: data_prefactor(&d.t, &d.y, theta),
                gamma: COVARIANCE_GAMMA_MAX,
                offset: d.straight_noise_m2,
                tau_s: None,
            }
        } else {
            theta
        };
        if settled || iterations == MAX_ITERATIONS {
            break;
        }
    }
    // An estimate that has not settled is judged by its own covariance, not
    // by the previous estimate's it was fitted with: a walk with pauses
    // swung between gamma 3 and 2.006, and the covariance of the one made
    // the other's misfit (three times the MSD at 30 s) look like a reduced
    // chi-square of 0.5.
    if !settled {
        let metric = metric_at(d, theta_cov, first_ridge)?;
        fit.chi2 =
            chi2_at(&metric, d, theta).ok_or_else(|| "the model is not positive at every lag".to_string())?;
    }
    let (lo, hi) = (d.range.0, d.range.1);
    if theta.gamma <= GAMMA_MIN + 1e-6 || theta.gamma >= GAMMA_MAX - 1e-6 {
        return Err(match model {
            MsdModel::PowerLaw => format!(
                "gamma ran to the edge of its range ({:.2}): the MSD is not one power law over lags {lo}..{hi} steps \
                 (a crossover, or stops and goes); give a --lag-range within one regime",
                theta.gamma
            ),
            MsdModel::Crossover => format!("its gamma ran to the edge of its range ({:.2})", theta.gamma),
        });
    }
    if let Some(tau) = theta.tau_s {
        // Past the longest lag the data show no long-time regime, and its
        // gamma would be an extrapolation.
        if tau >= d.t[d.t.len() - 1] || tau.ln() <= d.ln_tau_bounds().0 + 1e-6 {
            return Err(format!(
                "its crossover time ({tau:.3} s) is not within lags {:.3}..{:.3} s",
                d.t[0],
                d.t[d.t.len() - 1]
            ));
        }
    }
    let dof = (d.lags.len() - model.parameters()) as f64;
    let p_value = crate::special::chi2_sf(fit.chi2, dof);
    // A fit that misses the data by several of its own standard errors is
    // no estimate, however narrow its interval: a persistent walk's
    // crossover (ballistic, then bending) fitted by one power law over lags
    // 1..900 came out gamma 0.07 +- 0.04, its offset a hundred times the
    // MSD at one step, its reduced chi-square 3000. The p-value is too
    // strict a test (the covariance is Gaussian and first-order in the
    // logarithm): refusing p < 0.001 (with negative offsets over half the
    // first lag's MSD) sent enough of 30 Brownian walks of 10^4 points to
    // OLS to raise GLS's spread over them from 0.016 to 0.027.
    if fit.chi2 / dof > MAX_REDUCED_CHI2 {
        return Err(match model {
            MsdModel::PowerLaw => format!(
                "one power law does not describe the MSD over lags {lo}..{hi} steps (reduced chi-square {:.0}, \
                 p = {p_value:.1e}: a crossover, such as a persistent walk's from ballistic to diffusive); \
                 give a --lag-range within one regime",
                fit.chi2 / dof
            ),
            MsdModel::Crossover => format!("reduced chi-square {:.0}, p = {p_value:.1e}", fit.chi2 / dof),
        });
    }
    let sd = |i: usize| fit.cov[i][i].max(0.0).sqrt();
    Ok(GlsFit {
        model,
        gamma: theta.gamma,
        gamma_stderr: sd(2),
        prefactor: theta.prefactor,
        offset_m2: theta.offset,
        offset_stderr_m2: sd(0) * d.y[0],
        // `ln tau`'s standard error times tau.
        tau_s: theta.tau_s,
        tau_stderr_s: theta.tau_s.map(|tau| sd(3) * tau),
        power_law_refused: None,
        reduced_chi2: fit.chi2 / dof,
        p_value,
        lags: d.lags.clone(),
        iterations,
    })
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

/// The inverse covariance of `ln TAMSD` at the data's lags for the walk
/// `theta_cov` describes (`R + w w^T`, or the whole covariance where `R`
/// alone is not positive definite).
fn metric_at(d: &Data, theta_cov: Theta, first_ridge: f64) -> Result<Metric, String> {
    let mean: Vec<f64> = d.t.iter().map(|&t| theta_cov.msd(t)).collect();
    let (rest, scale_part) = ensemble_covariance(d.inputs, &d.lags, &d.below, theta_cov, d.dt_s);
    let w: Vec<f64> = scale_part.iter().zip(&mean).map(|(v, m)| v / m).collect();
    // Without noise a straight walk of known velocity has no fluctuation
    // left (`R` zero): the first estimate's, offset 0.
    match cholesky(&log_covariance(&rest, &mean), first_ridge) {
        Ok(chol) => Ok(Metric::new(chol, &w)),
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
            Ok(Metric::new(
                cholesky(&log_covariance(&whole, &mean), first_ridge)?,
                &vec![0.0; w.len()],
            ))
        }
    }
}

/// The whitened residual sum of squares of `theta` against the data in
/// `metric`; `None` where the model is not positive at every lag.
fn chi2_at(metric: &Metric, d: &Data, theta: Theta) -> Option<f64> {
    let r: Vec<f64> =
        d.t.iter()
            .zip(&d.log_y)
            .map(|(&t, ly)| {
                let m = theta.msd(t);
                (m > 0.0).then(|| ly - m.ln())
            })
            .collect::<Option<_>>()?;
    let white = metric.whiten(&r);
    Some(metric.inner(&white, &white))
}

/// A fit at fixed weights: the parameters, their covariance (in
/// `offset / scale`, `ln K`, `gamma` and the crossover's `ln tau`) and the
/// whitened residual sum of squares.
struct WeightedFit {
    theta: Theta,
    cov: Vec<Vec<f64>>,
    chi2: f64,
}

/// Levenberg-Marquardt on `ln MSD(t)` of `model` against the data's `ln y`
/// in the inverse covariance `metric`, from `start`. Parameters
/// `offset / y[0]` (so that they are of order one), `ln K` (K stays
/// positive), `gamma` and, for the crossover, `ln tau`.
fn marquardt(metric: &Metric, d: &Data, model: MsdModel, start: Theta) -> Result<WeightedFit, String> {
    let n = model.parameters();
    let scale = d.y[0];
    let (ln_tau_min, ln_tau_max) = d.ln_tau_bounds();
    let to_theta = |p: &[f64]| Theta {
        offset: p[0] * scale,
        prefactor: p[1].exp(),
        gamma: p[2],
        tau_s: (n == 4).then(|| p[3].exp()),
    };
    // Whitened residuals and Jacobian at p; None where the model is not
    // positive at every lag or a parameter leaves its range.
    let evaluate = |p: &[f64]| -> Option<(Vec<f64>, Vec<Vec<f64>>)> {
        let th = to_theta(p);
        if !(GAMMA_MIN..=GAMMA_MAX).contains(&th.gamma)
            || (n == 4 && !(ln_tau_min..=ln_tau_max).contains(&p[3]))
        {
            return None;
        }
        let power: Vec<f64> = d.t.iter().map(|&t| th.power_with(t, th.gamma)).collect();
        let m: Vec<f64> = power.iter().map(|pw| th.offset + pw).collect();
        if m.iter().any(|&v| config::limits::positive(v).is_err()) {
            return None;
        }
        let r: Vec<f64> = d.log_y.iter().zip(&m).map(|(ly, mi)| ly - mi.ln()).collect();
        // d ln MSD / d ln K: the power's share of the MSD.
        let share: Vec<f64> = power.iter().zip(&m).map(|(pw, mi)| pw / mi).collect();
        // d ln power / d gamma = ln t - ln g(t / tau); d ln power / d ln tau
        // = -(2 - gamma) d ln g / d ln x.
        let mut jac = vec![
            m.iter().map(|mi| scale / mi).collect::<Vec<f64>>(),
            share.clone(),
            share
                .iter()
                .zip(&d.t)
                .map(|(sh, &t)| sh * (t.ln() - th.tau_s.map_or(0.0, |tau| crossover_g(t / tau).ln())))
                .collect(),
        ];
        if let Some(tau) = th.tau_s {
            jac.push(
                share
                    .iter()
                    .zip(&d.t)
                    .map(|(sh, &t)| -sh * (2.0 - th.gamma) * crossover_log_slope(t / tau))
                    .collect(),
            );
        }
        Some((metric.whiten(&r), jac.iter().map(|c| metric.whiten(c)).collect()))
    };
    let normal = |jac: &[Vec<f64>]| -> Vec<Vec<f64>> {
        (0..n)
            .map(|a| (0..n).map(|b| metric.inner(&jac[a], &jac[b])).collect())
            .collect()
    };
    let mut p = vec![start.offset / scale, start.prefactor.ln(), start.gamma];
    if let Some(tau) = start.tau_s {
        p.push(tau.ln().clamp(ln_tau_min, ln_tau_max));
    }
    let (mut r, mut jac) = evaluate(&p).ok_or_else(|| "the starting model does not fit".to_string())?;
    let mut q = metric.inner(&r, &r);
    let mut lambda = 1e-3;
    for _ in 0..200 {
        let nm = normal(&jac);
        let g: Vec<f64> = jac.iter().map(|c| metric.inner(c, &r)).collect();
        let mut damped = nm.clone();
        for (a, row) in damped.iter_mut().enumerate() {
            row[a] += lambda * nm[a][a].max(1e-300);
        }
        let Some(inv) = invert(&damped) else {
            lambda *= 10.0;
            continue;
        };
        let step: Vec<f64> = (0..n).map(|a| (0..n).map(|b| inv[a][b] * g[b]).sum()).collect();
        let trial: Vec<f64> = p.iter().zip(&step).map(|(x, s)| x + s).collect();
        match evaluate(&trial) {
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
    let cov = invert(&normal(&jac)).ok_or_else(|| "the fit's information matrix is singular".to_string())?;
    Ok(WeightedFit {
        theta: to_theta(&p),
        cov,
        chi2: q,
    })
}

fn degenerate(why: &str) -> AnalysisError {
    AnalysisError::param("gamma_method", "gls", format!("the GLS fit failed: {why}"))
}

/// The crossover's starting point: unweighted fits of `ln MSD` (the identity
/// as the metric) from `tau` at 16 log-spaced times across the fitted lags
/// (gamma 1, no offset, `K` meeting the longest lag), the best of them. The
/// power law's refused fit is no start: it bends its offset against gamma.
fn start_crossover(d: &Data) -> Result<Theta, String> {
    let k = d.lags.len();
    let identity: Vec<Vec<f64>> = (0..k)
        .map(|i| (0..k).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    let metric = Metric::new(identity, &vec![0.0; k]);
    let (t0, t1) = (d.t[0], d.t[k - 1]);
    let mut best: Option<WeightedFit> = None;
    for j in 0..16 {
        let tau_s = t0 * (t1 / t0).powf(j as f64 / 15.0);
        let unit = Theta {
            offset: 0.0,
            prefactor: 1.0,
            gamma: 1.0,
            tau_s: Some(tau_s),
        };
        let start = Theta {
            prefactor: d.y[k - 1] / unit.power_with(t1, 1.0),
            ..unit
        };
        if let Ok(fit) = marquardt(&metric, d, MsdModel::Crossover, start) {
            if best.as_ref().is_none_or(|b| fit.chi2 < b.chi2) {
                best = Some(fit);
            }
        }
    }
    best.map(|b| b.theta)
        .ok_or_else(|| "no crossover fits the MSD, even unweighted".to_string())
}

/// `K` such that the model meets the measured `y` on average in logarithm
/// (one Newton step from `theta`'s, where the model is positive).
fn data_prefactor(t: &[f64], y: &[f64], theta: Theta) -> f64 {
    let (mut grad, mut curv) = (0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let power = theta.power_with(ti, theta.gamma);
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
fn start_from_ols(t: &[f64], y: &[f64]) -> Result<Theta, String> {
    let pts: Vec<(f64, f64)> = t
        .iter()
        .zip(y)
        .filter(|(_, &yi)| yi > 0.0)
        .map(|(&ti, &yi)| (ti.ln(), yi.ln()))
        .collect();
    if pts.len() < 3 {
        return Err("the MSD is zero at most fitted lags".into());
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
        tau_s: None,
    })
}

/// The range gamma is searched in: past 3 the MSD grows faster than any
/// physical walk's, below 0.01 it is flat.
const GAMMA_MIN: f64 = 0.01;
const GAMMA_MAX: f64 = 3.0;

/// The ridge the Cholesky factor tries first: a straight walk's noise
/// (its covariance once the random velocity is split off) is nearly the
/// same at every lag, the lags' correlation matrix within 1e-12 of
/// singular, and its information on gamma is in what sets them apart: a
/// ridge of 1e-12 there made the interval of 10^5-point straight walks
/// three spreads wide (coverage 100 %) and the estimate three times less
/// precise than this one (docs/analysis.md, straight motion).
const SHARP_RIDGE: f64 = 1e-15;

/// The first ridge of the retry where the sharp metric refuses the power
/// law (the first ridge before [`SHARP_RIDGE`] was).
const COARSE_RIDGE: f64 = 1e-12;

/// Lower Cholesky factor of `c`, through its correlation matrix with a tiny
/// ridge, `first_ridge` or the next larger one that succeeds: neighbouring
/// lags are nearly collinear, and a straight walk's TAMSD covariance is
/// nearly of rank one, its variances spanning many decades, so the ridge is
/// relative to each lag's own variance.
fn cholesky(c: &[Vec<f64>], first_ridge: f64) -> Result<Vec<Vec<f64>>, String> {
    let k = c.len();
    let sd: Vec<f64> = (0..k).map(|i| c[i][i].sqrt()).collect();
    if !sd.iter().all(|&s| config::limits::positive(s).is_ok()) {
        return Err("the MSD's covariance is zero or not finite".into());
    }
    for ridge in [SHARP_RIDGE, COARSE_RIDGE, 1e-9, 1e-6, 1e-4]
        .into_iter()
        .filter(|&r| r >= first_ridge)
    {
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
    Err("the MSD's covariance is not positive definite".into())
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

/// The inverse of a small square matrix (the fit's 3 or 4 parameters) by
/// Gauss-Jordan elimination with partial pivoting; `None` where it is
/// singular.
fn invert(m: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = m.len();
    let mut a: Vec<Vec<f64>> = m.to_vec();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for col in 0..n {
        let pivot = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        let pv = a[pivot][col];
        if !(pv.is_finite() && pv != 0.0) {
            return None;
        }
        a.swap(col, pivot);
        inv.swap(col, pivot);
        for j in 0..n {
            a[col][j] /= pv;
            inv[col][j] /= pv;
        }
        for i in (0..n).filter(|&i| i != col) {
            let f = a[i][col];
            if f != 0.0 {
                for j in 0..n {
                    a[i][j] -= f * a[col][j];
                    inv[i][j] -= f * inv[col][j];
                }
            }
        }
    }
    inv.iter().flatten().all(|v| v.is_finite()).then_some(inv)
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
    let s = Structure::new(below, fit.theta(), dt_s, lags);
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

    /// A persistent walk's exact MSD (Fürth's, the crossover at gamma 1,
    /// with noise) over lags from one step to seven persistence times: one
    /// power law is refused, the crossover recovers gamma, `tau` and the
    /// noise.
    #[test]
    fn exact_crossover_is_recovered_where_the_power_law_is_refused() {
        let (dt, n, tau) = (1.0 / 30.0, 9000, 4.0);
        let truth = Theta {
            offset: 1e-8,
            prefactor: 2.0 * 0.0187f64.powi(2) * tau,
            gamma: 1.0,
            tau_s: Some(tau),
        };
        let tamsd: Vec<f64> = (0..1000)
            .map(|k| if k == 0 { 0.0 } else { truth.msd(k as f64 * dt) })
            .collect();
        let fit = fit_gls(
            &[GlsInput {
                tamsd_by_lag: &tamsd,
                points: n,
            }],
            (1, 900),
            dt,
        )
        .unwrap();
        assert_eq!(fit.model, MsdModel::Crossover, "{fit:?}");
        assert!(
            fit.power_law_refused.as_ref().unwrap().contains("power law"),
            "{fit:?}"
        );
        assert!((fit.gamma - 1.0).abs() < 1e-4, "{fit:?}");
        assert!((fit.tau_s.unwrap() / tau - 1.0).abs() < 1e-3, "{fit:?}");
        assert!((fit.offset_m2 / 1e-8 - 1.0).abs() < 1e-3, "{fit:?}");
        assert!(
            fit.gamma_stderr > 0.0 && fit.tau_stderr_s.unwrap() > 0.0,
            "{fit:?}"
        );
        assert!((fit.msd_at(2.0) / truth.msd(2.0) - 1.0).abs() < 1e-6);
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
