//! `walkertrack.analyze`: the figures of `analysis.json` (`docs/analysis.md`)
//! for trajectories given as files (every format the `trajectory` crate
//! reads) or as arrays, by `analysis::analyze` with the settings
//! `walkertrack analyze` takes; with `out`, `analysis.json` and the plots
//! written as the command writes them. Also the uniform grid of a list of
//! times (`trajectory::FrameTrack::grid`), for `to_yupi`.

use std::path::PathBuf;

use analysis::gamma::GammaMethod;
use analysis::{AnalysisParams, Trajectory};
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::{raise, to_py, AnalysisError, OutputError};

/// One input: a file, or a named trajectory's times and positions.
#[derive(FromPyObject)]
enum Input<'py> {
    /// `(name, t, x, y)`: seconds and metres (float64 numpy arrays, read
    /// in place); a point whose x and y are both NaN is a frame without a
    /// position, left out as the file readers leave such rows out.
    Arrays(
        String,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
        PyReadonlyArray1<'py, f64>,
    ),
    /// A trajectory file (one trajectory, or a yupi ensemble).
    File(PathBuf),
}

/// The trajectories of `inputs`, each checked (finite, increasing times).
fn trajectories(inputs: Vec<Input<'_>>) -> PyResult<(Vec<Trajectory>, Vec<serde_json::Value>)> {
    let fail = |e: analysis::AnalysisError| raise::<AnalysisError>(&e);
    let mut all = vec![];
    let mut runs = vec![];
    for input in inputs {
        match input {
            Input::File(path) => {
                all.extend(analysis::io::read_trajectories(&path).map_err(fail)?);
                runs.extend(analysis::io::run_of(&path));
            }
            Input::Arrays(name, t, x, y) => {
                let (t, x, y) = (t.as_array(), x.as_array(), y.as_array());
                if t.len() != x.len() || t.len() != y.len() {
                    return Err(PyValueError::new_err(format!(
                        "trajectory `{name}`: t, x and y have {}, {} and {} values; one each a point",
                        t.len(),
                        x.len(),
                        y.len()
                    )));
                }
                let (mut times, mut points) = (vec![], vec![]);
                for ((&t, &x), &y) in t.iter().zip(x.iter()).zip(y.iter()) {
                    if !(x.is_nan() && y.is_nan()) {
                        times.push(t);
                        points.push([x, y]);
                    }
                }
                all.push(Trajectory::new(name, times, points).map_err(fail)?);
            }
        }
    }
    Ok((all, runs))
}

/// The command line's ranges (`walkertrack analyze`'s flags), each refusal
/// naming the keyword.
fn check(name: &str, value: Option<f64>, min: f64, max: f64, what: &'static str) -> PyResult<()> {
    match value {
        Some(v) => config::limits::within(v, min, max, what)
            .map(|_| ())
            .map_err(|e| PyValueError::new_err(format!("{name}: {e}"))),
        None => Ok(()),
    }
}

/// Analyses `inputs` as one ensemble and returns the figures of
/// `analysis.json` (the same JSON, as Python objects); with `out`, writes
/// `analysis.json` there and, with `plots`, the plots.
#[pyfunction]
#[pyo3(signature = (
    inputs, *, dt=None, lag_range=None, gamma_method="gls", bins=36, step=None,
    pause_threshold=None, body_length_mm=10.0, out=None, plots=true, overwrite=false
))]
#[allow(clippy::too_many_arguments)]
fn analyze<'py>(
    py: Python<'py>,
    inputs: Vec<Input<'py>>,
    dt: Option<f64>,
    lag_range: Option<(f64, f64)>,
    gamma_method: &str,
    bins: usize,
    step: Option<f64>,
    pause_threshold: Option<f64>,
    body_length_mm: f64,
    out: Option<PathBuf>,
    plots: bool,
    overwrite: bool,
) -> PyResult<Bound<'py, PyAny>> {
    check("dt", dt, 1e-6, 1e4, "seconds between resampled points")?;
    check("step", step, 1e-7, 1e3, "metres between rediscretised points")?;
    check(
        "pause_threshold",
        pause_threshold,
        1e-9,
        100.0,
        "metres per second below which the walker rests",
    )?;
    check(
        "body_length_mm",
        Some(body_length_mm),
        1e-3,
        1e4,
        "the walker's length in millimetres",
    )?;
    if let Some((a, b)) = lag_range {
        if !(a > 0.0 && b > a && b.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "lag_range: ({a}, {b}) needs 0 < A < B, seconds"
            )));
        }
    }
    let method = match gamma_method {
        "gls" => GammaMethod::Gls,
        "ols" => GammaMethod::Ols,
        other => {
            return Err(PyValueError::new_err(format!(
                "gamma_method: `{other}` is not one of gls, ols"
            )))
        }
    };
    let mut params = AnalysisParams {
        dt_s: dt,
        turn_bins: bins,
        turn_step_m: step,
        ..Default::default()
    };
    params.gamma.lag_range_s = lag_range;
    params.gamma.method = method;
    params.pauses.threshold_m_s = pause_threshold;
    params.pauses.body_length_m = body_length_mm * 1e-3;
    if let Some(dir) = &out {
        crate::check_out(dir, overwrite)?;
    }
    let (trajs, runs) = trajectories(inputs)?;
    // The points the analysis holds (resampled at `dt` where given),
    // against the memory available, as the command line checks them.
    let points: Vec<f64> = trajs
        .iter()
        .map(|t| match dt {
            Some(dt) => (t.duration_s() / dt).floor() + 1.0,
            None => t.len() as f64,
        })
        .collect();
    let available = config::memory::available().map_err(|e| PyValueError::new_err(e.to_string()))?;
    config::memory::fits(
        &format!("analysing {:.0} points", points.iter().sum::<f64>()),
        config::memory::analysis_bytes(&points, bins as f64),
        available.as_ref(),
    )
    .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let report = py
        .detach(|| analysis::analyze(&trajs, &params))
        .map_err(|e| raise::<AnalysisError>(&e))?;
    let file = analysis::report::AnalysisFile {
        report: &report,
        runs: &runs,
    };
    if let Some(dir) = &out {
        py.detach(|| -> PyResult<()> {
            std::fs::create_dir_all(dir).map_err(|e| {
                OutputError::new_err(format!("{}: creating the output folder: {e}", dir.display()))
            })?;
            let json = serde_json::to_string_pretty(&file)
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
            recording::files::write_atomic(&dir.join("analysis.json"), json.as_bytes(), true)
                .map_err(|e| raise::<OutputError>(&e))?;
            if plots {
                analysis::plot::report_plots(dir, &report, &trajs).map_err(|e| raise::<AnalysisError>(&e))?;
            }
            Ok(())
        })?;
    }
    to_py(py, &file)
}

/// The trajectories of a file (every format `walkertrack analyze` reads;
/// a yupi ensemble gives several), as `(name, t, x, y)` numpy arrays;
/// frames without a position are left out.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn read_trajectories(
    py: Python<'_>,
    path: PathBuf,
) -> PyResult<
    Vec<(
        String,
        Bound<'_, PyArray1<f64>>,
        Bound<'_, PyArray1<f64>>,
        Bound<'_, PyArray1<f64>>,
    )>,
> {
    let trajs = analysis::io::read_trajectories(&path).map_err(|e| raise::<AnalysisError>(&e))?;
    Ok(trajs
        .into_iter()
        .map(|t| {
            let x: Vec<f64> = t.xy_m.iter().map(|p| p[0]).collect();
            let y: Vec<f64> = t.xy_m.iter().map(|p| p[1]).collect();
            (
                t.name,
                t.t_s.into_pyarray(py),
                x.into_pyarray(py),
                y.into_pyarray(py),
            )
        })
        .collect())
}

/// `(t_0, dt)` where every time lies within `trajectory::GRID_TOLERANCE`
/// of a frame interval of `t_0 + i dt` (what `trajectory.json` writes as
/// uniformly spaced), else None.
#[pyfunction]
fn uniform_grid(times: Vec<f64>) -> Option<(f64, f64)> {
    let track = trajectory::FrameTrack {
        id: String::new(),
        frames: times
            .iter()
            .enumerate()
            .map(|(i, &t_s)| trajectory::FrameSample {
                frame: i as u64,
                t_s,
                xy_m: None,
                flag: "",
                confidence: 0.0,
            })
            .collect(),
    };
    track.grid().map(|g| (g.t_0_s, g.dt_s))
}

/// Adds this module's functions.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(analyze, m)?)?;
    m.add_function(wrap_pyfunction!(uniform_grid, m)?)?;
    m.add_function(wrap_pyfunction!(read_trajectories, m)?)?;
    Ok(())
}
