//! `walkertrack robot --config robot.toml`: the real-time loop on the robot,
//! recording MCAP exactly as the simulator does; or, with `--hil SCENARIO`,
//! in the loop with the motor board's firmware in simavr and the simulated
//! camera and world, the tracker, arena, PID gains and `[experiment]` those
//! of robot.toml (`experiment::world::in_the_loop_robot`), so a robot.toml
//! is tried before it drives a robot.
//!
//! Everything that can be checked is checked before anything moves: the
//! configuration (every calibration value), the devices (the serial port and
//! the camera exist and may be opened), the output folder. The wheels stay
//! still until the walker is tracked and the operator presses Enter (or, with
//! `--start-when-acquired`, at once). Ctrl-C or SIGTERM, a camera failure, a
//! lost board or a lost walker stop the run safely, each logged and recorded
//! in the recording's `/events`. The worlds themselves, real and in the
//! loop, are assembled by `experiment::world`.

use std::io::BufRead;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;
use calibration::RobotConfig;
use experiment::hil::HilWorld;
use experiment::robot_run::{run_robot, Arming, Controls, LiveControls, RobotOutcome, SafetyParams};
use experiment::world::{self, Assembly, InTheLoop};

use crate::output::prepare_dir;

#[derive(clap::Args)]
pub struct Args {
    /// The robot's calibration, limits and devices (see docs/robot.example.toml).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Output folder (default: the config's [output] folder, then a timestamp-free `run`).
    #[arg(long, short = 'o', value_name = "DIR")]
    out: Option<PathBuf>,
    /// Hardware in the loop: the firmware in simavr drives this simulated
    /// scenario's robot, seen by its simulated camera (no devices needed).
    #[arg(long, value_name = "SCENARIO")]
    hil: Option<String>,
    /// With --hil: the folder holding `harness` and `walkertrack.elf`
    /// (default: $WALKERTRACK_HARNESS and $WALKERTRACK_FIRMWARE, else
    /// ./firmware/build, else the source tree's firmware/build).
    #[arg(long, value_name = "DIR", requires = "hil")]
    firmware_dir: Option<PathBuf>,
    /// Start driving as soon as the walker is tracked, without waiting for Enter.
    #[arg(long)]
    start_when_acquired: bool,
    /// Stop after this many seconds of run time (default: the config's
    /// [output] max_duration_s; with --hil, the scenario's length).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// A search for the lost walker longer than this ends the run, seconds
    /// (default: the config's [tracker.search] timeout_s, 300). A lost
    /// walker is searched for (the robot stops and looks, then spirals if
    /// [tracker.search] spiral is on) and followed again when found.
    #[arg(long, value_name = "S")]
    search_timeout: Option<f64>,
    /// Replace the files of an existing, non-empty output folder.
    #[arg(long)]
    overwrite: bool,
    /// --json (summary.json: how the run went and why it stopped), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
    /// The operator's station (--serve): the page arms and stops the run
    /// instead of Enter and Ctrl-C (which still work).
    #[command(flatten)]
    serve: crate::serve::ServeArgs,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let config = RobotConfig::load(&args.config)?;
    if args.hil.is_none() {
        config.check_devices()?;
    }
    if let Some(d) = args.duration {
        anyhow::ensure!(
            config::limits::positive(d).is_ok(),
            "--duration must be a positive number of seconds, not {d}"
        );
    }
    if let Some(t) = args.search_timeout {
        anyhow::ensure!(
            config::limits::positive(t).is_ok(),
            "--search-timeout must be a positive number of seconds, not {t}"
        );
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| config.output_folder.join("run"));
    let max_duration_s = match (&args.hil, args.duration) {
        (_, Some(d)) => d,
        (Some(name), None) => sim::Scenario::named(name)?.duration_s,
        (None, None) => config.max_duration_s,
    };
    // Before anything is made or moves: the disk must hold the whole run.
    let fps = config.camera.fps;
    let (width, height) = (config.camera_model.width_px, config.camera_model.height_px);
    let need = config::disk::run_bytes(width, height, max_duration_s * fps);
    config::disk::check(
        &format!("a run of up to {max_duration_s:.0} s of {width} x {height} frames at {fps} fps"),
        &out,
        need,
    )
    .map_err(|e| {
        anyhow::anyhow!(
            "{e} (--duration S, or [output] max_duration_s in {})",
            args.config.display()
        )
    })?;
    let _new_folders = crate::output::NewFolders::note(&out);
    prepare_dir(&out, args.overwrite)?;

    let stop = crate::signals::stop_flag()?;
    let go = Arc::new(AtomicBool::new(args.start_when_acquired));
    let station = args.serve.start(&out)?;
    if station.is_some() && !args.start_when_acquired {
        eprintln!("walkertrack: the wheels stay still until the walker is tracked and the operator arms them on the page");
    } else if !args.start_when_acquired {
        let go = Arc::clone(&go);
        eprintln!("walkertrack: the wheels stay still until the walker is tracked and you press Enter");
        std::thread::spawn(move || {
            let mut line = String::new();
            if std::io::stdin().lock().read_line(&mut line).is_ok() {
                go.store(true, Ordering::SeqCst);
            }
        });
    }
    let safety = SafetyParams {
        search_timeout_s: args.search_timeout.unwrap_or(config.tracker.search.timeout_s),
        max_duration_s: Some(max_duration_s),
    };
    let arming = if args.start_when_acquired {
        Arming::WhenAcquired
    } else {
        Arming::Operator
    };
    let path = out.join(experiment::RECORDING_FILE);
    let outcome = match &args.hil {
        Some(name) => {
            let mut scenario = sim::Scenario::named(name)?;
            if let Some(d) = args.duration {
                scenario.duration_s = d;
            }
            // The simulated robot is robot.toml's as calibrated (its true
            // wheels differ as the scenario's physics says).
            scenario.robot.drive = config.drive;
            scenario.robot.limits = config.limits;
            scenario.robot.mount = config.mount;
            scenario.validate()?;
            let (harness, firmware) = hil_paths(args.firmware_dir.as_deref())?;
            let InTheLoop {
                board_process,
                assembly:
                    Assembly {
                        mut world,
                        mut tracker,
                        metadata,
                    },
            } = world::in_the_loop_robot(&config, &scenario, &harness, &firmware)
                .context("cannot start the firmware in simavr (build it with firmware/ci.sh)")?;
            let writer = recording::RecordingWriter::create(&path, &metadata, Default::default())?;
            if let Some((link, _)) = &station {
                link.describe(&metadata, recording::WriterOptions::default().start_time_ns);
            }
            let truth = |w: &HilWorld| w.truth();
            let board = |w: &HilWorld| experiment::live::board_status(w.board(), hal::Clock::now_s(w));
            let controls = Controls {
                stop: &stop,
                go: &go,
                truth: Some(&truth),
                live: station.as_ref().map(|(link, _)| LiveControls {
                    link,
                    board: Some(&board),
                }),
            };
            let outcome = run_robot(&mut world, &mut tracker, writer, arming, safety, controls)?;
            drop(board_process);
            outcome
        }
        None => {
            let Assembly {
                mut world,
                mut tracker,
                metadata,
            } = world::real(&config)?;
            // The recording's start: the robot's clock's wall time, read
            // when it started.
            let options = recording::WriterOptions {
                start_time_ns: hal::Clock::unix_start_ns(&world).unwrap_or(recording::SIMULATION_EPOCH_NS),
                ..Default::default()
            };
            if let Some((link, _)) = &station {
                link.describe(&metadata, options.start_time_ns);
            }
            let writer = recording::RecordingWriter::create(&path, &metadata, options)?;
            let board = |w: &world::RealWorld| experiment::live::board_status(&w.drive, hal::Clock::now_s(w));
            let controls = Controls {
                stop: &stop,
                go: &go,
                truth: None,
                live: station.as_ref().map(|(link, _)| LiveControls {
                    link,
                    board: Some(&board),
                }),
            };
            run_robot(&mut world, &mut tracker, writer, arming, safety, controls)?
        }
    };
    if let Some((_, station)) = station {
        station.finish();
    }
    report(&args.summary, &outcome, &path);
    // What the recording's /events says, where a person looks first.
    let summary = serde_json::to_string_pretty(&outcome)? + "\n";
    experiment::output::write_file(&out.join("summary.json"), summary.as_bytes(), args.overwrite)?;
    args.summary.json(&outcome)
}

/// The firmware harness and image for --hil, and a refusal that says where
/// they were looked for: the path compiled in is only the source tree's,
/// which an installed binary may not have.
pub(crate) fn hil_paths(dir: Option<&std::path::Path>) -> anyhow::Result<(PathBuf, PathBuf)> {
    let in_dir = |d: &std::path::Path| (d.join("harness"), d.join("walkertrack.elf"));
    let env_set = std::env::var_os("WALKERTRACK_HARNESS").is_some();
    let mut tried: Vec<(PathBuf, PathBuf)> = match dir {
        Some(d) => vec![in_dir(d)],
        None if env_set => vec![motor::simavr::default_paths()],
        None => vec![
            in_dir(std::path::Path::new("firmware/build")),
            motor::simavr::default_paths(),
        ],
    };
    if let Some(found) = tried.iter().position(|(h, f)| h.is_file() && f.is_file()) {
        return Ok(tried.swap_remove(found));
    }
    let looked: Vec<String> = tried
        .iter()
        .map(|(h, f)| format!("{} and {}", h.display(), f.display()))
        .collect();
    anyhow::bail!(
        "--hil: the firmware harness and image are not there (looked for {}); build them with \
         firmware/ci.sh, then give --firmware-dir DIR (or WALKERTRACK_HARNESS and WALKERTRACK_FIRMWARE)",
        looked.join("; then ")
    )
}

fn report(summary: &crate::output::Summary, outcome: &RobotOutcome, path: &std::path::Path) {
    let found = outcome
        .losses
        .iter()
        .filter(|l| l.reacquired_at_s.is_some())
        .count();
    summary.say(&format!(
        "{} frames, {} without the walker ({} losses, {found} found again); armed at {}; stopped at {:.2} s: {:?}",
        outcome.frames,
        outcome.lost_frames,
        outcome.losses.len(),
        outcome
            .armed_at_s
            .map(|t| format!("{t:.2} s"))
            .unwrap_or_else(|| "never".into()),
        outcome.stopped_at_s,
        outcome.stop
    ));
    summary.say(&format!("recording: {}", path.display()));
}
