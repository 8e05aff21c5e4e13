//! `walkertrack replay RECORDING --out DIR`: the real-time tracker run again
//! on a recording's frames, encoder readings and clock (the fourth world,
//! `experiment::replay`), for tuning the tracker on real runs: with the
//! recording's own settings it decides what it decided; `--config FILE`
//! lays a `[tracker]` table over them; the tracker starts as the run's did
//! (the recording's `start_json`) unless `--start-pixel` or `--acquire`
//! says otherwise. Writes `DIR/log.csv` (the columns of
//! `simulate`'s, so the two compare row by row) and `DIR/replay.json` (the
//! frames whose decision differs from the recorded one).

use std::path::PathBuf;

use anyhow::Context;
use experiment::replay::{recorded_params, recorded_start, replay};

#[derive(clap::Args)]
#[command(
    mut_arg("config", |a| a.help("A TOML file whose `[tracker]` table is laid over the recording's settings.")),
    mut_arg("acquire", |a| a.help(
        "Find the walker by frame differencing (as `simulate --acquire`) instead \
         of from the first frame's centre (default: as the recording says its run started)."
    )),
    mut_arg("start_pixel", |a| a.help(
        "Start from this pixel of the first frame (column,row) (default: as the recording says its run started)."
    )),
    mut_arg("out", |a| a.help("Output folder: log.csv, replay.json.")),
)]
pub struct Args {
    /// The recording (`recording.mcap` of simulate or robot).
    recording: PathBuf,
    /// --config, --acquire, --start-pixel, --out, --overwrite (shared with simulate).
    #[command(flatten)]
    pub(crate) run: crate::loop_args::LoopArgs,
    /// --json (replay.json), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let recorded = recorded_params(&args.recording)?;
    let camera = recording::Recording::open(&args.recording)?
        .calibration()
        .camera();
    let params = experiment::simulate::tracker_params_over(recorded, &camera, args.run.config.as_deref())?;
    // The flags' start, else the recording's own (its `start_json`), else
    // the first frame's centre (a recording made before it was recorded).
    let start = match args.run.start_given() {
        Some(start) => start,
        None => recorded_start(&args.recording)?.unwrap_or(experiment::world::Start::Centre),
    };
    let out = &args.run.out;
    let _new_folders = crate::output::NewFolders::note(out);
    let summary = replay(&args.recording, &params, start, out, args.run.overwrite)
        .with_context(|| format!("replaying {}", args.recording.display()))?;
    args.summary.say(&format!(
        "{} frames replayed, {} compared, {} decided otherwise than recorded{}",
        summary.frames,
        summary.compared,
        summary.differing,
        summary
            .first_difference
            .as_deref()
            .map(|d| format!(" (first: {d})"))
            .unwrap_or_default()
    ));
    let json = serde_json::to_string_pretty(&summary)? + "\n";
    experiment::output::write_file(&out.join("replay.json"), json.as_bytes(), args.run.overwrite)?;
    args.summary.json(&summary)
}
