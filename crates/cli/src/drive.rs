//! `walkertrack drive ROUTINE --config robot.toml`: the robot moved on
//! command and recorded like a run (`experiment::drive`): the calibration
//! routines (`straight`, `spin`, `square`, `latency`), whose recordings
//! `walkertrack calibrate drives` reads, and `manual` driving from the
//! keyboard (`crate::keyboard`), a script of timed commands, or the
//! operator's page (`--serve`: `GET /drive`, `POST /api/drive`, under the
//! station's token).
//!
//! The robot is robot.toml's (its wheels as calibrated so far, its limits,
//! its `[arena]` about where it is put down); with `--sim SCENARIO` the
//! simulator's robot and camera stand in for it, with `--hil SCENARIO` the
//! motor board's firmware in simavr drives the simulated robot. Every
//! command is bounded by `--speed`, `--turn-rate`, the wheel limits and
//! the arena, a manual one holds for the 0.5 s watchdog only; Ctrl-C or
//! SIGTERM stops the wheels and closes the recording. Before anything
//! moves the disk must hold the drive's recording.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use calibration::RobotConfig;
use experiment::drive::{
    run_drive, DriveCommand, DriveControls, DriveOutcome, DriveParams, DriveSetup, ManualInput, ManualPoll,
    Routine, Script,
};
use experiment::hil::HilWorld;
use experiment::world::{self, Assembly, InTheLoop};
use hal::{Clock, Drive, Frame, FrameSource, HalError};
use robot::{EncoderReading, WheelSpeeds};

use crate::keyboard::{KeyMap, Keys, RawTerminal};
use crate::output::prepare_dir;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    routine: RoutineArgs,
}

#[derive(clap::Subcommand)]
enum RoutineArgs {
    /// Straight ahead this far by odometry (calibrate drives --straight: the wheel radius).
    Straight {
        /// Length, metres (negative: backwards).
        #[arg(long, allow_hyphen_values = true)]
        distance: f64,
        #[command(flatten)]
        common: Common,
    },
    /// Turn in place this many turns by odometry (calibrate drives --spin: the wheel separation).
    Spin {
        /// Turns, counter-clockwise positive (e.g. 3 or -3).
        #[arg(long, allow_hyphen_values = true)]
        turns: f64,
        #[command(flatten)]
        common: Common,
    },
    /// The UMBmark square: four legs, a quarter turn in place after each (drive it both ways).
    Square {
        /// Side, metres.
        #[arg(long, default_value_t = 2.0)]
        side: f64,
        /// Turn right after each leg (default: left, counter-clockwise).
        #[arg(long)]
        clockwise: bool,
        #[command(flatten)]
        common: Common,
    },
    /// Steps of the forward speed from standing, forth and back (calibrate drives --latency).
    Latency {
        /// Steps forward, each followed by one back.
        #[arg(long, default_value_t = 5)]
        steps: u32,
        #[command(flatten)]
        common: Common,
    },
    /// Drive by hand: the keyboard (arrows or WASD, space stops, q quits), --script FILE or the page (--serve).
    Manual {
        /// Timed commands instead of the keyboard: `t_s,forward_m_s,turn_rad_s` a line.
        #[arg(long, value_name = "FILE")]
        script: Option<PathBuf>,
        /// The operator's page drives too: GET /drive on the station (see docs/operator.md).
        #[command(flatten)]
        serve: crate::serve::ServeArgs,
        #[command(flatten)]
        common: Common,
    },
}

/// What every routine takes.
#[derive(clap::Args)]
struct Common {
    /// The robot's calibration, limits, arena and devices (docs/robot.example.toml).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// Output folder: recording.mcap, summary.json (default: the config's [output] folder's `drive`).
    #[arg(long, short = 'o', value_name = "DIR")]
    out: Option<PathBuf>,
    /// Replace the files of an existing, non-empty output folder.
    #[arg(long)]
    overwrite: bool,
    /// The simulator's robot and camera instead of the devices (robot.toml's wheels as the nominal ones).
    #[arg(long, value_name = "SCENARIO", conflicts_with = "hil")]
    sim: Option<String>,
    /// Hardware in the loop: the firmware in simavr drives this scenario's simulated robot.
    #[arg(long, value_name = "SCENARIO")]
    hil: Option<String>,
    /// With --sim or --hil: a scenario file overriding the preset (e.g. [robot.physics] wheel errors).
    #[arg(long, value_name = "FILE")]
    scenario_config: Option<PathBuf>,
    /// With --hil: the folder holding `harness` and `walkertrack.elf` (as `robot --firmware-dir`).
    #[arg(long, value_name = "DIR", requires = "hil")]
    firmware_dir: Option<PathBuf>,
    /// Fastest forward speed, m/s (a routine's lines, a manual key's speed).
    #[arg(long, value_name = "M_S", default_value_t = DriveParams::default().speed_m_s)]
    speed: f64,
    /// Fastest turn rate, rad/s (a routine's turns, a manual key's).
    #[arg(long, value_name = "RAD_S", default_value_t = DriveParams::default().turn_rad_s)]
    turn_rate: f64,
    /// Standing still before, between and after a routine's legs, seconds.
    #[arg(long, value_name = "S", default_value_t = DriveParams::default().pause_s)]
    pause: f64,
    /// The drive ends here at the latest, seconds.
    #[arg(long, value_name = "S", default_value_t = DriveParams::default().max_duration_s)]
    duration: f64,
    /// Print the summary (summary.json) on standard output.
    #[arg(long)]
    json: bool,
    /// Say nothing on standard error but errors.
    #[arg(long, short = 'q')]
    quiet: bool,
}

/// Where a drive's commands come from besides a routine: the keyboard and
/// the page into one channel, or a script; the keyboard's `q` closes it.
struct Operator {
    commands: Receiver<DriveCommand>,
    quit: Arc<AtomicBool>,
}

impl ManualInput for Operator {
    fn poll(&mut self, now_s: f64) -> ManualPoll {
        if self.quit.load(Ordering::SeqCst) {
            return ManualPoll::Closed;
        }
        self.commands.poll(now_s)
    }
}

/// A simulated world held to the wall clock, for a person driving it: a
/// frame is handed out no earlier than its time since the first.
struct Paced<W> {
    world: W,
    /// Held to the wall clock (else as fast as it goes).
    paced: bool,
    started: Option<(Instant, f64)>,
}

impl<W: FrameSource + Clock> FrameSource for Paced<W> {
    fn frame_size(&self) -> (u32, u32) {
        self.world.frame_size()
    }

    fn next_frame(&mut self, frame: &mut Frame) -> Result<(), HalError> {
        self.world.next_frame(frame)?;
        if !self.paced {
            return Ok(());
        }
        let now_s = self.world.now_s();
        let (wall, sim_s) = *self.started.get_or_insert((Instant::now(), now_s));
        let ahead_s = (now_s - sim_s) - wall.elapsed().as_secs_f64();
        if ahead_s > 0.0 {
            std::thread::sleep(std::time::Duration::from_secs_f64(ahead_s));
        }
        Ok(())
    }
}

impl<W: Drive> Drive for Paced<W> {
    fn command(&mut self, speeds: WheelSpeeds) -> Result<(), HalError> {
        self.world.command(speeds)
    }

    fn read_encoders(&mut self) -> Result<EncoderReading, HalError> {
        self.world.read_encoders()
    }

    fn stop(&mut self) -> Result<(), HalError> {
        self.world.stop()
    }
}

impl<W: Clock> Clock for Paced<W> {
    fn now_s(&self) -> f64 {
        self.world.now_s()
    }
}

/// What one drive is to do, read from the flags.
struct Plan<'a> {
    routine: Routine,
    params: DriveParams,
    common: &'a Common,
    script: Option<Script>,
    serve: Option<&'a crate::serve::ServeArgs>,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let (routine, common, script, serve) = match &args.routine {
        RoutineArgs::Straight { distance, common } => {
            anyhow::ensure!(
                distance.is_finite() && *distance != 0.0,
                "--distance must be a non-zero number of metres, not {distance}"
            );
            (
                Routine::Straight {
                    distance_m: *distance,
                },
                common,
                None,
                None,
            )
        }
        RoutineArgs::Spin { turns, common } => {
            anyhow::ensure!(
                turns.is_finite() && *turns != 0.0 && turns.abs() <= 100.0,
                "--turns must be a non-zero number of turns, at most 100 either way, not {turns}"
            );
            (Routine::Spin { turns: *turns }, common, None, None)
        }
        RoutineArgs::Square {
            side,
            clockwise,
            common,
        } => {
            crate::limits::flag("side", config::limits::within(*side, 0.05, 20.0, "metres"))?;
            let routine = Routine::Square {
                side_m: *side,
                clockwise: *clockwise,
            };
            (routine, common, None, None)
        }
        RoutineArgs::Latency { steps, common } => {
            anyhow::ensure!(
                (1..=100).contains(steps),
                "--steps must be between 1 and 100, not {steps}"
            );
            (Routine::Latency { steps: *steps }, common, None, None)
        }
        RoutineArgs::Manual {
            script,
            serve,
            common,
        } => {
            let script = script
                .as_deref()
                .map(|path| -> anyhow::Result<Script> {
                    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
                    Script::parse(&text)
                        .map_err(|(line, message)| anyhow::anyhow!("{}:{line}: {message}", path.display()))
                })
                .transpose()?;
            (Routine::Manual, common, script, Some(serve))
        }
    };
    let params = DriveParams {
        speed_m_s: common.speed,
        turn_rad_s: common.turn_rate,
        pause_s: common.pause,
        max_duration_s: common.duration,
        ..DriveParams::default()
    };
    for (flag, value) in [
        ("speed", params.speed_m_s),
        ("turn-rate", params.turn_rad_s),
        ("pause", params.pause_s),
        ("duration", params.max_duration_s),
    ] {
        anyhow::ensure!(
            config::limits::positive(value).is_ok(),
            "--{flag} must be a positive number, not {value}"
        );
    }
    drive(Plan {
        routine,
        params,
        common,
        script,
        serve,
    })
}

/// How long `routine` should take at `params`' speeds, seconds: the
/// disk's check (a manual drive: its script's length, else the longest).
fn expected_s(routine: Routine, params: &DriveParams, script: Option<&Script>) -> f64 {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let (v, w, pause) = (params.speed_m_s, params.turn_rad_s, params.pause_s);
    let moving = match routine {
        Routine::Straight { distance_m } => distance_m.abs() / v + 2.0 * pause,
        Routine::Spin { turns } => TAU * turns.abs() / w + 2.0 * pause,
        Routine::Square { side_m, .. } => 4.0 * (side_m / v + FRAC_PI_2 / w) + 8.0 * pause,
        Routine::Latency { steps } => f64::from(steps) * 2.0 * (params.step_s + pause),
        Routine::Manual => return script.map_or(params.max_duration_s, |s| s.duration_s() + 1.0),
    };
    // Room for the slow approaches to each end.
    (2.0 * moving + 10.0).min(params.max_duration_s)
}

fn drive(plan: Plan<'_>) -> anyhow::Result<()> {
    let common = plan.common;
    let config = RobotConfig::load(&common.config)?;
    let simulated = common.sim.as_ref().or(common.hil.as_ref());
    if simulated.is_none() {
        anyhow::ensure!(
            common.scenario_config.is_none(),
            "--scenario-config is for --sim or --hil"
        );
        config.check_devices()?;
    }
    let out = common
        .out
        .clone()
        .unwrap_or_else(|| config.output_folder.join("drive"));
    let expected_s = expected_s(plan.routine, &plan.params, plan.script.as_ref());
    let fps = config.camera.fps;
    let (width, height) = (config.camera_model.width_px, config.camera_model.height_px);
    config::disk::check(
        &format!("a drive of up to {expected_s:.0} s of {width} x {height} frames at {fps} fps"),
        &out,
        config::disk::run_bytes(width, height, expected_s * fps),
    )?;
    let _new_folders = crate::output::NewFolders::note(&out);
    prepare_dir(&out, common.overwrite)?;

    let stop = crate::signals::stop_flag()?;
    let quit = Arc::new(AtomicBool::new(false));
    let (send, commands) = channel();
    let mut interactive = false;
    let mut station = None;
    let mut terminal = None;
    let mut script = plan.script;
    if plan.routine == Routine::Manual && script.is_none() {
        if let Some(serve) = plan.serve.filter(|s| s.serve.is_some()) {
            station = serve.start_with_drive(&out, Some(send.clone()))?;
            interactive = true;
        }
        terminal = RawTerminal::new();
        if terminal.is_some() {
            let map = KeyMap {
                speed_m_s: plan.params.speed_m_s,
                turn_rad_s: plan.params.turn_rad_s,
            };
            let (send, quit) = (send.clone(), Arc::clone(&quit));
            // Blocked reading until a key; the process's end ends it.
            std::thread::spawn(move || crate::keyboard::pump(Keys::new(std::io::stdin()), map, send, &quit));
            interactive = true;
            say(
                common,
                "walkertrack: drive with the arrow keys or WASD (hold a key), space stops, q quits",
            );
        }
        anyhow::ensure!(
            interactive,
            "drive manual needs a terminal on standard input, --script FILE or --serve"
        );
    }
    drop(send);
    let mut operator = Operator {
        commands,
        quit: Arc::clone(&quit),
    };
    let manual: Option<&mut dyn ManualInput> = match (&mut script, plan.routine) {
        (Some(script), _) => Some(script),
        (None, Routine::Manual) => Some(&mut operator),
        (None, _) => None,
    };
    let path = out.join(experiment::RECORDING_FILE);
    let outcome = match simulated {
        Some(name) => {
            let mut scenario = crate::ScenarioChoice {
                name: name.clone(),
                config: common.scenario_config.clone(),
                seed: None,
            }
            .load()?;
            // The simulated robot is robot.toml's as calibrated so far;
            // its true wheels differ as the scenario's physics says.
            scenario.robot.drive = config.drive;
            scenario.robot.limits = config.limits;
            scenario.robot.mount = config.mount;
            scenario.robot.physics.counter_bits = config.counter_bits;
            scenario.duration_s = plan.params.max_duration_s + 1.0;
            scenario.validate()?;
            let setup = DriveSetup::of_robot(&config)?;
            if common.hil.is_some() {
                let (harness, firmware) = crate::robot::hil_paths(common.firmware_dir.as_deref())?;
                let InTheLoop {
                    board_process,
                    assembly: Assembly {
                        mut world, metadata, ..
                    },
                } = world::in_the_loop_robot(&config, &scenario, &harness, &firmware)
                    .context("cannot start the firmware in simavr (build it with firmware/ci.sh)")?;
                let writer = recording::RecordingWriter::create(&path, &metadata, Default::default())?;
                let truth = |w: &HilWorld| w.truth();
                let controls = DriveControls {
                    stop: &stop,
                    manual,
                    truth: Some(&truth),
                };
                let outcome = run_drive(&mut world, &setup, plan.routine, &plan.params, writer, controls)?;
                drop(board_process);
                outcome
            } else {
                let sim = sim::Simulator::new(&scenario)?;
                let camera = *sim.camera_model();
                let Assembly {
                    world, mut metadata, ..
                } = world::robot(&config, sim)?;
                metadata.source = "simulator".into();
                metadata.seed = Some(scenario.seed);
                metadata.calibration = recording::Calibration::new(
                    camera,
                    config.mount,
                    config.drive,
                    config.counter_bits,
                    scenario.fps,
                );
                let writer = recording::RecordingWriter::create(&path, &metadata, Default::default())?;
                // Nobody driving by hand: as fast as the simulator goes.
                let mut world = Paced {
                    world,
                    paced: interactive,
                    started: None,
                };
                let truth =
                    |w: &Paced<sim::Simulator>| w.world.last_truth().map(experiment::simulate::truth_record);
                let controls = DriveControls {
                    stop: &stop,
                    manual,
                    truth: Some(&truth),
                };
                run_drive(&mut world, &setup, plan.routine, &plan.params, writer, controls)?
            }
        }
        None => {
            let setup = DriveSetup::of_robot(&config)?;
            let Assembly {
                mut world, metadata, ..
            } = world::real(&config)?;
            let options = recording::WriterOptions {
                start_time_ns: Clock::unix_start_ns(&world).unwrap_or(recording::SIMULATION_EPOCH_NS),
                ..Default::default()
            };
            let writer = recording::RecordingWriter::create(&path, &metadata, options)?;
            let controls = DriveControls {
                stop: &stop,
                manual,
                truth: None,
            };
            run_drive(&mut world, &setup, plan.routine, &plan.params, writer, controls)?
        }
    };
    drop(terminal);
    if let Some((_, station)) = station {
        station.finish();
    }
    report(common, &outcome, &path);
    let summary = serde_json::to_string_pretty(&outcome)? + "\n";
    experiment::output::write_file(&out.join("summary.json"), summary.as_bytes(), common.overwrite)?;
    if common.json {
        crate::output::print_stdout(&summary)?;
    }
    Ok(())
}

fn say(common: &Common, text: &str) {
    if !common.quiet {
        eprintln!("{text}");
    }
}

fn report(common: &Common, outcome: &DriveOutcome, path: &Path) {
    let [x, y] = outcome.odometry_end_m;
    say(
        common,
        &format!(
            "walkertrack: {} frames; ticks right {}, left {}; by odometry at ({x:.4}, {y:.4}) m, turned {:.2}°; \
             braked by the arena in {} frames, stopped by the watchdog in {}; ended at {:.2} s: {:?}",
            outcome.frames,
            outcome.ticks_right,
            outcome.ticks_left,
            outcome.turned_rad.to_degrees(),
            outcome.braked_frames,
            outcome.watchdog_frames,
            outcome.stopped_at_s,
            outcome.stop
        ),
    );
    say(common, &format!("walkertrack: recording: {}", path.display()));
}
