//! `walkertrack calibrate drives --config robot.toml -o NEW.toml`: the
//! wheels and the latency from `walkertrack drive`'s recordings
//! (`experiment::drive_calibration::read_drive`), written into a new
//! robot.toml (`calibration::rewrite::set_key`: the old file kept, its
//! comments and other keys copied; an existing file replaced only with
//! `--overwrite`, the old robot.toml never).
//!
//! - `--straight REC --distance M`: the wheel radius from a straight
//!   drive's ticks and the distance measured on the floor (tape);
//! - `--spin REC --turns N`: the wheel separation from a spin's ticks and
//!   the turns counted on the floor, with the new radius (else robot.toml's);
//! - `--latency REC...`: `[tracker] latency_s`, the median over every step
//!   of the time from command to image motion.
//!
//! The new file is read back as a robot.toml (`RobotConfig::parse`) before
//! it is written, so what is written is what `robot` and `drive` accept.

use std::path::{Path, PathBuf};

use anyhow::Context;
use calibration::rewrite::set_key;
use calibration::wheels::{wheel_radius, wheel_separation, LengthEstimate, WheelTicks};
use calibration::RobotConfig;
use experiment::drive::Routine;
use experiment::drive_calibration::{median, read_drive, DriveRecord};
use serde::Serialize;

#[derive(clap::Args)]
pub struct Args {
    /// The robot.toml the drives were driven with (kept as it is).
    #[arg(long, value_name = "FILE")]
    config: PathBuf,
    /// The new robot.toml to write.
    #[arg(long, short = 'o', value_name = "FILE")]
    out: PathBuf,
    /// Replace FILE if it exists (never the --config file).
    #[arg(long)]
    overwrite: bool,
    /// A `drive straight` recording (its folder or its recording.mcap).
    #[arg(long, value_name = "REC", requires = "distance")]
    straight: Option<PathBuf>,
    /// The straight drive's length measured on the floor, metres.
    #[arg(long, value_name = "M", requires = "straight")]
    distance: Option<f64>,
    /// Standard deviation of --distance, metres.
    #[arg(long, value_name = "M", default_value_t = 0.002)]
    distance_sigma: f64,
    /// A `drive spin` recording (its folder or its recording.mcap).
    #[arg(long, value_name = "REC", requires = "turns")]
    spin: Option<PathBuf>,
    /// The turns the spin truly made, counted on the floor (counter-clockwise positive).
    #[arg(long, value_name = "N", requires = "spin", allow_hyphen_values = true)]
    turns: Option<f64>,
    /// Standard deviation of --turns (1/360: one degree).
    #[arg(long, value_name = "N", default_value_t = 1.0 / 360.0)]
    turns_sigma: f64,
    /// `drive latency` recordings (folders or recording.mcap files).
    #[arg(long, value_name = "REC", num_args = 1..)]
    latency: Vec<PathBuf>,
    /// --json (what was found), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

/// What was found, and where it goes.
#[derive(Debug, Serialize)]
struct Found {
    /// The new robot.toml.
    written: PathBuf,
    wheel_radius_m: Option<Value>,
    wheel_separation_m: Option<Value>,
    latency_s: Option<Value>,
}

/// A calibrated value, its uncertainty and what it replaces.
#[derive(Debug, Serialize)]
struct Value {
    value: f64,
    sigma: f64,
    was: f64,
}

/// A recording argument: a drive's folder holds `recording.mcap`.
fn recording_of(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(experiment::RECORDING_FILE)
    } else {
        path.to_path_buf()
    }
}

/// The drive at `path`, which must be `what` (`Err` naming the file).
fn read(
    path: &Path,
    flag: &str,
    is: fn(&Routine) -> bool,
    config: &RobotConfig,
) -> anyhow::Result<DriveRecord> {
    let file = recording_of(path);
    let record = read_drive(&file).with_context(|| format!("--{flag} {}", path.display()))?;
    anyhow::ensure!(
        is(&record.routine),
        "--{flag} {}: this recording drove {:?}, not a {flag} drive",
        path.display(),
        record.routine
    );
    anyhow::ensure!(
        record.ticks_per_rev == config.drive.ticks_per_rev,
        "--{flag} {}: driven with {} ticks per revolution, but {} says {}",
        path.display(),
        record.ticks_per_rev,
        config.path.display(),
        config.drive.ticks_per_rev
    );
    Ok(record)
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let config = RobotConfig::load(&args.config)?;
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    anyhow::ensure!(
        !same(&args.out, &args.config),
        "--out {} is the --config file: the calibration goes into a new file, the old one is kept",
        args.out.display()
    );
    anyhow::ensure!(
        args.straight.is_some() || args.spin.is_some() || !args.latency.is_empty(),
        "nothing to calibrate: give --straight REC --distance M, --spin REC --turns N or --latency REC"
    );
    if args.out.exists() && !args.overwrite {
        anyhow::bail!(
            "{} exists: give --overwrite to replace it, or another --out",
            args.out.display()
        );
    }
    let mut text =
        std::fs::read_to_string(&args.config).with_context(|| args.config.display().to_string())?;
    let mut found = Found {
        written: args.out.clone(),
        wheel_radius_m: None,
        wheel_separation_m: None,
        latency_s: None,
    };
    let mut radius = LengthEstimate {
        value_m: config.drive.wheel_radius_m,
        relative_sigma: 0.0,
    };
    if let (Some(path), Some(distance)) = (&args.straight, args.distance) {
        let record = read(
            path,
            "straight",
            |r| matches!(r, Routine::Straight { .. }),
            &config,
        )?;
        // A backwards run counts its ticks backwards.
        let sign = match record.routine {
            Routine::Straight { distance_m } if distance_m < 0.0 => -1,
            _ => 1,
        };
        let ticks = WheelTicks {
            right: sign * record.ticks_right,
            left: sign * record.ticks_left,
        };
        radius = wheel_radius(distance, args.distance_sigma, ticks, record.ticks_per_rev)
            .with_context(|| format!("--straight {}", path.display()))?;
        let note = format!("calibrate drives: {} over {distance} m", path.display());
        text = set_key(
            &text,
            "calibration",
            "wheel_radius_m",
            round(radius.value_m, 6),
            &note,
        );
        found.wheel_radius_m = Some(Value {
            value: radius.value_m,
            sigma: radius.sigma_m(),
            was: config.drive.wheel_radius_m,
        });
    }
    if let (Some(path), Some(turns)) = (&args.spin, args.turns) {
        let record = read(path, "spin", |r| matches!(r, Routine::Spin { .. }), &config)?;
        let ticks = WheelTicks {
            right: record.ticks_right,
            left: record.ticks_left,
        };
        let b = wheel_separation(radius, turns, args.turns_sigma, ticks, record.ticks_per_rev)
            .with_context(|| format!("--spin {}", path.display()))?;
        let note = format!("calibrate drives: {} over {turns} turns", path.display());
        text = set_key(
            &text,
            "calibration",
            "wheel_separation_m",
            round(b.value_m, 5),
            &note,
        );
        found.wheel_separation_m = Some(Value {
            value: b.value_m,
            sigma: b.sigma_m(),
            was: config.drive.wheel_separation_m,
        });
    }
    if !args.latency.is_empty() {
        let mut steps = vec![];
        for path in &args.latency {
            let record = read(path, "latency", |r| matches!(r, Routine::Latency { .. }), &config)?;
            steps.extend(record.step_latencies_s);
        }
        let m = median(&steps).context("--latency: no steps in the recordings")?;
        let spread = median(&steps.iter().map(|s| (s - m).abs()).collect::<Vec<_>>()).unwrap_or(0.0);
        let note = format!("calibrate drives: the median of {} latency steps", steps.len());
        text = set_key(&text, "tracker", "latency_s", round(m, 4), &note);
        found.latency_s = Some(Value {
            value: m,
            sigma: 1.4826 * spread,
            was: config.tracker.latency_s,
        });
    }
    // What is written must be a robot.toml the commands accept.
    RobotConfig::parse(&text, &args.out)
        .with_context(|| format!("the new robot.toml for {} is refused", args.out.display()))?;
    experiment::output::write_file(&args.out, text.as_bytes(), args.overwrite)?;
    for (name, value) in [
        ("wheel radius", &found.wheel_radius_m),
        ("wheel separation", &found.wheel_separation_m),
        ("latency", &found.latency_s),
    ] {
        if let Some(v) = value {
            args.summary
                .say(&format!("{name} {:.6} ± {:.6} (was {})", v.value, v.sigma, v.was));
        }
    }
    args.summary.say(&format!(
        "written {} ({} kept as it was)",
        args.out.display(),
        args.config.display()
    ));
    args.summary.json(&found)
}

/// `value` to `digits` decimals, as robot.toml keeps it.
fn round(value: f64, digits: i32) -> f64 {
    let scale = 10f64.powi(digits);
    (value * scale).round() / scale
}
