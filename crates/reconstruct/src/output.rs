//! The reconstruction's files: `trajectory.csv`, `trajectory.json` (yupi's
//! JSON), `trajectory.npz` (numpy's), `camera.csv` and
//! `reconstruction.json`; on request `trajectory_yupi.csv` (yupi's CSV) and
//! the walker under each camera source (`trajectory_ro.csv`,
//! `trajectory_mvo.csv`, `trajectory_fused.csv`).
//!
//! The walker's files have one row (point, element) per frame, on the
//! frame grid as TRex and idtracker.ai users expect: a missing or absent
//! frame keeps its row with no position (empty `x`, `y` in the CSV, `null`
//! in yupi's JSON, `nan` in yupi's CSV, NaN in the `.npz`), its flag saying
//! which; positions are never filled in. `reconstruction.json` lists the
//! missing frames too.

use std::path::Path;

use crate::pipeline::{chosen_camera, walker_on_ground, CameraSource, Reconstruction, WalkerFlag};
use crate::reason::Reason;
use crate::ReconstructError;

/// The walker's trajectory file of a reconstruction folder, one row a frame.
pub const TRAJECTORY_CSV: &str = "trajectory.csv";
/// The walker's trajectory in yupi's JSON form.
pub const TRAJECTORY_JSON: &str = "trajectory.json";
/// The walker's trajectory as numpy arrays (`numpy.load`).
pub const TRAJECTORY_NPZ: &str = "trajectory.npz";
/// The walker's trajectory in yupi's CSV form (written on request).
pub const TRAJECTORY_YUPI_CSV: &str = "trajectory_yupi.csv";
/// The walker's poses as Foxglove MCAP, `/walker/ground` (on request).
pub const WALKER_MCAP: &str = "walker.mcap";
/// The walker's poses as ROS 2 MCAP (`geometry_msgs/msg/PoseStamped`, CDR;
/// on request).
pub const WALKER_ROS2_MCAP: &str = "walker_ros2.mcap";
/// The camera's poses by frame (RO, MVO, fused), read back by `restore`.
pub const CAMERA_CSV: &str = "camera.csv";
/// The reconstruction's figures ([`crate::Summary`]).
pub const SUMMARY_JSON: &str = "reconstruction.json";

fn flag_name(flag: WalkerFlag) -> &'static str {
    match flag {
        WalkerFlag::Detected => "detected",
        WalkerFlag::Doubtful => "doubtful",
        WalkerFlag::Corrected => "corrected",
        WalkerFlag::Missing => "missing",
        WalkerFlag::Absent => "absent",
    }
}

/// Under a temporary name, renamed into place, never through a link
/// (`recording::files`); the output folder was checked before the run, so
/// a file of the same name is walkertrack's and is replaced.
fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), ReconstructError> {
    write_bytes(dir, name, text.as_bytes())
}

fn write_bytes(dir: &Path, name: &str, bytes: &[u8]) -> Result<(), ReconstructError> {
    Ok(recording::files::write_atomic(&dir.join(name), bytes, true)?)
}

/// One row per frame: `t,x,y` (s, m; `x`, `y` empty where the walker has
/// no position), then the frame index, the flag, the detection's
/// confidence, the heading (rad, empty if unknown), the walker's pixel (empty
/// where none), the
/// fused camera step's source, the body's axis in the image (rad, empty if
/// unknown), whether the pixel was refined (1) or not (0), and why the frame
/// is doubtful (empty if it is not). The reason is last and quoted when it
/// holds a comma (`trajectory::CsvWriter`), so a reader that splits on
/// commas still finds every other column where the header says; the axis
/// and the refinement let a re-run rebuild the run from its files
/// (`restore`).
pub fn trajectory_csv(reconstruction: &Reconstruction) -> Result<String, ReconstructError> {
    let mut writer = trajectory::CsvWriter::new([
        "frame",
        "flag",
        "confidence",
        "heading_rad",
        "u_px",
        "v_px",
        "camera_step",
        "axis_px_rad",
        "refined",
        "reason",
    ])?;
    for r in &reconstruction.frames {
        // A frame has a position and a pixel together, or neither.
        let placed = r.measured.walker_m.zip(r.measured.walker_px);
        let source = serde_json::to_value(r.measured.camera_fused.source)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let heading = r
            .measured
            .heading_rad
            .map(|h| format!("{h:.4}"))
            .unwrap_or_default();
        let axis = r
            .measured
            .axis_px_rad
            .map(|a| format!("{a:.4}"))
            .unwrap_or_default();
        let (u, v) = placed.map_or_else(Default::default, |(_, px)| {
            (format!("{:.3}", px.x), format!("{:.3}", px.y))
        });
        writer.frame(
            r.time_s,
            placed.map(|(p, _)| [p.x, p.y]),
            [
                &r.frame.to_string(),
                flag_name(r.judged.flag),
                &format!("{:.3}", r.judged.confidence),
                &heading,
                &u,
                &v,
                &source,
                &axis,
                if r.measured.refined { "1" } else { "0" },
                r.judged.reason.as_ref().map_or("", Reason::text),
            ],
        )?;
    }
    Ok(writer.finish()?)
}

/// The walker frame by frame, as `trajectory`'s writers of other tools'
/// formats take it: every frame, its position where it has one (and a
/// pixel), its flag and confidence.
pub fn frame_track(reconstruction: &Reconstruction, id: &str) -> trajectory::FrameTrack {
    trajectory::FrameTrack {
        id: id.to_string(),
        frames: reconstruction
            .frames
            .iter()
            .map(|r| trajectory::FrameSample {
                frame: r.frame,
                t_s: r.time_s,
                xy_m: r
                    .measured
                    .walker_m
                    .filter(|_| r.measured.walker_px.is_some())
                    .map(|p| [p.x, p.y]),
                flag: flag_name(r.judged.flag),
                confidence: r.judged.confidence,
            })
            .collect(),
    }
}

/// yupi's JSON (`yupi.core.JSONSerializer`): `axes` (`null` where the
/// walker has no position), `id`, `diff_est`, `dt` and `t_0` where the
/// frames are uniformly spaced (else `t`), `extra` with each frame's flag,
/// confidence and index.
pub fn trajectory_json(reconstruction: &Reconstruction, id: &str) -> Result<String, ReconstructError> {
    Ok(frame_track(reconstruction, id).yupi_json()?)
}

/// Every frame: time, index, the three camera trajectories (relative to the
/// first frame's camera; RO's fields empty before its first encoder
/// reading), whether MVO held, the fused step's source and σ (empty where
/// the step has none).
pub fn camera_csv(reconstruction: &Reconstruction) -> Result<String, ReconstructError> {
    let mut table = trajectory::TableWriter::new([
        "t",
        "frame",
        "ro_x",
        "ro_y",
        "ro_theta",
        "mvo_x",
        "mvo_y",
        "mvo_theta",
        "mvo_ok",
        "mvo_inliers",
        "fused_x",
        "fused_y",
        "fused_theta",
        "fused_step",
        "fused_step_sigma_m",
    ])?;
    let pose = |p: geometry::Pose2| [p.x, p.y, p.theta].map(|v| format!("{v:.7}"));
    for r in &reconstruction.frames {
        let ro = r.measured.camera_ro.map(pose).unwrap_or_default();
        let (mvo, fused) = (pose(r.measured.camera_mvo), pose(r.measured.camera_fused.pose));
        let source = serde_json::to_value(r.measured.camera_fused.source)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let sigma_m = r.measured.camera_fused.step_sigma_m;
        let sigma = if sigma_m.is_finite() {
            format!("{sigma_m:.3e}")
        } else {
            String::new()
        };
        table.row([
            &format!("{:.6}", r.time_s),
            &r.frame.to_string(),
            &ro[0],
            &ro[1],
            &ro[2],
            &mvo[0],
            &mvo[1],
            &mvo[2],
            if r.measured.mvo_ok { "1" } else { "0" },
            &r.measured.mvo_quality.inliers.to_string(),
            &fused[0],
            &fused[1],
            &fused[2],
            &source,
            &sigma,
        ])?;
    }
    Ok(table.finish()?)
}

/// Writes the five files into `dir` (which must exist): `trajectory.csv`,
/// `trajectory.json`, `trajectory.npz`, `camera.csv`, `reconstruction.json`.
pub fn write_all(reconstruction: &Reconstruction, dir: &Path, id: &str) -> Result<(), ReconstructError> {
    write_file(dir, TRAJECTORY_CSV, &trajectory_csv(reconstruction)?)?;
    let track = frame_track(reconstruction, id);
    write_file(dir, TRAJECTORY_JSON, &track.yupi_json()?)?;
    write_bytes(dir, TRAJECTORY_NPZ, &track.npz()?)?;
    write_file(dir, CAMERA_CSV, &camera_csv(reconstruction)?)?;
    let summary = serde_json::to_string_pretty(&reconstruction.summary).unwrap_or_default();
    write_file(dir, SUMMARY_JSON, &format!("{summary}\n"))
}

/// The walker's trajectory under one camera source, written by
/// [`write_by_source`] (`reconstruct --camera all`): `trajectory_ro.csv`,
/// `trajectory_mvo.csv`, `trajectory_fused.csv`.
pub fn source_trajectory_file(source: CameraSource) -> String {
    format!("trajectory_{}.csv", source.name())
}

/// The walker on the ground with `source`'s camera trajectory, per frame,
/// on the frames the reconstruction placed it on (`None` elsewhere): what
/// the reconstruction gives with `camera = source` (the same composition,
/// RO falling back to the fused pose before its first encoder reading).
pub fn walker_by_source(
    reconstruction: &Reconstruction,
    source: CameraSource,
) -> Vec<Option<geometry::Vec2>> {
    let frames = &reconstruction.frames;
    let poses: Vec<geometry::Pose2> = frames.iter().map(|r| chosen_camera(r, source)).collect();
    let pixels: Vec<Option<geometry::Vec2>> = frames
        .iter()
        .map(|r| r.measured.walker_px.filter(|_| r.measured.walker_m.is_some()))
        .collect();
    walker_on_ground(&reconstruction.camera_model, &poses, &pixels)
}

/// One row per frame of the walker placed with `source`: `t,x,y` (empty
/// where it has no position), `frame`, `flag`, `confidence`, as the first
/// columns of `trajectory.csv` (what `analyze` and `compare` read).
pub fn source_trajectory_csv(
    reconstruction: &Reconstruction,
    source: CameraSource,
) -> Result<String, ReconstructError> {
    let mut writer = trajectory::CsvWriter::new(["frame", "flag", "confidence"])?;
    for (r, p) in reconstruction
        .frames
        .iter()
        .zip(walker_by_source(reconstruction, source))
    {
        writer.frame(
            r.time_s,
            p.map(|p| [p.x, p.y]),
            [
                &r.frame.to_string(),
                flag_name(r.judged.flag),
                &format!("{:.3}", r.judged.confidence),
            ],
        )?;
    }
    Ok(writer.finish()?)
}

/// Writes the walker under each camera source into `dir`, each its own
/// file ([`source_trajectory_file`]), so that `walkertrack compare` can set
/// RO against MVO as the paper does (its Figs. of the ant and the isopod);
/// returns their errors against the truth where the recording has it (for
/// `Summary::walker_by_camera`).
pub fn write_by_source(
    reconstruction: &Reconstruction,
    dir: &Path,
) -> Result<Option<crate::metrics::WalkerBySource>, ReconstructError> {
    let truth: Vec<Option<geometry::Vec2>> = reconstruction.frames.iter().map(|r| r.truth.walker_m).collect();
    let mut errors = vec![];
    for source in [CameraSource::Ro, CameraSource::Mvo, CameraSource::Fused] {
        write_file(
            dir,
            &source_trajectory_file(source),
            &source_trajectory_csv(reconstruction, source)?,
        )?;
        errors.push(crate::metrics::position_errors(
            &walker_by_source(reconstruction, source),
            &truth,
        ));
    }
    Ok(match errors[..] {
        [Some(ro), Some(mvo), Some(fused)] => Some(crate::metrics::WalkerBySource { ro, mvo, fused }),
        _ => None,
    })
}

/// Writes `trajectory_yupi.csv` into `dir`: yupi's CSV (`CSVSerializer`),
/// with each frame's flag, confidence and index as its extra columns.
pub fn write_yupi_csv(reconstruction: &Reconstruction, dir: &Path, id: &str) -> Result<(), ReconstructError> {
    write_file(
        dir,
        TRAJECTORY_YUPI_CSV,
        &frame_track(reconstruction, id).yupi_csv()?,
    )
}

/// Writes the walker's poses into `dir` as MCAP (`walker.mcap` for
/// Foxglove, `walker_ros2.mcap` for ROS 2; `recording::export`), one per
/// frame with a position, each at `start_ns` (the wall-clock time of the
/// first frame's image) plus its time, so they play beside the recording.
pub fn write_walker_mcap(
    reconstruction: &Reconstruction,
    dir: &Path,
    start_ns: u64,
    flavour: recording::export::Flavour,
) -> Result<(), ReconstructError> {
    let poses: Vec<_> = reconstruction
        .frames
        .iter()
        .filter_map(|r| {
            let p = r.measured.walker_m?;
            Some(recording::export::WalkerPose {
                t_s: r.time_s,
                x_m: p.x,
                y_m: p.y,
                heading_rad: r.measured.heading_rad.unwrap_or(0.0),
            })
        })
        .collect();
    let name = match flavour {
        recording::export::Flavour::Foxglove => WALKER_MCAP,
        recording::export::Flavour::Ros2 => WALKER_ROS2_MCAP,
    };
    Ok(recording::export::write_walker_mcap(
        &dir.join(name),
        &poses,
        start_ns,
        flavour,
        true,
    )?)
}
