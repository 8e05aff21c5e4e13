//! `walkertrack validate --scenario NAME [--runs N] [--seed S] --out DIR`:
//! the paper's validation (§V.A) with numbers. One walker trajectory is
//! generated, tracked N times from different starting headings, each run
//! reconstructed and compared with it; writes `validation.json`, the
//! figures and `report.html`. With `--real RUN_DIR... --shown FILE`,
//! runs the robot tracked on a real screen (`walkertrack lcd`) are scored
//! against what the screen showed instead (`experiment::validate_real`).

use std::path::PathBuf;
use std::time::Instant;

use experiment::validate::{validate, ValidateParams, MAX_RUNS};

use crate::{limits, ScenarioChoice};

#[derive(clap::Args)]
pub struct Args {
    /// Scenario: lcd, atta, isopod, homogeneous, or replay:FILE.
    #[arg(long, required_unless_present = "real")]
    scenario: Option<String>,
    /// Score these reconstruction folders of real runs (tracked on a screen
    /// showing `walkertrack lcd`) instead of simulating.
    #[arg(long, value_name = "RUN_DIR", num_args = 1.., requires = "shown", conflicts_with = "scenario")]
    real: Vec<PathBuf>,
    /// With --real: the shown trajectory (`walkertrack lcd`'s DIR/shown.csv).
    #[arg(long, value_name = "FILE")]
    shown: Option<PathBuf>,
    /// With --real: how runs are aligned in time: auto (the start marker
    /// where the run's recording is found, else speed), marker or speed.
    #[arg(long, default_value = "auto", value_parser = ["auto", "marker", "speed"])]
    align: String,
    /// How many times the generated trajectory is tracked.
    #[arg(long, default_value_t = ValidateParams::default().runs)]
    runs: usize,
    /// Seed of the generated walker; run k's world is seeded SEED + k.
    #[arg(long, default_value_t = ValidateParams::default().seed)]
    seed: u64,
    /// Simulated seconds (default: the scenario's); a day at most.
    #[arg(long)]
    duration: Option<f64>,
    /// Allow runs longer than a day.
    #[arg(long)]
    allow_long: bool,
    /// TOML file overriding the scenario's keys, and the tracker's under [tracker].
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Step (m) of the rediscretisation before turning angles (default: the
    /// virtual walker's step, else 5 mm).
    #[arg(long, value_name = "M")]
    turn_step: Option<f64>,
    /// Runs in parallel (default: one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Keep each run's recording.mcap (large: about 190 kB a frame).
    #[arg(long)]
    keep_recordings: bool,
    /// Output folder: validation.json, report.html, runs/run-NN/.
    #[arg(long, short = 'o', value_name = "DIR")]
    out: PathBuf,
    /// Replace the files of an existing, non-empty --out folder.
    #[arg(long)]
    overwrite: bool,
    /// --json (validation.json), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let (Some(name), None) = (&args.scenario, &args.shown) else {
        return run_real(args);
    };
    let choice = ScenarioChoice {
        name: name.clone(),
        config: args.config.clone(),
        seed: Some(args.seed),
    };
    // Before anything is generated or written.
    limits::flag(
        "runs",
        config::limits::count_within(
            args.runs as u64,
            1,
            MAX_RUNS as u64,
            "each run is a whole experiment tracked and reconstructed (about a minute here); the paper's validation uses 10",
        ),
    )?;
    let scenario = choice.load_with_duration(args.duration, args.allow_long)?;
    let tracker = experiment::tracker_params(&scenario, args.config.as_deref())?;
    check_memory(&scenario, args.runs, limits::threads(args.threads)?)?;
    let params = ValidateParams {
        runs: args.runs,
        seed: args.seed,
        threads: limits::threads(args.threads)?,
        turn_step_m: args.turn_step,
        keep_recordings: args.keep_recordings,
        overwrite: args.overwrite,
        stop: crate::signals::stop()?,
        ..ValidateParams::default()
    };
    let _new_folders = crate::output::NewFolders::note(&args.out);
    let started = Instant::now();
    let v = validate(&scenario, &tracker, &params, &args.out, &args.summary.bars())?;
    let a = &v.aggregate;
    args.summary.say(&format!(
        "{} runs of {}: {} passed; lost frames {}, fused ATE mean {:.3} mm max {:.3} mm, \
         max |gamma diff| {:.4}, max turn JS {:.4}; {:.0} s",
        a.runs,
        v.scenario,
        a.runs_passed,
        a.lost_frames_total,
        a.ate_mean_m.fused * 1e3,
        a.ate_max_m.fused * 1e3,
        a.gamma_difference_max,
        a.turn_hist_distance_max,
        started.elapsed().as_secs_f64()
    ));
    args.summary
        .say(&format!("report: {}", args.out.join("report.html").display()));
    args.summary.json(&v)
}

/// `--real`: the runs scored against the shown trajectory.
fn run_real(args: &Args) -> anyhow::Result<()> {
    use experiment::validate_real::{validate_real, RealParams, TimeAlignment};
    let Some(shown) = &args.shown else {
        anyhow::bail!("--real needs --shown FILE (walkertrack lcd's DIR/shown.csv)");
    };
    if args.real.is_empty() {
        anyhow::bail!("--shown needs --real RUN_DIR...: the reconstruction folders of the runs to score");
    }
    let params = RealParams {
        time: match args.align.as_str() {
            "marker" => TimeAlignment::Marker,
            "speed" => TimeAlignment::Speed,
            _ => TimeAlignment::Auto,
        },
        turn_step_m: args.turn_step,
        overwrite: args.overwrite,
        ..RealParams::default()
    };
    let _new_folders = crate::output::NewFolders::note(&args.out);
    let v = validate_real(&args.real, shown, &params, &args.out)?;
    let a = &v.aggregate;
    let mm = |m: Option<f64>| m.map_or("-".to_string(), |m| format!("{:.3}", m * 1e3));
    for r in &v.runs {
        args.summary.say(&format!(
            "run {} ({}): aligned by {:?}, delay {:.3} s; ATE {:.3} mm (RO {}, MVO {}, fused {}), \
             gamma {:.4} vs {:.4}, turn JS {:.4}: {}",
            r.run,
            r.dir.display(),
            r.alignment.time_by,
            r.alignment.delay_s,
            r.alignment.rms_m * 1e3,
            mm(r.ate_m.ro),
            mm(r.ate_m.mvo),
            mm(r.ate_m.fused),
            r.gamma_est,
            r.gamma_true,
            r.turn_hist_distance,
            if r.passed { "pass" } else { "fail" }
        ));
    }
    args.summary.say(&format!(
        "{} real runs: {} passed; fused ATE mean {} mm max {} mm, max |gamma diff| {:.4}, max turn JS {:.4}",
        a.runs,
        a.runs_passed,
        mm(a.ate_mean_m.fused),
        mm(a.ate_max_m.fused),
        a.gamma_difference_max,
        a.turn_hist_distance_max
    ));
    args.summary
        .say(&format!("report: {}", args.out.join("report.html").display()));
    args.summary.json(&v)
}

/// Refuses a validation whose runs under way (`--threads`, or one run as
/// long as `--duration`) or whose finished runs kept for the figures
/// (`--runs`) need more memory than is available.
fn check_memory(scenario: &sim::Scenario, runs: usize, threads: usize) -> anyhow::Result<()> {
    use config::memory::{run_bytes, validation_bytes};
    let (frames, kept) = limits::run_frames(scenario);
    let at_once = limits::resolved_threads(threads).min(runs);
    let under_way = at_once as f64 * run_bytes(frames, kept);
    let what = if at_once > 1 {
        format!("--threads {threads}: {at_once} runs of {frames} frames at once")
    } else {
        let duration = config::limits::number(scenario.duration_s);
        format!("--duration {duration}: a run of {frames} frames")
    };
    limits::memory(&what, under_way)?;
    limits::memory(
        &format!("--runs {runs}: {runs} runs of {frames} frames, kept for the figures"),
        validation_bytes(runs as f64, at_once as f64, frames, kept),
    )
}
