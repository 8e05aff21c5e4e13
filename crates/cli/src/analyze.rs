//! `walkertrack analyze`: reads trajectories (the reconstruction's
//! `trajectory.csv`, plain `t,x,y` CSV, yupi JSON or CSV), analyses them as one
//! ensemble (or each on its own with `--separate`) and writes `analysis.json`
//! and the plots. A file that cannot be read is named on stderr and makes the
//! command fail, after the others have been analysed.

use std::path::{Path, PathBuf};

use analysis::{analyze, plot, AnalysisParams, Trajectory};
use anyhow::{bail, Context};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Trajectory files: trajectory.csv or CSV with a `t,x,y` header (s, m),
    /// yupi JSON (one trajectory or an ensemble) or yupi CSV.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    /// Output folder for analysis.json and the plots.
    #[arg(long)]
    pub out: PathBuf,
    /// Resample every trajectory to this time step (s) first.
    #[arg(long)]
    pub dt: Option<f64>,
    /// Lag range A:B (s) of the gamma fit; default 0.1 % to 10 % of the
    /// shortest trajectory's duration.
    #[arg(long, value_parser = parse_range)]
    pub lag_range: Option<(f64, f64)>,
    /// Bins of the turn-angle histogram over (-pi, pi].
    #[arg(long, default_value_t = 36)]
    pub bins: usize,
    /// Rediscretise to this step length (m) before taking turning angles.
    #[arg(long)]
    pub step: Option<f64>,
    /// Analyse each file on its own, into DIR/<file stem>/, instead of all
    /// together as one ensemble.
    #[arg(long)]
    pub separate: bool,
    /// Skip the plots (analysis.json only).
    #[arg(long)]
    pub no_plots: bool,
    /// Replace the files of an output folder that is not empty.
    #[arg(long)]
    pub overwrite: bool,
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

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut params = AnalysisParams {
        dt_s: args.dt,
        turn_bins: args.bins,
        turn_step_m: args.step,
        ..Default::default()
    };
    params.gamma.lag_range_s = args.lag_range;
    crate::output::prepare_dir(&args.out, args.overwrite)?;

    let mut failed: Vec<String> = vec![];
    let mut groups: Vec<(PathBuf, Vec<Trajectory>)> = vec![];
    let mut ensemble: Vec<Trajectory> = vec![];
    for file in &args.files {
        match analysis::io::read_trajectories(file) {
            Ok(trajs) if args.separate => groups.push((args.out.join(stem(file)), trajs)),
            Ok(trajs) => ensemble.extend(trajs),
            Err(e) => {
                eprintln!("error: {e}");
                failed.push(file.display().to_string());
            }
        }
    }
    if !ensemble.is_empty() {
        groups.push((args.out.clone(), ensemble));
    }
    for (dir, trajs) in &groups {
        if let Err(e) = write_analysis(dir, trajs, &params, !args.no_plots) {
            let names: Vec<&str> = trajs.iter().map(|t| t.name.as_str()).collect();
            eprintln!("error: analysing {}: {e:#}", names.join(", "));
            failed.push(names.join(", "));
        }
    }
    if !failed.is_empty() {
        bail!(
            "{} of {} inputs failed: {}",
            failed.len(),
            args.files.len(),
            failed.join("; ")
        );
    }
    Ok(())
}

fn stem(file: &Path) -> String {
    file.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "trajectory".into())
}

fn write_analysis(
    dir: &Path,
    trajs: &[Trajectory],
    params: &AnalysisParams,
    plots: bool,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let report = analyze(trajs, params)?;
    let json_path = dir.join("analysis.json");
    let json = serde_json::to_string_pretty(&report).context("cannot serialise the report")?;
    std::fs::write(&json_path, json).with_context(|| format!("cannot write {}", json_path.display()))?;
    if plots {
        plot::report_plots(dir, &report, trajs)?;
    }
    println!(
        "{}: gamma = {:.3} ± {:.3} ({}), {} trajectories, path {:.3} m, {} turns",
        json_path.display(),
        report.gamma,
        report.gamma_stderr,
        report.regime.label(),
        trajs.len(),
        report.path_length_m,
        report.turn_angles.n
    );
    Ok(())
}
