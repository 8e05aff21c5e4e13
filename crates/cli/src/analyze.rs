//! `walkertrack analyze`: reads trajectories (the reconstruction's
//! `trajectory.csv`, plain `t,x,y` CSV, yupi JSON or CSV, yupi tracking data
//! rebuilt on the ground), analyses them as one
//! ensemble (or each on its own with `--separate`) and writes `analysis.json`
//! and the plots. A file that cannot be read is named on stderr and makes the
//! command fail, after the others have been analysed; `--separate` is a
//! batch (`crate::batch`: in parallel, `DIR/runs.csv`). The set-up of each run
//! analysed (the `run` of the `reconstruction.json` beside its file: the
//! source, the experiment's record, the start, the PID gains, the tracker)
//! goes into `analysis.json`'s `runs`.

use std::path::{Path, PathBuf};

use analysis::{analyze, plot, AnalysisParams, Trajectory};
use anyhow::{bail, Context};

use crate::limits;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Trajectory files: trajectory.csv or CSV with a `t,x,y` header (s, m),
    /// yupi JSON (one trajectory or an ensemble) or yupi CSV; a folder stands
    /// for every trajectory.csv under it, a quoted glob pattern for its
    /// matches.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Output folder for analysis.json and the plots.
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Resample every trajectory to this time step (s) first.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Lag range A:B (s) of the gamma fit; default one step (gls) or 0.1 %
    /// of the shortest trajectory's duration (ols) to 10 % of it.
    #[arg(long, value_parser = parse_range)]
    pub lag_range: Option<(f64, f64)>,
    /// How gamma is fitted: gls (generalised least squares on the MSD with
    /// its covariance and a localisation-noise offset: an interval that
    /// covers) or ols (the older log-log fit, kept for comparison).
    #[arg(long, value_enum, default_value_t = GammaMethodArg::Gls)]
    pub gamma_method: GammaMethodArg,
    /// Bins of the turn-angle histogram over (-pi, pi].
    #[arg(long, default_value_t = 36)]
    pub bins: usize,
    /// Rediscretise to this step length (m) before taking turning angles
    /// (`validate --turn-step` too; `--step` is its old name).
    #[arg(long, value_name = "M", alias = "step")]
    pub turn_step: Option<f64>,
    /// The speed (m/s) below which the walker rests; default a fifth of its
    /// body length per second (--body-length-mm).
    #[arg(long, value_name = "M_PER_S")]
    pub pause_threshold: Option<f64>,
    /// The walker's body length (mm), for the default pause threshold.
    #[arg(long, value_name = "MM", default_value_t = 10.0)]
    pub body_length_mm: f64,
    /// Analyse each file on its own, into DIR/<name>/, instead of all
    /// together as one ensemble: <name> is the file's stem, or where stems
    /// repeat (a/trajectory.csv, b/trajectory.csv) its folders' names
    /// before it (a-trajectory, b-trajectory); several at once, and
    /// DIR/runs.csv with one row of figures per file.
    #[arg(long)]
    pub separate: bool,
    /// The image scale of yupi tracking data (`r_ac`, `affine_params`),
    /// pixels per metre: the group's robot's camera by default.
    #[arg(long, value_name = "PX", default_value_t = sim::walker::ReplayParams::default().pixels_per_m)]
    pub pixels_per_m: f64,
    /// Skip the plots (analysis.json only).
    #[arg(long)]
    pub no_plots: bool,
    /// Replace the files of an output folder that is not empty.
    #[arg(long)]
    pub overwrite: bool,
    /// --json (analysis.json; with --separate one object per file, runs.csv's
    /// columns), --quiet.
    #[command(flatten)]
    pub summary: crate::output::Summary,
}

/// `--gamma-method`'s values.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GammaMethodArg {
    /// Generalised least squares with the MSD's covariance and a noise offset.
    Gls,
    /// Log-log ordinary least squares, errors from segments or the ensemble.
    Ols,
}

impl From<GammaMethodArg> for analysis::gamma::GammaMethod {
    fn from(m: GammaMethodArg) -> Self {
        match m {
            GammaMethodArg::Gls => analysis::gamma::GammaMethod::Gls,
            GammaMethodArg::Ols => analysis::gamma::GammaMethod::Ols,
        }
    }
}

fn parse_range(text: &str) -> Result<(f64, f64), String> {
    let (a, b) = text
        .split_once(':')
        .ok_or_else(|| format!("`{text}` is not A:B (seconds)"))?;
    let num = |v: &str| {
        v.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{v}` in `{text}` is not a number"))
    };
    let (a, b) = (num(a)?, num(b)?);
    if !(a > 0.0 && b > a && b.is_finite()) {
        return Err(format!("`{text}` needs 0 < A < B"));
    }
    Ok((a, b))
}

/// The shortest `--dt`, seconds: no camera samples faster than a
/// microsecond.
const MIN_DT_S: f64 = 1e-6;

/// The most samples a trajectory may have once resampled: 50 million
/// (1.2 GB of points, more again for the MSD's FFT), far more than a day at
/// 500 fps.
const MAX_SAMPLES: f64 = 5e7;

pub fn run(args: &Args) -> anyhow::Result<()> {
    // Before anything is read or written.
    let bins = limits::flag(
        "bins",
        config::limits::count_within(
            args.bins as u64,
            1,
            analysis::MAX_BINS as u64,
            "bins of the turn-angle histogram over 2 pi; finer than 100000 is below any turn's precision",
        ),
    )?;
    limits::memory(
        &format!("--bins {bins}: a turn histogram of {bins} bins"),
        config::memory::analysis_bytes(&[], bins as f64),
    )?;
    if let Some(dt) = args.dt {
        limits::flag(
            "dt",
            config::limits::within(
                dt,
                MIN_DT_S,
                1e4,
                "seconds between resampled points; no camera samples faster than a microsecond",
            ),
        )?;
    }
    limits::flag(
        "pixels-per-m",
        config::limits::within(
            args.pixels_per_m,
            10.0,
            1e7,
            "pixels per metre of the image; 10 (10 cm a pixel) to 1e7 (0.1 um)",
        ),
    )?;
    if let Some(v) = args.pause_threshold {
        limits::flag(
            "pause-threshold",
            config::limits::within(v, 1e-9, 100.0, "metres per second below which the walker rests"),
        )?;
    }
    limits::flag(
        "body-length-mm",
        config::limits::within(
            args.body_length_mm,
            1e-3,
            1e4,
            "the walker's length in millimetres",
        ),
    )?;
    if let Some(step) = args.turn_step {
        limits::flag(
            "turn-step",
            config::limits::within(step, 1e-7, 1e3, "metres between rediscretised points"),
        )?;
    }
    let files = batch::expand(&args.files, batch::InputKind::Analyze)?.inputs;
    let mut params = AnalysisParams {
        dt_s: args.dt,
        turn_bins: bins as usize,
        turn_step_m: args.turn_step,
        ..Default::default()
    };
    params.gamma.lag_range_s = args.lag_range;
    params.gamma.method = args.gamma_method.into();
    params.pauses.threshold_m_s = args.pause_threshold;
    params.pauses.body_length_m = args.body_length_mm * 1e-3;
    if args.separate {
        return separate(args, &files, &params, bins);
    }
    let _new_folders = crate::output::NewFolders::note(&args.out);
    crate::output::prepare_dir(&args.out, args.overwrite)?;

    let mut failed: Vec<String> = vec![];
    let mut groups: Vec<(PathBuf, Vec<Trajectory>, Vec<serde_json::Value>)> = vec![];
    let mut ensemble: Vec<Trajectory> = vec![];
    let mut ensemble_runs = vec![];
    for file in &files {
        match read(file, args.pixels_per_m).and_then(|trajs| check_samples(trajs, args.dt)) {
            Ok(trajs) => {
                ensemble.extend(trajs);
                ensemble_runs.extend(analysis::io::run_of(file));
            }
            Err(e) => {
                eprintln!("walkertrack: error: {}", crate::output::error_message(&e));
                failed.push(file.display().to_string());
            }
        }
    }
    if !ensemble.is_empty() {
        groups.push((args.out.clone(), ensemble, ensemble_runs));
    }
    for (dir, trajs, runs) in &groups {
        let subfolder = *dir != args.out;
        let written = check_memory(trajs, args.dt, bins as f64).and_then(|()| {
            let out = Written {
                plots: !args.no_plots,
                overwrite: args.overwrite,
                subfolder,
            };
            write_analysis(dir, trajs, &params, runs, out)
        });
        if let Ok(analysed) = &written {
            for line in &analysed.lines {
                args.summary.say(line);
            }
            if args.summary.json {
                crate::output::print_stdout(&format!("{}\n", analysed.json))?;
            }
        }
        if let Err(e) = written {
            let names: Vec<&str> = trajs.iter().map(|t| t.name.as_str()).collect();
            eprintln!(
                "walkertrack: error: analysing {}: {}",
                names.join(", "),
                crate::output::error_message(&e)
            );
            failed.push(names.join(", "));
        }
    }
    if !failed.is_empty() {
        bail!(
            "{} of {} inputs failed: {}",
            failed.len(),
            files.len(),
            failed.join("; ")
        );
    }
    Ok(())
}

/// The trajectories of `file`; yupi tracking data (the walker's image
/// positions and the camera's motion, as `data/robot-ant-track.json`) is
/// rebuilt into the walker's ground trajectory at `pixels_per_m`.
pub(crate) fn read(file: &Path, pixels_per_m: f64) -> anyhow::Result<Vec<Trajectory>> {
    if is_tracking_data(file) {
        let track = sim::walker::load_track(file, pixels_per_m)?;
        eprintln!(
            "walkertrack: {}: yupi tracking data, rebuilt on the ground at {pixels_per_m} px/m (--pixels-per-m)",
            file.display()
        );
        return Ok(vec![Trajectory {
            name: file.display().to_string(),
            t_s: track.times_s().to_vec(),
            xy_m: track.points().iter().map(|p| [p.x, p.y]).collect(),
        }]);
    }
    Ok(analysis::io::read_trajectories(file)?)
}

/// Whether `file` is a JSON object with yupi tracking data's keys.
pub fn is_tracking_data(file: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(file) else {
        return false;
    };
    text.trim_start().starts_with('{') && text.contains("\"r_ac\"") && text.contains("\"affine_params\"")
}

/// Refuses a `--dt` that would resample a trajectory into more points than
/// memory holds, before the work starts.
fn check_samples(trajs: Vec<Trajectory>, dt: Option<f64>) -> anyhow::Result<Vec<Trajectory>> {
    let Some(dt) = dt else { return Ok(trajs) };
    for t in &trajs {
        let duration = match (t.t_s.first(), t.t_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        };
        let samples = duration / dt;
        if samples > MAX_SAMPLES {
            bail!(
                "--dt {}: resampling `{}` ({duration:.1} s) gives {} points, more than {}: \
                 choose a step of at least {} s",
                config::limits::number(dt),
                t.name,
                config::limits::number(samples.round()),
                config::limits::number(MAX_SAMPLES),
                config::limits::number(duration / MAX_SAMPLES)
            );
        }
    }
    Ok(trajs)
}

/// Refuses trajectories analysed together whose points (once resampled
/// at `dt`) need more memory than is available, naming `--dt` or the
/// trajectories' own points, before the analysis starts.
fn check_memory(trajs: &[Trajectory], dt: Option<f64>, bins: f64) -> anyhow::Result<()> {
    let points: Vec<f64> = trajs
        .iter()
        .map(|t| match (dt, t.t_s.first(), t.t_s.last()) {
            (Some(dt), Some(a), Some(b)) => ((b - a) / dt).floor() + 1.0,
            _ => t.t_s.len() as f64,
        })
        .collect();
    let total = format!("{:.0}", points.iter().sum::<f64>());
    let what = match dt {
        Some(dt) => format!(
            "--dt {}: resampling to {total} points",
            config::limits::number(dt)
        ),
        None => format!("analysing {total} points"),
    };
    limits::memory(&what, config::memory::analysis_bytes(&points, bins))
}

/// `--separate`: each file a run of a batch (`crate::batch`): analysed on
/// its own into `DIR/NAME/` (`batch::run_names`), several at once, a
/// failure said and the rest done, then `DIR/runs.csv`.
fn separate(args: &Args, files: &[PathBuf], params: &AnalysisParams, bins: u64) -> anyhow::Result<()> {
    let names = batch::run_names(files).map_err(|e| anyhow::anyhow!("--separate: {e}"))?;
    let runs = batch::plan(files, &names, &args.out);
    let (jobs, _) = batch::share(runs.len(), 0, 0);
    let batch_args = crate::batch::BatchArgs {
        out: &args.out,
        jobs,
        quiet: args.summary.quiet,
        overwrite: args.overwrite,
        json: args.summary.json,
        what: "analysing",
    };
    crate::batch::run(&batch_args, &runs, &|run, voice| {
        let trajs = read(&run.input, args.pixels_per_m).and_then(|t| check_samples(t, args.dt))?;
        check_memory(&trajs, args.dt, bins as f64)?;
        let out = Written {
            plots: !args.no_plots,
            overwrite: args.overwrite,
            subfolder: true,
        };
        let setups: Vec<serde_json::Value> = analysis::io::run_of(&run.input).into_iter().collect();
        for line in write_analysis(&run.out, &trajs, params, &setups, out)?.lines {
            (voice.say)(&line);
        }
        Ok(())
    })
}

/// How `write_analysis` writes.
struct Written {
    plots: bool,
    overwrite: bool,
    subfolder: bool,
}

/// What `write_analysis` wrote: analysis.json's text, and the summary's
/// lines for a person.
struct Analysed {
    json: String,
    lines: Vec<String>,
}

fn write_analysis(
    dir: &Path,
    trajs: &[Trajectory],
    params: &AnalysisParams,
    runs: &[serde_json::Value],
    out: Written,
) -> anyhow::Result<Analysed> {
    let Written {
        plots,
        overwrite,
        subfolder,
    } = out;
    let report = analyze(trajs, params)?;
    // Made only once there is something to put in it; a `--separate`
    // input's folder is walkertrack's own, so never a link to elsewhere.
    if subfolder {
        recording::files::create_folder(dir)?;
    } else {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    let json_path = dir.join("analysis.json");
    let json = serde_json::to_string_pretty(&analysis::report::AnalysisFile {
        report: &report,
        runs,
    })
    .context("cannot serialise the report")?;
    experiment::output::write_file(&json_path, json.as_bytes(), overwrite)?;
    if plots {
        plot::report_plots(dir, &report, trajs)?;
    }
    if let Some(note) = &report.gamma_fit.note {
        eprintln!("walkertrack: {}: gamma: {note}", json_path.display());
    }
    let mut lines = vec![format!(
        "{}: gamma = {:.3} ± {:.3} (95 % CI {:.3} to {:.3}, {}; {}), {} trajectories, path {:.3} m, {} turns",
        json_path.display(),
        report.gamma,
        report.gamma_stderr,
        report.gamma_ci95[0],
        report.gamma_ci95[1],
        report.gamma_method.label(),
        report.regime.label(),
        trajs.len(),
        report.path_length_m,
        report.turn_angles.n
    )];
    if let Some(g) = &report.gamma_moving {
        lines.push(format!(
            "{}: gamma while moving = {:.3} ± {:.3} (95 % CI {:.3} to {:.3}, {}; {}), {:.0} % of the time moving",
            json_path.display(),
            g.gamma,
            g.gamma_stderr,
            g.gamma_ci95[0],
            g.gamma_ci95[1],
            g.method.label(),
            g.regime.label(),
            100.0 * report.pauses.fraction_moving
        ));
    }
    Ok(Analysed { json, lines })
}
