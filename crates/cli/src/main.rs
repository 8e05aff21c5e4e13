//! `walkertrack`: the command line of the instrument. Each subcommand lives
//! in its own module and only parses, calls the libraries and reports.

mod analyze;
mod batch;
mod calibrate;
mod calibrate_drives;
mod compare;
mod demo;
mod drive;
mod grammar;
mod inspect;
mod keyboard;
mod lcd;
mod limits;
mod loop_args;
mod output;
mod progress;
mod reconstruct;
mod recover;
mod replay;
mod report;
mod review;
mod robot;
mod serve;
mod signals;
mod sim_frames;
mod simulate;
mod station;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

/// `walkertrack --version`: the package's version and the commit it was
/// built from (`build.rs`; "commit unknown" outside git).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("WALKERTRACK_COMMIT"), ")");

#[derive(Parser)]
#[command(
    name = "walkertrack",
    version = VERSION,
    about = "Follow a millimetric walker with a robot, record it, reconstruct and analyse its trajectory"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// One whole simulated experiment, end to end, and its report (DIR/report.html): start here.
    Demo(demo::Args),
    /// The paper's validation: one generated trajectory tracked N times, compared with numbers.
    Validate(validate::Args),
    /// Show a virtual walker on a real screen (the validation on hardware); DIR/shown.csv is what it showed.
    Lcd(lcd::Args),
    /// Run the closed loop in the simulator: track the walker, keep it in view.
    Simulate(simulate::Args),
    /// Reconstruct the walker's trajectory on the ground from a recording (or footage).
    Reconstruct(reconstruct::Args),
    /// A batch of reconstructions on a Slurm cluster: job-array scripts sized from each input (--slurm), runs.csv (--gather).
    Batch(batch::Args),
    /// Analyse trajectories: MSD and gamma, turn symmetry, statistics, plots.
    Analyze(analyze::Args),
    /// Compare groups of trajectories (A... --vs B..., or --runs CSV --by COLUMN): statistics, tests, overlaid plots.
    Compare(compare::Args),
    /// Look at a reconstruction's frames in the browser and correct them (DIR/corrections.csv), re-run it.
    Review(review::Args),
    /// Write DIR/report.html for a reconstruction folder: the mosaic, the analysis, the frames to look at.
    Report(report::Args),
    /// Describe recordings: frames, rate, channels, calibration, gaps, and what a cut-off file still holds.
    Inspect(inspect::Args),
    /// Write a clean, whole recording from what a cut or damaged one still holds.
    Recover(recover::Args),
    /// Run the real-time tracker again on a recording (its frames, encoders and clock): DIR/log.csv, DIR/replay.json.
    Replay(replay::Args),
    /// The real-time loop on the robot (or, with --hil, with the firmware in simavr), recorded.
    Robot(robot::Args),
    /// One page over several robots (--robot URL#token-file=FILE ...): each one's status and live image, its buttons relayed.
    Station(station::Args),
    /// Move the robot on command, recorded: the calibration routines, or by hand (keyboard, script, the page).
    Drive(drive::Args),
    /// Measure the robot: wheel radius and separation, UMBmark, metres per pixel, camera offset.
    Calibrate(calibrate::Args),
    /// Render frames of a simulated scenario, the robot driven open loop, with ground truth.
    SimFrames(sim_frames::Args),
    /// Print the shell's completions of every subcommand and flag (e.g. `walkertrack completions bash > ~/.local/share/bash-completion/completions/walkertrack`).
    Completions {
        /// The shell: bash, zsh, fish, elvish or powershell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// List the scenario presets, or print one as TOML (a template for --config files).
    Scenarios {
        /// Print this preset's every key as TOML.
        #[arg(long, value_name = "NAME")]
        show: Option<String>,
    },
}

/// Where a user's scenario overrides come from.
#[derive(Debug, Clone)]
pub struct ScenarioChoice {
    pub name: String,
    pub config: Option<PathBuf>,
    pub seed: Option<u64>,
}

impl ScenarioChoice {
    /// The preset with the file's overrides and the seed, validated.
    pub fn load(&self) -> anyhow::Result<sim::Scenario> {
        let base = sim::Scenario::named(&self.name)?;
        let mut scenario = match &self.config {
            Some(path) => sim::Scenario::load_overrides(base, path, &["tracker"])?,
            None => base,
        };
        if let Some(seed) = self.seed {
            scenario.seed = seed;
        }
        scenario.validate()?;
        Ok(scenario)
    }

    /// As `load`, with `--duration` (if given) in place of the scenario's;
    /// a day at most unless `allow_long`, refused naming the flag or the
    /// file, line and key that set it.
    pub fn load_with_duration(
        &self,
        duration: Option<f64>,
        allow_long: bool,
    ) -> anyhow::Result<sim::Scenario> {
        let mut scenario = self.load()?;
        let place = match (duration, &self.config) {
            (Some(d), _) => {
                limits::flag(
                    "duration",
                    config::limits::within(d, 1e-3, f64::MAX, "simulated seconds, more than none"),
                )?;
                scenario.duration_s = d;
                scenario.validate()?;
                "--duration".to_string()
            }
            (None, Some(path)) => limits::config_place(path, "duration_s"),
            (None, None) => format!("scenario {}: duration_s", self.name),
        };
        limits::duration(scenario.duration_s, allow_long, &place)?;
        Ok(scenario)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::SimFrames(args) => sim_frames::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Lcd(args) => lcd::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Recover(args) => recover::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Robot(args) => robot::run(&args),
        Command::Station(args) => station::run(&args),
        Command::Drive(args) => drive::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Analyze(args) => analyze::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Reconstruct(args) => reconstruct::run(&args),
        Command::Batch(args) => batch::run_command(&args),
        Command::Review(args) => review::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Scenarios { show } => scenarios(show.as_deref()),
        Command::Completions { shell } => completions(shell),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("walkertrack: error: {}", output::error_message(&e));
            ExitCode::FAILURE
        }
    }
}

fn completions(shell: clap_complete::Shell) -> anyhow::Result<()> {
    let mut text = vec![];
    clap_complete::generate(shell, &mut Cli::command(), "walkertrack", &mut text);
    output::print_stdout(&String::from_utf8_lossy(&text))
}

fn scenarios(show: Option<&str>) -> anyhow::Result<()> {
    let text = match show {
        Some(name) => sim::Scenario::preset(name)?.to_toml(),
        None => {
            let mut text = String::new();
            for name in sim::PRESETS {
                let s = sim::Scenario::preset(name)?;
                text += &format!(
                    "{name:<12} {:>6.0} s  walker: {}\n",
                    s.duration_s,
                    s.walker.model_name()
                );
            }
            text
        }
    };
    output::print_stdout(&text)
}
