//! `walkertrack calibrate <what>`: the robot's calibrations from
//! measurements (docs/hardware.md, calibration). Each prints the value with
//! its uncertainty and the `robot.toml` line to paste.
//!
//! * `radius`: wheel radius from a straight drive of measured length.
//! * `separation`: wheel separation from turns in place.
//! * `umbmark`: the UMBmark square test's corrections.
//! * `scale`: metres per pixel from a checkerboard image or a ruler.
//! * `offset`: the camera offset w and yaw from a folder of frames taken
//!   while turning in place, with the heading of each.
//! * `drives`: the wheel radius, separation and latency from `walkertrack
//!   drive`'s recordings, written into a new robot.toml
//!   (`crate::calibrate_drives`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use calibration::checkerboard::{find_checkerboard, ruler_scale, CheckerboardParams};
use calibration::offset::offset_from_frames;
use calibration::umbmark::{umbmark, UmbmarkParams};
use calibration::wheels::{wheel_radius, wheel_separation, LengthEstimate, WheelTicks};
use footage::{FootageSource, SourceOptions};
use geometry::{CameraModel, Vec2};
use hal::{Frame, FrameSource};
use vision::VisualOdometryParams;

use crate::output::Summary;

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(clap::Subcommand)]
enum What {
    /// From `walkertrack drive` recordings: wheel radius, separation, latency, written into a new robot.toml.
    Drives(crate::calibrate_drives::Args),
    /// Wheel radius: drive straight, measure the distance, give both wheels' ticks.
    Radius {
        /// Distance driven, metres (tape measure, start to end mark).
        #[arg(long)]
        distance: f64,
        /// Standard deviation of the distance, metres.
        #[arg(long, default_value_t = 0.002)]
        distance_sigma: f64,
        /// Right wheel's encoder ticks over the drive (signed).
        #[arg(long, allow_hyphen_values = true)]
        ticks_right: i64,
        /// Left wheel's encoder ticks over the drive (signed).
        #[arg(long, allow_hyphen_values = true)]
        ticks_left: i64,
        /// Encoder ticks per wheel revolution.
        #[arg(long, default_value_t = 360)]
        ticks_per_rev: u32,
        /// --json (the value and its uncertainty), --quiet.
        #[command(flatten)]
        summary: Summary,
    },
    /// Wheel separation: turn in place a counted number of turns.
    Separation {
        /// Wheel radius, metres (from `calibrate radius`).
        #[arg(long)]
        radius: f64,
        /// Turns made, counter-clockwise positive (e.g. 3 or -3).
        #[arg(long, allow_hyphen_values = true)]
        turns: f64,
        /// Standard deviation of the turns (1/360: one degree).
        #[arg(long, default_value_t = 1.0 / 360.0)]
        turns_sigma: f64,
        /// Right wheel's encoder ticks over the drive (signed).
        #[arg(long, allow_hyphen_values = true)]
        ticks_right: i64,
        /// Left wheel's encoder ticks over the drive (signed).
        #[arg(long, allow_hyphen_values = true)]
        ticks_left: i64,
        /// Encoder ticks per wheel revolution.
        #[arg(long, default_value_t = 360)]
        ticks_per_rev: u32,
        /// --json (the value and its uncertainty), --quiet.
        #[command(flatten)]
        summary: Summary,
    },
    /// UMBmark: return errors (measured minus odometry, start frame: x along
    /// the first leg, y to its left, metres) of square runs each way.
    Umbmark {
        /// Side of the square, metres.
        #[arg(long, default_value_t = UmbmarkParams::default().side_m)]
        side: f64,
        /// The wheel separation the odometry used, metres.
        #[arg(long)]
        separation: f64,
        /// A clockwise run's return error `X,Y`; repeat for each run.
        #[arg(long = "cw", value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
        clockwise: Vec<Vec2>,
        /// A counter-clockwise run's return error `X,Y`; repeat for each run.
        #[arg(long = "ccw", value_name = "X,Y", value_parser = parse_point, allow_hyphen_values = true)]
        counter_clockwise: Vec<Vec2>,
        /// --json (the errors and corrections), --quiet.
        #[command(flatten)]
        summary: Summary,
    },
    /// Metres per pixel from an image (PNG or JPEG, as the camera gives it):
    /// a checkerboard (`--square`), or two pixels a known distance apart
    /// (`--ruler U1,V1,U2,V2 --distance D`).
    Scale {
        /// A frame saved from the camera (not needed with --ruler).
        #[arg(long)]
        image: Option<PathBuf>,
        /// Checkerboard square side, metres.
        #[arg(long)]
        square: Option<f64>,
        /// Blur before corner detection, pixels.
        #[arg(long, default_value_t = CheckerboardParams::default().blur_sigma_px)]
        blur: f64,
        /// The board's inner corners, COLSxROWS (a board of 8 x 6 squares
        /// has 7x5): then the whole board must be in view, and a partial or
        /// covered one is refused instead of measured.
        #[arg(long, value_name = "COLSxROWS", value_parser = parse_pattern)]
        pattern: Option<(u32, u32)>,
        /// The two pixels `U1,V1,U2,V2` at the ends of a known length.
        #[arg(long, value_name = "U1,V1,U2,V2", value_parser = parse_ruler)]
        ruler: Option<(Vec2, Vec2)>,
        /// Length between the ruler points, metres.
        #[arg(long)]
        distance: Option<f64>,
        /// Standard deviation of each ruler click, pixels.
        #[arg(long, default_value_t = 0.5)]
        click_sigma: f64,
        /// --json (the scale and its uncertainty), --quiet.
        #[command(flatten)]
        summary: Summary,
    },
    /// Camera offset w and yaw: frames (a folder of images in order) taken
    /// while turning in place, and a file of the robot heading at each
    /// (one number per line, radians, from the encoders).
    Offset {
        /// The folder of frames (images in name order) taken while turning.
        #[arg(long)]
        frames: PathBuf,
        /// The robot's heading at each frame, radians, one a line.
        #[arg(long)]
        headings: PathBuf,
        /// Metres per pixel of the frames (from `calibrate scale`).
        #[arg(long)]
        m_per_px: f64,
        /// --json (the offset, the yaw and the fit), --quiet.
        #[command(flatten)]
        summary: Summary,
    },
}

/// `COLSxROWS`, inner corners, 2 to 100 each.
fn parse_pattern(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("`{text}` is not COLSxROWS (inner corners, e.g. 7x5 for a board of 8 x 6 squares)");
    let (c, r) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let n = |s: &str| s.trim().parse::<u32>().ok().filter(|n| (2..=100).contains(n));
    match (n(c), n(r)) {
        (Some(c), Some(r)) => Ok((c, r)),
        _ => Err(bad()),
    }
}

fn parse_ruler(text: &str) -> Result<(Vec2, Vec2), String> {
    let numbers: Vec<f64> = text
        .split(',')
        .map(|s| s.trim().parse::<f64>().map_err(|e| format!("{s}: {e}")))
        .collect::<Result<_, _>>()?;
    match numbers[..] {
        [u1, v1, u2, v2] => Ok((Vec2::new(u1, v1), Vec2::new(u2, v2))),
        _ => Err("expected four numbers U1,V1,U2,V2".to_string()),
    }
}

fn parse_point(text: &str) -> Result<Vec2, String> {
    let (x, y) = text.split_once(',').ok_or("expected X,Y")?;
    let number = |s: &str| s.trim().parse::<f64>().map_err(|e| format!("{s}: {e}"));
    Ok(Vec2::new(number(x)?, number(y)?))
}

/// The image at `path` (PNG or JPEG) as a grey frame, through `footage`'s
/// image reader: it reads folders, so the file is copied into a scratch
/// folder of its own first.
fn read_image(path: &Path) -> anyhow::Result<Frame> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file", path.display()))?;
    let scratch = std::env::temp_dir().join(format!("walkertrack-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&scratch)?;
    std::fs::copy(path, scratch.join(name)).with_context(|| path.display().to_string())?;
    let read = read_first_frame(&scratch);
    // Best effort: a scratch folder left in the temp dir harms nothing.
    let _ = std::fs::remove_dir_all(&scratch);
    read.with_context(|| path.display().to_string())
}

/// The first frame of the image folder `dir`.
fn read_first_frame(dir: &Path) -> anyhow::Result<Frame> {
    let options = SourceOptions {
        fps: Some(1.0),
        ..SourceOptions::default()
    };
    let mut source = FootageSource::open(dir, &options)?;
    let (width, height) = source.frame_size();
    let mut frame = Frame::new(width, height);
    if !source.read_frame(&mut frame)? {
        bail!("no image");
    }
    Ok(frame)
}

/// What a calibration found: lines for a person, the `robot.toml` lines to
/// paste (standard output, what was asked for) and the figures (`--json`).
struct Found {
    lines: Vec<String>,
    toml: String,
    figures: serde_json::Value,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let what = match &args.what {
        // Writes a robot.toml of its own, with its own summary.
        What::Drives(drives) => return crate::calibrate_drives::run(drives),
        what => what,
    };
    let (found, summary) = calibrate(what)?;
    for line in &found.lines {
        summary.say(line);
    }
    if summary.json {
        let mut figures = found.figures;
        figures["robot_toml"] = serde_json::Value::String(found.toml);
        crate::output::print_json(&figures)
    } else {
        crate::output::print_stdout(&found.toml)
    }
}

/// The calibrations that print `robot.toml` lines (all but `drives`).
fn calibrate(what: &What) -> anyhow::Result<(Found, &Summary)> {
    use serde_json::json;
    Ok(match what {
        What::Drives(_) => bail!("calibrate drives writes its robot.toml itself (calibrate_drives::run)"),
        What::Radius {
            distance,
            distance_sigma,
            ticks_right,
            ticks_left,
            ticks_per_rev,
            summary,
        } => {
            let ticks = WheelTicks {
                right: *ticks_right,
                left: *ticks_left,
            };
            let r = wheel_radius(*distance, *distance_sigma, ticks, *ticks_per_rev)?;
            let found = Found {
                lines: vec![format!("wheel radius {:.5} m ± {:.5} m", r.value_m, r.sigma_m())],
                toml: format!("[calibration]\nwheel_radius_m = {:.5}\n", r.value_m),
                figures: json!({"wheel_radius_m": r.value_m, "sigma_m": r.sigma_m()}),
            };
            (found, summary)
        }
        What::Separation {
            radius,
            turns,
            turns_sigma,
            ticks_right,
            ticks_left,
            ticks_per_rev,
            summary,
        } => {
            let radius = LengthEstimate {
                value_m: *radius,
                relative_sigma: 0.0,
            };
            let ticks = WheelTicks {
                right: *ticks_right,
                left: *ticks_left,
            };
            let b = wheel_separation(radius, *turns, *turns_sigma, ticks, *ticks_per_rev)?;
            let found = Found {
                lines: vec![format!(
                    "wheel separation {:.4} m ± {:.4} m (the radius's own uncertainty not included)",
                    b.value_m,
                    b.sigma_m()
                )],
                toml: format!("[calibration]\nwheel_separation_m = {:.4}\n", b.value_m),
                figures: json!({"wheel_separation_m": b.value_m, "sigma_m": b.sigma_m()}),
            };
            (found, summary)
        }
        What::Umbmark {
            side,
            separation,
            clockwise,
            counter_clockwise,
            summary,
        } => {
            let r = umbmark(
                &UmbmarkParams { side_m: *side },
                *separation,
                clockwise,
                counter_clockwise,
            )?;
            let found = Found {
                lines: vec![
                    format!(
                        "E_max,syst {:.3} m (scatter cw {:.3} m, ccw {:.3} m); alpha {:.3}°, beta {:.3}°",
                        r.max_systematic_error_m,
                        r.cw_spread_m,
                        r.ccw_spread_m,
                        r.alpha_rad.to_degrees(),
                        r.beta_rad.to_degrees()
                    ),
                    format!(
                        "E_d = D_R/D_L = {:.5}: scale the right wheel's radius by {:.5}, the left's by {:.5}",
                        r.diameter_ratio, r.right_correction, r.left_correction
                    ),
                    format!("E_b = {:.5}", r.wheelbase_factor),
                ],
                toml: format!(
                    "[calibration]\nwheel_separation_m = {:.4}\n",
                    r.corrected_separation_m
                ),
                figures: json!({
                    "max_systematic_error_m": r.max_systematic_error_m,
                    "cw_spread_m": r.cw_spread_m,
                    "ccw_spread_m": r.ccw_spread_m,
                    "alpha_rad": r.alpha_rad,
                    "beta_rad": r.beta_rad,
                    "diameter_ratio": r.diameter_ratio,
                    "right_correction": r.right_correction,
                    "left_correction": r.left_correction,
                    "wheelbase_factor": r.wheelbase_factor,
                    "corrected_separation_m": r.corrected_separation_m,
                }),
            };
            (found, summary)
        }
        What::Scale {
            image,
            square,
            blur,
            ruler,
            distance,
            click_sigma,
            pattern,
            summary,
        } => {
            let found = match (ruler, square) {
                (Some((a, b)), _) => {
                    let distance = distance.context("--ruler needs --distance (metres)")?;
                    let s = ruler_scale(*a, *b, distance, *click_sigma)?;
                    Found {
                        lines: vec![format!("{:.4e} m/px ± {:.1e}", s.m_per_px, s.m_per_px_sigma)],
                        toml: format!("[calibration]\nm_per_px = {:.6e}\n", s.m_per_px),
                        figures: json!({"m_per_px": s.m_per_px, "m_per_px_sigma": s.m_per_px_sigma}),
                    }
                }
                (None, Some(square_m)) => {
                    let path = image.as_deref().context("--square needs --image")?;
                    let frame = read_image(path)?;
                    let params = CheckerboardParams {
                        square_m: *square_m,
                        blur_sigma_px: *blur,
                        pattern: *pattern,
                        ..CheckerboardParams::default()
                    };
                    let fit = find_checkerboard(&frame.pixels, frame.width_px, frame.height_px, &params)
                        .with_context(|| path.display().to_string())?;
                    Found {
                        lines: vec![
                            format!(
                                "{} corners, {:.3} px per square, board turned {:.2}°, residual {:.3} px",
                                fit.corners.len(),
                                fit.px_per_square,
                                fit.rotation_rad.to_degrees(),
                                fit.rms_residual_px
                            ),
                            format!("{:.5e} m/px ± {:.1e}", fit.m_per_px, fit.m_per_px_sigma),
                        ],
                        toml: format!("[calibration]\nm_per_px = {:.6e}\n", fit.m_per_px),
                        figures: json!({
                            "m_per_px": fit.m_per_px,
                            "m_per_px_sigma": fit.m_per_px_sigma,
                            "corners": fit.corners.len(),
                            "px_per_square": fit.px_per_square,
                            "rotation_rad": fit.rotation_rad,
                            "rms_residual_px": fit.rms_residual_px,
                        }),
                    }
                }
                (None, None) => {
                    bail!("give --square with --image (a checkerboard) or --ruler with --distance")
                }
            };
            (found, summary)
        }
        What::Offset {
            frames,
            headings,
            m_per_px,
            summary,
        } => {
            let text = std::fs::read_to_string(headings).with_context(|| headings.display().to_string())?;
            let headings: Vec<f64> = text
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with('#'))
                .map(|l| {
                    l.parse::<f64>()
                        .with_context(|| format!("{}: {l}", headings.display()))
                })
                .collect::<anyhow::Result<_>>()?;
            let options = SourceOptions {
                fps: Some(1.0),
                ..SourceOptions::default()
            };
            let mut source = FootageSource::open(frames, &options)?;
            let (width, height) = source.frame_size();
            let mut images = Vec::new();
            let mut frame = Frame::new(width, height);
            while source.read_frame(&mut frame)? {
                images.push(frame.pixels.clone());
            }
            if images.len() != headings.len() {
                bail!("{} frames but {} headings", images.len(), headings.len());
            }
            let camera = CameraModel::centred(width, height, *m_per_px)?;
            let e = offset_from_frames(
                images.iter().map(Vec::as_slice).zip(headings.iter().copied()),
                &camera,
                &VisualOdometryParams::default(),
            )?;
            let found = Found {
                lines: vec![format!(
                    "w {:.4} m ± {:.4} m, yaw {:.2}°, residual {:.2} mm over {} frames",
                    e.offset_m,
                    e.offset_sigma_m,
                    e.yaw_rad.to_degrees(),
                    e.rms_residual_m * 1e3,
                    e.samples
                )],
                toml: format!(
                    "[calibration]\ncamera_offset_m = {:.4}\ncamera_yaw_rad = {:.4}\n",
                    e.offset_m, e.yaw_rad
                ),
                figures: json!({
                    "camera_offset_m": e.offset_m,
                    "offset_sigma_m": e.offset_sigma_m,
                    "camera_yaw_rad": e.yaw_rad,
                    "rms_residual_m": e.rms_residual_m,
                    "samples": e.samples,
                }),
            };
            (found, summary)
        }
    })
}
