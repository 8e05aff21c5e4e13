//! What the walkertrack channels carry, and the metadata that makes a
//! recording processable alone.
//!
//! These structs are the file format: they are written as JSON (MCAP
//! `json` message encoding, with a JSON Schema per channel, so Foxglove plots
//! any field) and are kept apart from the in-memory types of the tracker and
//! the simulator, which may change without breaking old recordings. JSON
//! numbers are written in their shortest round-tripping form, so every value
//! reads back exactly as it was written.

use geometry::{CameraModel, Pose2, Vec2};
use robot::{CameraMount, DiffDrive, EncoderCounts, EncoderReading, WheelSpeeds};
use serde::{Deserialize, Serialize};
use tracker::{Mode, StepRecord, Zone};

/// Version of the layout of channels and messages described in
/// `docs/recording.md`; readers refuse files of a newer major version.
pub const FORMAT_VERSION: u32 = 1;

/// A planar pose, metres and radians.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl From<Pose2> for PoseRecord {
    fn from(p: Pose2) -> Self {
        Self {
            x: p.x,
            y: p.y,
            theta: p.theta,
        }
    }
}

impl From<PoseRecord> for Pose2 {
    fn from(p: PoseRecord) -> Self {
        Pose2::new(p.x, p.y, p.theta)
    }
}

/// `/camera/frame_info`: the timing of one frame; its pixels are the
/// `/camera/image` message with the same sequence number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    /// The source's sequence number; a gap means the source dropped frames.
    pub frame: u64,
    /// Exposure start, seconds on the run's clock.
    pub capture_time_s: f64,
    pub exposure_s: f64,
    /// When the frame reached the loop, seconds.
    pub available_time_s: f64,
    pub width_px: u32,
    pub height_px: u32,
}

/// `/robot/encoders`: the two wheel counters as latched, raw (they wrap at
/// the calibration's `counter_bits`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EncoderRecord {
    pub time_s: f64,
    pub right: u32,
    pub left: u32,
}

impl From<EncoderReading> for EncoderRecord {
    fn from(r: EncoderReading) -> Self {
        Self {
            time_s: r.time_s,
            right: r.counts.right,
            left: r.counts.left,
        }
    }
}

impl From<EncoderRecord> for EncoderReading {
    fn from(r: EncoderRecord) -> Self {
        EncoderReading {
            time_s: r.time_s,
            counts: EncoderCounts {
                right: r.right,
                left: r.left,
            },
        }
    }
}

/// `/robot/command`: wheel speeds sent to the drive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandRecord {
    /// When the command was sent, seconds.
    pub time_s: f64,
    pub right_m_s: f64,
    pub left_m_s: f64,
}

impl CommandRecord {
    pub fn new(time_s: f64, speeds: WheelSpeeds) -> Self {
        Self {
            time_s,
            right_m_s: speeds.right_m_s,
            left_m_s: speeds.left_m_s,
        }
    }

    pub fn speeds(&self) -> WheelSpeeds {
        WheelSpeeds {
            right_m_s: self.right_m_s,
            left_m_s: self.left_m_s,
        }
    }
}

/// The tracker's region of interest, pixel bounds (`u1`, `v1` exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RoiRecord {
    pub u0: u32,
    pub v0: u32,
    pub u1: u32,
    pub v1: u32,
}

/// Where the real-time detector found the walker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectionRecord {
    pub u_px: f64,
    pub v_px: f64,
    pub area_px: f64,
    pub length_px: f64,
    pub orientation_rad: f64,
    pub confidence: f64,
}

/// `/tracker/state`: everything the tracker decided for one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackerState {
    pub frame: u64,
    /// Mid-exposure time of the frame, seconds.
    pub frame_time_s: f64,
    /// Time of the decision, seconds.
    pub now_s: f64,
    pub mode: Mode,
    pub roi: Option<RoiRecord>,
    pub detection: Option<DetectionRecord>,
    /// The walker on the ground (odometry frame) by the real-time detection, metres.
    pub walker_ground: Option<[f64; 2]>,
    pub zone: Option<Zone>,
    pub driving: bool,
    /// The robot's pose by odometry at `now_s`.
    pub odometry: PoseRecord,
    pub command: CommandRecord,
}

impl From<&StepRecord> for TrackerState {
    fn from(r: &StepRecord) -> Self {
        Self {
            frame: r.frame,
            frame_time_s: r.frame_time_s,
            now_s: r.now_s,
            mode: r.mode,
            roi: r.roi.map(|roi| RoiRecord {
                u0: roi.u0,
                v0: roi.v0,
                u1: roi.u1,
                v1: roi.v1,
            }),
            detection: r.detection.map(|d| DetectionRecord {
                u_px: d.position_px.x,
                v_px: d.position_px.y,
                area_px: d.area_px,
                length_px: d.length_px,
                orientation_rad: d.orientation_rad,
                confidence: d.confidence,
            }),
            walker_ground: r.walker_ground.map(|p| [p.x, p.y]),
            zone: r.zone,
            driving: r.driving,
            odometry: r.odometry.into(),
            command: CommandRecord::new(r.now_s, r.command),
        }
    }
}

/// `/truth`: the simulator's ground truth at a frame's mid-exposure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthRecord {
    pub frame: u64,
    pub time_s: f64,
    /// The walker's reference point and heading in the arena.
    pub walker: PoseRecord,
    pub walker_moving: bool,
    pub robot: PoseRecord,
    pub camera: PoseRecord,
    /// Where the walker's reference point is in the image, pixels.
    pub walker_u_px: f64,
    pub walker_v_px: f64,
}

impl TruthRecord {
    pub fn walker_px(&self) -> Vec2 {
        Vec2::new(self.walker_u_px, self.walker_v_px)
    }
}

/// The instrument's nominal calibration: what offline processing needs to
/// turn pixels and ticks into metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub width_px: u32,
    pub height_px: u32,
    /// Ground distance covered by one pixel, metres.
    pub m_per_px: f64,
    pub principal_u_px: f64,
    pub principal_v_px: f64,
    /// Distance w from the axle midpoint forward to the camera point, metres.
    pub camera_offset_m: f64,
    pub camera_yaw_rad: f64,
    pub wheel_radius_m: f64,
    pub wheel_separation_m: f64,
    pub ticks_per_rev: u32,
    /// Width of the wrapping encoder counters, bits.
    pub counter_bits: u32,
    /// Nominal frame rate, frames per second.
    pub fps: f64,
}

impl Calibration {
    pub fn new(
        camera: CameraModel,
        mount: CameraMount,
        drive: DiffDrive,
        counter_bits: u32,
        fps: f64,
    ) -> Self {
        Self {
            width_px: camera.width_px,
            height_px: camera.height_px,
            m_per_px: camera.m_per_px,
            principal_u_px: camera.principal_u_px,
            principal_v_px: camera.principal_v_px,
            camera_offset_m: mount.offset_m,
            camera_yaw_rad: mount.yaw_rad,
            wheel_radius_m: drive.wheel_radius_m,
            wheel_separation_m: drive.wheel_separation_m,
            ticks_per_rev: drive.ticks_per_rev,
            counter_bits,
            fps,
        }
    }

    pub fn camera(&self) -> CameraModel {
        CameraModel {
            width_px: self.width_px,
            height_px: self.height_px,
            m_per_px: self.m_per_px,
            principal_u_px: self.principal_u_px,
            principal_v_px: self.principal_v_px,
        }
    }

    pub fn mount(&self) -> CameraMount {
        CameraMount {
            offset_m: self.camera_offset_m,
            yaw_rad: self.camera_yaw_rad,
        }
    }

    pub fn drive(&self) -> DiffDrive {
        DiffDrive {
            wheel_radius_m: self.wheel_radius_m,
            wheel_separation_m: self.wheel_separation_m,
            ticks_per_rev: self.ticks_per_rev,
        }
    }
}

/// Everything written once, at the start, in the MCAP metadata record named
/// [`crate::METADATA_NAME`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetadata {
    pub format_version: u32,
    /// `walkertrack` version that wrote the file.
    pub software_version: String,
    /// `simulator`, `robot` or another source's name.
    pub source: String,
    pub seed: Option<u64>,
    pub calibration: Calibration,
    /// The scenario, as TOML (the simulator's full scenario; empty for a robot).
    pub scenario_toml: String,
    /// The tracker's parameters, as JSON.
    pub tracker_config_json: String,
    /// The robot's starting pose in the arena, if known.
    pub start_pose: Option<PoseRecord>,
}

/// `/events`: something that happened to the run (armed, stopped and why,
/// a fault), so a recording tells its own story.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventRecord {
    pub time_s: f64,
    /// A short machine-readable name: `armed`, `stop`, `camera_failure`, ...
    pub kind: String,
    pub message: String,
}
