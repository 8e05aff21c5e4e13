//! `walkertrack simulate`: the closed loop in the simulator. Writes
//! `recording.mcap` (every frame, tick, decision and the truth: the run's
//! data), `summary.json` (how well the walker was kept in view) and `log.csv`
//! (one row per frame: what the tracker saw and did, and the truth).

use experiment::{simulate, tracker_params, SimStopReason, SimulateOptions};

use crate::ScenarioChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario: lcd, atta, isopod, homogeneous, or replay:FILE.
    #[arg(long)]
    scenario: String,
    /// Seed of the simulated world (default: the scenario's); the same seed gives the same run.
    #[arg(long)]
    seed: Option<u64>,
    /// Simulated seconds (default: the scenario's); a day at most.
    #[arg(long)]
    duration: Option<f64>,
    /// Allow a run longer than a day (about 490 GB of recording a day).
    #[arg(long)]
    allow_long: bool,
    /// --config, --acquire, --start-pixel, --out, --overwrite (shared with replay).
    #[command(flatten)]
    pub(crate) run: crate::loop_args::LoopArgs,
    /// --json (summary.json's figures), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
    /// The operator's station (--serve): the run then goes at the camera's
    /// real rate, its wheels still until armed on the page.
    #[command(flatten)]
    serve: crate::serve::ServeArgs,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let choice = ScenarioChoice {
        name: args.scenario.clone(),
        config: args.run.config.clone(),
        seed: args.seed,
    };
    let scenario = choice.load_with_duration(args.duration, args.allow_long)?;
    let params = tracker_params(&scenario, args.run.config.as_deref())?;
    let _new_folders = crate::output::NewFolders::note(&args.run.out);
    let station = args.serve.start(&args.run.out)?;
    let options = SimulateOptions {
        start: args.run.start(),
        out: Some(&args.run.out),
        overwrite: args.run.overwrite,
        stop: crate::signals::stop()?,
        live: station.as_ref().map(|(link, _)| link),
    };
    let outcome = simulate(
        &scenario,
        &params,
        &options,
        &crate::progress::Bars::new(!args.summary.quiet && station.is_none()),
    );
    if let Some((_, station)) = station {
        station.finish();
    }
    let outcome = outcome?;
    let summary = serde_json::to_string_pretty(&outcome)?;
    experiment::output::write_file(
        &args.run.out.join("summary.json"),
        format!("{summary}\n").as_bytes(),
        args.run.overwrite,
    )?;
    args.summary.say(&format!(
        "{} frames, {} lost, walker {:.2} m, robot {:.2} m, max off-centre {:.0} px, {:.1} us per step",
        outcome.frames,
        outcome.lost_frames,
        outcome.walker_path_m,
        outcome.robot_path_m,
        outcome.max_offcentre_px,
        outcome.mean_step_us
    ));
    args.summary.json(&outcome)?;
    // Not a success: a script must not take a cut run for the whole one.
    if outcome.stop_reason == SimStopReason::Interrupted {
        anyhow::bail!(
            "interrupted after {} frames: {} is finished and readable, summary.json says so",
            outcome.frames,
            args.run.out.join(experiment::RECORDING_FILE).display()
        );
    }
    Ok(())
}
