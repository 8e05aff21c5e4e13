//! `walkertrack sim-frames`: renders N frames of a scenario with the robot
//! driven along a fixed open-loop programme, and writes them as PNG with
//! `truth.csv`, the ground truth of every frame.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use hal::{Clock, Drive, Frame, FrameSource};

use crate::output::{prepare_dir, write_grey_png};
use crate::ScenarioChoice;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario preset: lcd, atta, isopod, homogeneous.
    #[arg(long)]
    scenario: String,
    /// Seed of every random thing in the run (default: the scenario's).
    #[arg(long)]
    seed: Option<u64>,
    /// TOML file overriding the preset's keys (see `walkertrack scenarios --show NAME`).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Number of frames to render.
    #[arg(long)]
    frames: u64,
    /// Folder for frame_NNNNNN.png and truth.csv.
    #[arg(long, short = 'o', value_name = "DIR")]
    out: PathBuf,
    /// Replace the files of an existing, non-empty --out folder.
    #[arg(long)]
    overwrite: bool,
    /// --json (the frames written, the scenario and its seed), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub const TRUTH_HEADER: &str = "frame,t,walker_x,walker_y,walker_heading,robot_x,robot_y,robot_theta,camera_x,camera_y,camera_theta,walker_u,walker_v";

pub fn run(args: &Args) -> anyhow::Result<()> {
    let choice = ScenarioChoice {
        name: args.scenario.clone(),
        config: args.config.clone(),
        seed: args.seed,
    };
    let scenario = choice.load()?;
    crate::limits::flag(
        "frames",
        config::limits::count_within(
            args.frames,
            1,
            1_000_000,
            "frames rendered, one PNG of about 130 kB each (1e6 is 130 GB)",
        ),
    )?;
    let mut sim = sim::Simulator::new(&scenario).context("cannot build the simulated world")?;
    prepare_dir(&args.out, args.overwrite)?;
    let truth_path = args.out.join("truth.csv");
    let mut truth = std::io::BufWriter::new(recording::files::create_new(&truth_path, args.overwrite)?);
    writeln!(truth, "{TRUTH_HEADER}")?;
    let (w, h) = sim.frame_size();
    let mut frame = Frame::new(w, h);
    let path = sim::OpenLoopPath::default();
    let mut written = 0;
    for _ in 0..args.frames {
        sim.command(path.command_at(sim.now_s()))?;
        match sim.next_frame(&mut frame) {
            Ok(()) => {}
            Err(hal::HalError::EndOfStream { .. }) => {
                eprintln!("walkertrack: the scenario ended after {written} frames");
                break;
            }
            Err(e) => return Err(e.into()),
        }
        let t = sim
            .last_truth()
            .context("the simulator gave a frame without truth")?;
        let png_path = args.out.join(format!("frame_{:06}.png", frame.index));
        write_grey_png(&png_path, w, h, &frame.pixels)?;
        writeln!(
            truth,
            "{},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.3},{:.3}",
            t.frame,
            t.time_s,
            t.walker.position.x,
            t.walker.position.y,
            t.walker.heading_rad,
            t.robot.x,
            t.robot.y,
            t.robot.theta,
            t.camera.x,
            t.camera.y,
            t.camera.theta,
            t.walker_px.x,
            t.walker_px.y
        )?;
        written += 1;
    }
    truth
        .flush()
        .with_context(|| format!("cannot write {}", truth_path.display()))?;
    args.summary.say(&format!(
        "wrote {written} frames of `{}` (seed {}) and truth.csv to {}",
        scenario.name,
        scenario.seed,
        args.out.display()
    ));
    args.summary.json(&serde_json::json!({
        "frames": written,
        "scenario": scenario.name,
        "seed": scenario.seed,
        "out": args.out.display().to_string(),
        "truth": truth_path.display().to_string(),
    }))
}
