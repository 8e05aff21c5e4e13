//! `walkertrack demo [--out DIR]`: one whole simulated experiment, end to
//! end (closed-loop tracking and recording, reconstruction, analysis,
//! figures), and `DIR/report.html`, the page to read first.

use std::path::PathBuf;
use std::time::Instant;

use experiment::demo::{demo, DemoParams};

#[derive(clap::Args)]
pub struct Args {
    /// Output folder: report.html, the recording, the trajectories, the figures.
    #[arg(long, short = 'o', value_name = "DIR", default_value = "walkertrack-demo")]
    out: PathBuf,
    /// Seed of the simulated world (the same seed gives the same run).
    #[arg(long, default_value_t = DemoParams::default().seed)]
    seed: u64,
    /// Simulated seconds; a day at most.
    #[arg(long, default_value_t = DemoParams::default().duration_s)]
    duration: f64,
    /// Allow a run longer than a day.
    #[arg(long)]
    allow_long: bool,
    /// Worker threads for the reconstruction (default: every core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Replace the files of an existing, non-empty --out folder.
    #[arg(long)]
    overwrite: bool,
    /// --json (demo.json's figures), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    crate::limits::flag(
        "duration",
        config::limits::within(args.duration, 1e-3, f64::MAX, "simulated seconds, more than none"),
    )?;
    crate::limits::duration(args.duration, args.allow_long, "--duration")?;
    let params = DemoParams {
        seed: args.seed,
        duration_s: args.duration,
        threads: crate::limits::threads(args.threads)?,
        overwrite: args.overwrite,
        stop: crate::signals::stop()?,
        ..DemoParams::default()
    };
    let mut scenario = sim::Scenario::named(&params.scenario)?;
    scenario.duration_s = args.duration;
    let (frames, kept) = crate::limits::run_frames(&scenario);
    crate::limits::memory(
        &format!(
            "--duration {}: a run of {frames} frames",
            config::limits::number(args.duration)
        ),
        config::memory::run_bytes(frames, kept),
    )?;
    let _new_folders = crate::output::NewFolders::note(&args.out);
    let started = Instant::now();
    let s = demo(&params, &args.out, &args.summary.bars())?;
    args.summary.say(&format!(
        "{:.0} s of the {} scenario: {} frames, {} lost; walker {:.2} m, error (RMS) RO {:.2} mm, MVO {:.2} mm, fused {:.2} mm; \
         gamma {:.2} ± {:.2} ({}); {:.1} s",
        s.duration_s,
        s.scenario,
        s.frames,
        s.lost_frames,
        s.walker_path_m,
        s.ate_m.ro * 1e3,
        s.ate_m.mvo * 1e3,
        s.ate_m.fused * 1e3,
        s.gamma,
        s.gamma_stderr,
        s.regime,
        started.elapsed().as_secs_f64()
    ));
    args.summary
        .say(&format!("report: {}", args.out.join("report.html").display()));
    args.summary.json(&s)
}
