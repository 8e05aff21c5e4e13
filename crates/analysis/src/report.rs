//! The whole analysis of one trajectory or an ensemble in one call
//! ([`analyze`]), its parameters and its result ([`Report`], serialised as
//! `analysis.json`).

use serde::Serialize;

use crate::correlation::{forward_velocities, kurtosis_time_avg, psd_from_vacf, vacf_time_avg, Spectrum};
use crate::error::AnalysisError;
use crate::gamma::{
    ergodicity_breaking, estimate_gamma, local_slopes, log_spaced_lags, resolve_lag_range,
    ErgodicityBreaking, GammaEstimate, GammaMethod, GammaParams, LocalSlope,
};
use crate::msd::{ensemble_curve, ensemble_msd, mean_std, tamsd, MsdCurve};
use crate::pauses::{moving_steps, moving_time_path, pauses, PauseParams, Pauses};
use crate::stats::{
    convex_hull_area_m2, directional_change_deg_s, emax, fractal_dimension, report_lags, sinuosity_per_m,
    speeds_m_s, step_lengths_m, straightness, MeanSd,
};
use crate::trajectory::Trajectory;
use crate::turns::{
    rediscretize, turn_histogram, turn_symmetry, turning_angles, Histogram, TurnReference, TurnSymmetry,
};

/// What [`analyze`] computes and how.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisParams {
    /// Resample every trajectory to this time step (s) first. `None`: keep
    /// uniformly sampled input, resample other input at its median step.
    pub dt_s: Option<f64>,
    /// How gamma is fitted: lag range, regime bands.
    pub gamma: GammaParams,
    /// Bins of the turn-angle histogram over (-pi, pi].
    pub turn_bins: usize,
    /// Rediscretise to this step length (m) before taking turning angles,
    /// sinuosity and E-max. `None`: use the samples as they are.
    pub turn_step_m: Option<f64>,
    /// Bins of the speed and step-length histograms (from the smallest value to the largest).
    pub speed_bins: usize,
    /// Step sizes of the divider method for the fractal dimension.
    pub fractal_steps: usize,
    /// How pauses are told from moving.
    pub pauses: PauseParams,
}

impl Default for AnalysisParams {
    fn default() -> Self {
        AnalysisParams {
            dt_s: None,
            gamma: GammaParams::default(),
            turn_bins: 36,
            turn_step_m: None,
            speed_bins: 40,
            fractal_steps: 12,
            pauses: PauseParams::default(),
        }
    }
}

/// One input as analysed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputSummary {
    /// The input's name (usually its file name).
    pub name: String,
    /// Points in the input.
    pub points: usize,
    /// From its first time to its last, seconds.
    pub duration_s: f64,
    /// True when the input was resampled to the analysis time step.
    pub resampled: bool,
    /// Path length, metres.
    pub path_length_m: f64,
    /// Straight-line distance from the first point to the last, metres.
    pub net_displacement_m: f64,
    /// Mean speed, m/s.
    pub speed_mean_m_s: f64,
    /// Straightness index: net displacement over path length (1: a straight line).
    pub straightness: f64,
    /// Area of the convex hull of the points, m².
    pub convex_hull_area_m2: f64,
    /// Fractal dimension by the divider method, where the path allows it.
    pub fractal_dimension: Option<crate::stats::FractalDimension>,
    /// This trajectory's own gamma (ensembles only; the top-level `gamma`
    /// is the ensemble's).
    pub gamma: Option<f64>,
    /// Its 95 % interval (ensembles only).
    pub gamma_ci95: Option<[f64; 2]>,
}

/// Turning angles as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurnAnglesReport {
    /// Edges of the histogram's bins, radians, over (-pi, pi].
    pub bin_edges_rad: Vec<f64>,
    /// Density of each bin (integrates to 1).
    pub density: Vec<f64>,
    /// Turning angles in each bin.
    pub count: Vec<usize>,
    /// Turning angles counted.
    pub n: usize,
    /// Steps of zero length left out (no direction, so no angle).
    pub zero_length_steps_dropped: usize,
    /// Step length the path was rediscretised to first, metres; `None`: as sampled.
    pub step_length_m: Option<f64>,
}

impl TurnAnglesReport {
    /// The histogram, for comparisons.
    pub fn histogram(&self) -> Histogram {
        Histogram {
            bin_edges: self.bin_edges_rad.clone(),
            density: self.density.clone(),
            count: self.count.clone(),
        }
    }
}

/// A distribution: its histogram (density) and mean/sd.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Distribution {
    /// Edges of the histogram's bins, in the quantity's units.
    pub bin_edges: Vec<f64>,
    /// Density of each bin (integrates to 1).
    pub density: Vec<f64>,
    /// Mean of the values.
    pub mean: f64,
    /// Sample standard deviation of the values.
    pub sd: f64,
}

/// A per-lag curve averaged over the ensemble.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LagCurve {
    /// The lags, seconds.
    pub lag_s: Vec<f64>,
    /// Mean over the trajectories at each lag.
    pub mean: Vec<f64>,
    /// Population standard deviation over the trajectories at each lag.
    pub std: Vec<f64>,
}

/// The mean and spread over trajectories of a spectrum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumReport {
    /// The frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Mean spectral density over the trajectories at each frequency.
    pub mean: Vec<f64>,
    /// Population standard deviation over the trajectories at each frequency.
    pub std: Vec<f64>,
}

/// `analysis.json`: the report's figures, then the set-ups of the runs
/// analysed (`runs`: [`crate::io::run_of`] of each input file whose
/// reconstruction carries one; left out when none does). The command line
/// and the Python package both write it, so their files are the same.
#[derive(Debug, Serialize)]
pub struct AnalysisFile<'a> {
    /// The figures.
    #[serde(flatten)]
    pub report: &'a Report,
    /// The runs' set-ups (`{"trajectory": FILE, "run": {...}}`).
    #[serde(skip_serializing_if = "<[serde_json::Value]>::is_empty")]
    pub runs: &'a [serde_json::Value],
}

/// Everything [`analyze`] found; serialises to `analysis.json`. Ensemble
/// values (path length, net displacement, speeds...) are means over the
/// trajectories; `inputs` has each one's own.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Each input as analysed.
    pub inputs: Vec<InputSummary>,
    /// The analysis time step, seconds.
    pub dt_s: f64,
    /// The MSD exponent of the ensemble: `<r^2> ∝ t^gamma`.
    pub gamma: f64,
    /// Standard error of `gamma`.
    pub gamma_stderr: f64,
    /// The 95 % confidence interval of `gamma`.
    pub gamma_ci95: [f64; 2],
    /// How `gamma` was estimated (`gls` or `ols`).
    pub gamma_method: GammaMethod,
    /// gamma of the walking alone: the same fit on each trajectory's path in
    /// moving time (its resting steps, by `pauses`, taken out:
    /// [`crate::pauses::moving_time_path`]); `None` where those paths are
    /// too short for the fit's lags.
    pub gamma_moving: Option<GammaEstimate>,
    /// The ergodicity breaking parameter over the fit's lags (ensembles only).
    pub ergodicity_breaking: Option<ErgodicityBreaking>,
    /// The diffusion regime `gamma` falls in.
    pub regime: crate::gamma::Regime,
    /// The fit `gamma` comes from, with its lag range and method.
    pub gamma_fit: GammaEstimate,
    /// Time-averaged MSD, mean and std over trajectories, all lags to 100
    /// steps then 50 per decade, up to half the longest trajectory.
    pub msd: MsdCurve,
    /// The paper's `<|r(t) - r(0)|^2>` over the ensemble, same thinning.
    pub msd_ensemble: MsdCurve,
    /// Local slopes `d ln MSD / d ln t` of the time-averaged MSD.
    pub local_slope: LocalSlope,
    /// Turning angles of the (rediscretised) paths.
    pub turn_angles: TurnAnglesReport,
    /// Arithmetic mean of the signed turning angles, radians (positive counter-clockwise).
    pub mean_turn_rad: f64,
    /// Left against right turns.
    pub turn_symmetry: TurnSymmetry,
    /// von Mises and wrapped normal fits of the turning angles, with their
    /// goodness of fit (the paper's Fig. 4A); `None` with fewer than 3 turns.
    pub turn_models: Option<crate::circular::TurnModels>,
    /// Mean speed, m/s.
    pub speed_mean_m_s: f64,
    /// Distribution of the speeds, m/s.
    pub speed: Distribution,
    /// Distribution of the step lengths, metres.
    pub step_length: Distribution,
    /// Mean path length, metres.
    pub path_length_m: f64,
    /// Mean straight-line distance from the first point to the last, metres.
    pub net_displacement_m: f64,
    /// Mean straightness index (net displacement over path length).
    pub straightness: f64,
    /// Mean sinuosity of Benhamou (2004), 1/m.
    pub sinuosity_per_m: f64,
    /// Mean E-max `a` (dimensionless).
    pub emax_a: f64,
    /// Mean E-max `b`, metres.
    pub emax_b_m: f64,
    /// Directional change: turn rate between steps, degrees per second, mean and sd.
    pub directional_change_deg_s: MeanSd,
    /// Mean area of the convex hull, m².
    pub convex_hull_area_m2: f64,
    /// yupi's `VacfTimeAvgStat`, lags 1 step to the end of the gamma fit range.
    pub vacf: LagCurve,
    /// yupi's `KurtosisTimeAvgStat` (Mardia, 8 for Gaussian steps).
    pub kurtosis: LagCurve,
    /// yupi's `PsdStat` over the VACF's lags.
    pub psd: SpectrumReport,
    /// Pauses and activity: fraction moving, pause and bout durations, speed
    /// and turns while moving.
    pub pauses: Pauses,
    /// The pooled turning angles (rad), for comparisons; not serialised.
    #[serde(skip)]
    pub turn_angles_rad: Vec<f64>,
}

/// The most bins a histogram may have: over (-pi, pi], 100,000 bins are
/// 6e-5 rad wide, below any turn angle's precision, and the histogram stays
/// small beside the trajectories.
pub const MAX_BINS: usize = 100_000;

/// How many times more points than it has a trajectory may be resampled to
/// at a step chosen for it (dropped frames double or triple a stretch, not
/// a hundred times the whole).
const MAX_RESAMPLING_GROWTH: f64 = 100.0;

/// Analyses one trajectory or an ensemble (several, sharing a time step after
/// resampling). O(N log N) in the total number of points. Fails on invalid
/// trajectories, bad parameters, or trajectories too short for the lag range.
pub fn analyze(trajs: &[Trajectory], params: &AnalysisParams) -> Result<Report, AnalysisError> {
    if trajs.is_empty() {
        return Err(AnalysisError::Empty);
    }
    if params.turn_bins == 0 || params.speed_bins == 0 {
        return Err(AnalysisError::param(
            "bins",
            params.turn_bins.min(params.speed_bins),
            "needs at least one bin",
        ));
    }
    if params.turn_bins.max(params.speed_bins) > MAX_BINS {
        return Err(AnalysisError::param(
            "bins",
            params.turn_bins.max(params.speed_bins),
            format!("at most {MAX_BINS}: finer bins than that hold no more information than the angles themselves"),
        ));
    }
    let (trajs, resampled, dt_s) = sample_uniformly(trajs, params.dt_s)?;
    let shortest = trajs.iter().min_by_key(|t| t.len()).ok_or(AnalysisError::Empty)?;
    let range = resolve_lag_range(&params.gamma, dt_s, shortest.len(), &shortest.name)?;
    let xys: Vec<&[[f64; 2]]> = trajs.iter().map(|t| t.xy_m.as_slice()).collect();

    // MSD: every lag of every trajectory (one FFT each), then the mean.
    let longest = trajs.iter().map(Trajectory::len).max().unwrap_or(0);
    let per_traj: Vec<Vec<f64>> = xys
        .iter()
        .map(|xy| tamsd(xy, xy.len() - 1))
        .collect::<Result<_, _>>()?;
    let mean_curve = ensemble_curve(
        &per_traj.iter().map(|c| c[1..].to_vec()).collect::<Vec<_>>(),
        dt_s,
        1,
    );
    let mut mean_by_lag = vec![0.0];
    mean_by_lag.extend(&mean_curve.mean);
    let gamma = estimate_gamma(&xys, &per_traj, &mean_by_lag, dt_s, range, &params.gamma)?;
    let eb_lags = match &gamma.gls {
        Some(fit) => fit.lags.clone(),
        None => log_spaced_lags(range.0, range.1, crate::gls::GLS_LAGS_PER_DECADE),
    };
    let ergodicity = ergodicity_breaking(&xys, &per_traj, &mean_by_lag, &eb_lags, dt_s, gamma.gls.as_ref());
    let report_max = (longest / 2).max(range.1);
    let lags = thin_lags(report_max);
    let msd = pick(&mean_curve, &lags.iter().map(|l| l - 1).collect::<Vec<_>>());
    let ensemble = ensemble_msd(&xys, dt_s);
    let msd_ensemble = pick(&ensemble, &lags);
    // Beyond a fifth of the shortest track the slopes are mostly noise.
    let local_slope = local_slopes(&mean_by_lag[..=(shortest.len() / 5).max(range.1)], dt_s, 10);

    // Turns, pooled over the ensemble.
    let mut angles = vec![];
    let mut dropped = 0;
    let mut turn_paths = vec![];
    for t in &trajs {
        let path = match params.turn_step_m {
            Some(step) => rediscretize(&t.xy_m, step)?,
            None => t.xy_m.clone(),
        };
        let ta = turning_angles(&path, TurnReference::Previous);
        dropped += ta.zero_length_steps_dropped;
        angles.extend(&ta.angles_rad);
        turn_paths.push((path, ta.angles_rad));
    }
    let hist = turn_histogram(&angles, params.turn_bins)?;
    let symmetry = turn_symmetry(&angles);

    // Speeds and step lengths, pooled.
    let speeds: Vec<f64> = trajs.iter().flat_map(speeds_m_s).collect();
    let steps: Vec<f64> = xys.iter().flat_map(|xy| step_lengths_m(xy)).collect();
    let speed = distribution(&speeds, params.speed_bins)?;
    let step_length = distribution(&steps, params.speed_bins)?;

    // Shape statistics, per trajectory then averaged.
    let inputs: Vec<InputSummary> = trajs
        .iter()
        .zip(&resampled)
        .enumerate()
        .map(|(k, (t, &resampled))| {
            let step = MeanSd::of(&step_lengths_m(&t.xy_m)).mean;
            let path = t.path_length_m();
            let hi = (100.0 * 2.0 * step).min(path / 10.0);
            InputSummary {
                name: t.name.clone(),
                points: t.len(),
                duration_s: t.duration_s(),
                resampled,
                path_length_m: path,
                net_displacement_m: t.net_displacement_m(),
                speed_mean_m_s: path / t.duration_s(),
                straightness: straightness(&t.xy_m),
                convex_hull_area_m2: convex_hull_area_m2(&t.xy_m),
                fractal_dimension: fractal_dimension(&t.xy_m, [2.0 * step, hi], params.fractal_steps),
                gamma: gamma.individual.as_ref().map(|i| i.gamma[k]),
                gamma_ci95: gamma.individual.as_ref().map(|i| i.gamma_ci95[k]),
            }
        })
        .collect();
    let avg = |f: &dyn Fn(&InputSummary) -> f64| inputs.iter().map(f).sum::<f64>() / inputs.len() as f64;
    let avg_paths =
        |f: &PathStat| turn_paths.iter().map(|(p, a)| f(p, a)).sum::<f64>() / turn_paths.len() as f64;
    let dc: Vec<f64> = trajs.iter().flat_map(directional_change_deg_s).collect();
    let activity = pauses(&xys, dt_s, &params.pauses)?;
    let gamma_moving = moving_gamma(&xys, dt_s, params, &activity);

    // yupi's velocity statistics over the gamma fit's lags.
    let vacf_max = range.1;
    let mut vacfs = vec![];
    let mut psds: Vec<Spectrum> = vec![];
    for t in &trajs {
        let v = forward_velocities(t)?;
        let vacf = vacf_time_avg(&v, vacf_max)?;
        psds.push(psd_from_vacf(&vacf, dt_s));
        vacfs.push(vacf);
    }
    let vacf_curve = ensemble_curve(&vacfs, dt_s, 1);
    let k_lags = report_lags(range.1);
    let kurt: Vec<Vec<f64>> = xys.iter().map(|xy| kurtosis_time_avg(xy, &k_lags)).collect();
    let kurt_curve = ensemble_curve(&kurt, 1.0, 0);
    let psd_densities: Vec<Vec<f64>> = psds.iter().map(|s| s.density.clone()).collect();
    let psd_curve = ensemble_curve(&psd_densities, 1.0, 0);

    Ok(Report {
        dt_s,
        gamma: gamma.gamma,
        gamma_stderr: gamma.gamma_stderr,
        gamma_ci95: gamma.gamma_ci95,
        gamma_method: gamma.method,
        gamma_moving,
        ergodicity_breaking: ergodicity,
        regime: gamma.regime,
        gamma_fit: gamma,
        msd,
        msd_ensemble,
        local_slope,
        turn_angles: TurnAnglesReport {
            bin_edges_rad: hist.bin_edges.clone(),
            density: hist.density.clone(),
            count: hist.count.clone(),
            n: angles.len(),
            zero_length_steps_dropped: dropped,
            step_length_m: params.turn_step_m,
        },
        mean_turn_rad: symmetry.mean_rad,
        turn_symmetry: symmetry,
        turn_models: crate::circular::fit_turn_models(&angles, &hist),
        speed_mean_m_s: speed.mean,
        speed,
        step_length,
        path_length_m: avg(&|i| i.path_length_m),
        net_displacement_m: avg(&|i| i.net_displacement_m),
        straightness: avg(&|i| i.straightness),
        sinuosity_per_m: avg_paths(&|p, a| sinuosity_per_m(p, a)),
        emax_a: avg_paths(&|p, a| emax(p, a).a),
        emax_b_m: avg_paths(&|p, a| emax(p, a).b_m),
        directional_change_deg_s: MeanSd::of(&dc),
        convex_hull_area_m2: avg(&|i| i.convex_hull_area_m2),
        vacf: LagCurve {
            lag_s: vacf_curve.lag_s,
            mean: vacf_curve.mean,
            std: vacf_curve.std,
        },
        kurtosis: LagCurve {
            lag_s: k_lags.iter().map(|&l| l as f64 * dt_s).collect(),
            mean: kurt_curve.mean,
            std: kurt_curve.std,
        },
        psd: SpectrumReport {
            frequency_hz: psds[0].frequency_hz.clone(),
            mean: psd_curve.mean,
            std: psd_curve.std,
        },
        pauses: activity,
        inputs,
        turn_angles_rad: angles,
    })
}

/// gamma of the paths in moving time, by the same parameters; `None` where
/// the shortest is too short for the lag range (or no fit is possible).
fn moving_gamma(
    xys: &[&[[f64; 2]]],
    dt_s: f64,
    params: &AnalysisParams,
    activity: &Pauses,
) -> Option<GammaEstimate> {
    let paths: Vec<Vec<[f64; 2]>> = xys
        .iter()
        .map(|xy| {
            let moving = moving_steps(xy, dt_s, activity.window_s, activity.threshold_m_s);
            moving_time_path(xy, &moving)
        })
        .collect();
    let shortest = paths.iter().map(Vec::len).min()?;
    let range = resolve_lag_range(&params.gamma, dt_s, shortest, "the moving stretches").ok()?;
    let per_traj: Vec<Vec<f64>> = paths
        .iter()
        .map(|p| tamsd(p, p.len() - 1))
        .collect::<Result<_, _>>()
        .ok()?;
    let longest = per_traj.iter().map(Vec::len).max()?;
    let mean_by_lag: Vec<f64> = (0..longest)
        .map(|k| {
            let (sum, n) = per_traj
                .iter()
                .filter_map(|m| m.get(k))
                .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
            sum / n.max(1) as f64
        })
        .collect();
    let refs: Vec<&[[f64; 2]]> = paths.iter().map(Vec::as_slice).collect();
    estimate_gamma(&refs, &per_traj, &mean_by_lag, dt_s, range, &params.gamma).ok()
}

/// A statistic of a (possibly rediscretised) path and its turning angles.
type PathStat = dyn Fn(&[[f64; 2]], &[f64]) -> f64;

/// Brings every trajectory to one time step; returns them, whether each was
/// resampled, and the step. Without `dt_s`, the step is the first
/// trajectory's (its uniform step, or its median step if it is not uniform).
fn sample_uniformly(
    trajs: &[Trajectory],
    dt_s: Option<f64>,
) -> Result<(Vec<Trajectory>, Vec<bool>, f64), AnalysisError> {
    for t in trajs {
        t.validate()?;
        if t.len() < 3 {
            return Err(AnalysisError::TooFewPoints {
                name: t.name.clone(),
                points: t.len(),
                needed: 3,
                purpose: "an analysis (two steps make one turn)".into(),
            });
        }
    }
    let dt = match dt_s {
        Some(dt) if config::limits::positive(dt).is_ok() => dt,
        Some(dt) => {
            return Err(AnalysisError::param(
                "dt_s",
                dt,
                "must be a positive number of seconds",
            ))
        }
        None => trajs[0]
            .uniform_dt_s()
            .or(trajs[0].median_dt_s())
            .ok_or(AnalysisError::Empty)?,
    };
    let mut out = vec![];
    let mut resampled = vec![];
    for t in trajs {
        let keep = dt_s.is_none()
            && t.uniform_dt_s()
                .is_some_and(|d| (d - dt).abs() <= crate::trajectory::UNIFORM_DT_TOLERANCE * dt);
        if keep {
            out.push(t.clone());
        } else {
            // The step chosen for the user (the first track's median) must
            // not turn a few uneven points into millions: that is a file
            // whose times are not what its author meant, and it would be
            // analysed for minutes.
            let duration = t.t_s[t.len() - 1] - t.t_s[0];
            let points = duration / dt;
            if dt_s.is_none() && points > (MAX_RESAMPLING_GROWTH * t.len() as f64).max(1e6) {
                return Err(AnalysisError::param(
                    "dt_s",
                    dt,
                    format!(
                        "resampling `{}` ({} points over {duration} s) at the median step would make {points:.3e} \
                         points: its time steps are very uneven; give the step to resample at (--dt)",
                        t.name,
                        t.len()
                    ),
                ));
            }
            out.push(t.resample(dt)?);
        }
        resampled.push(!keep);
    }
    Ok((out, resampled, dt))
}

/// Lags (steps) reported: all to 100, then about 50 per decade.
fn thin_lags(max_lag: usize) -> Vec<usize> {
    let mut lags: Vec<usize> = (1..=max_lag.min(100)).collect();
    lags.extend(
        crate::gamma::log_spaced_lags(100, max_lag, 50)
            .into_iter()
            .filter(|&l| l > 100),
    );
    lags
}

fn pick(curve: &MsdCurve, idx: &[usize]) -> MsdCurve {
    let idx: Vec<usize> = idx.iter().copied().filter(|&i| i < curve.lag_s.len()).collect();
    MsdCurve {
        lag_s: idx.iter().map(|&i| curve.lag_s[i]).collect(),
        mean: idx.iter().map(|&i| curve.mean[i]).collect(),
        std: idx.iter().map(|&i| curve.std[i]).collect(),
        count: idx.iter().map(|&i| curve.count[i]).collect(),
    }
}

fn distribution(values: &[f64], bins: usize) -> Result<Distribution, AnalysisError> {
    let (lo, hi) = values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    // A constant value (the virtual walker's step) still gets a visible bin.
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo * 0.9, hi * 1.1 + f64::MIN_POSITIVE)
    };
    let h = Histogram::new(values, bins, lo, hi)?;
    let (mean, _) = mean_std(values);
    Ok(Distribution {
        bin_edges: h.bin_edges,
        density: h.density,
        mean,
        sd: MeanSd::of(values).sd,
    })
}
