//! What the reconstruction knows of one frame, in three parts that say where
//! each figure comes from: what the images and the wheels measured (and the
//! estimates made from them: the camera's poses, the walker's pixel and its
//! place on the ground), what the reconstruction judged of the walker (its
//! flag, why, how sure), and what the simulator's truth says where a
//! recording carries one. The pipeline builds a frame's measurement and
//! judgement once, then its later passes (refinement, the judgements of
//! size and speed, the heading, the truth) fill them in place.

use geometry::{Pose2, Vec2};
use serde::{Deserialize, Serialize};
use vision::MotionQuality;

use crate::fusion::FusedPose;
use crate::reason::Reason;

/// What the walker's position in a frame rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WalkerFlag {
    /// Found by the detector and judged plausible.
    Detected,
    /// Detected, but something about it is unusual: look at this frame.
    Doubtful,
    /// Placed by the corrections file.
    Corrected,
    /// Not found: no position (never filled in).
    Missing,
    /// Declared not visible by the corrections file.
    Absent,
}

/// Everything reconstructed for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    /// Zero-based position of the frame in the input.
    pub position: usize,
    /// The source's frame index.
    pub frame: u64,
    /// Mid-exposure time from the first frame's, seconds.
    pub time_s: f64,
    /// What the images and the wheels measured.
    pub measured: Measurement,
    /// What the reconstruction concluded about the walker.
    pub judged: Judgement,
    /// The simulator's truth, where the recording has it.
    pub truth: Truth,
}

/// What the images and the wheels measured, and what follows from them.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The walker's pixel (detected or corrected).
    pub walker_px: Option<Vec2>,
    /// The body's long axis in the image, radians (u right, v down), modulo π.
    pub axis_px_rad: Option<f64>,
    /// The walker's pixel was measured against the aligned background
    /// (`refine`), not only by the detection that found it.
    pub refined: bool,
    /// The walker's heading on the ground (same axes as `walker_m`): the
    /// body axis, turned to point the way the walker goes.
    pub heading_rad: Option<f64>,
    /// The walker on the ground: origin at its first position, axes of the
    /// first frame (x along its columns, y against its rows), metres.
    pub walker_m: Option<Vec2>,
    /// Camera poses relative to the first frame's camera: from the wheels
    /// (RO), from the images (MVO), and fused.
    pub camera_ro: Option<Pose2>,
    /// Camera pose from the images (MVO).
    pub camera_mvo: Pose2,
    /// Whether the visual registration of this frame succeeded.
    pub mvo_ok: bool,
    /// How well the visual registration is supported.
    pub mvo_quality: MotionQuality,
    /// Camera pose fused from RO and MVO, with the source of its step.
    pub camera_fused: FusedPose,
}

/// What the reconstruction concluded about the walker in the frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// Whether and how the walker's position rests on evidence.
    pub flag: WalkerFlag,
    /// Why the frame is doubtful or missing.
    pub reason: Option<Reason>,
    /// How sure the detection is, 0 to 1.
    pub confidence: f64,
}

/// The simulator's truth, where the recording carries it (each part `None`
/// where it does not).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Truth {
    /// The walker's true pixel.
    pub walker_px: Option<Vec2>,
    /// The walker on the ground, in the same frame as the reconstruction.
    pub walker_m: Option<Vec2>,
    /// The walker's true heading, and whether it was moving.
    pub heading_rad: Option<f64>,
    /// Whether the walker was moving.
    pub moving: Option<bool>,
    /// The camera's true pose, relative to its first.
    pub camera: Option<Pose2>,
}

impl Measurement {
    /// The camera's poses alone: no walker measured yet.
    pub fn camera_only(
        camera_ro: Option<Pose2>,
        camera_mvo: Pose2,
        mvo_ok: bool,
        mvo_quality: MotionQuality,
        camera_fused: FusedPose,
    ) -> Self {
        Self {
            walker_px: None,
            axis_px_rad: None,
            refined: false,
            heading_rad: None,
            walker_m: None,
            camera_ro,
            camera_mvo,
            mvo_ok,
            mvo_quality,
            camera_fused,
        }
    }
}

impl Judgement {
    /// A frame where nothing is known of the walker (yet).
    pub fn missing() -> Self {
        Self {
            flag: WalkerFlag::Missing,
            reason: None,
            confidence: 0.0,
        }
    }
}

/// Frame `k` of a run at `fps`, detected at full confidence with the camera
/// still at the origin: what the judgements' tests start from.
#[cfg(test)]
pub(crate) fn test_frame(k: usize, fps: f64) -> FrameResult {
    use crate::fusion::StepSource;
    let origin = Pose2::IDENTITY;
    FrameResult {
        position: k,
        frame: k as u64,
        time_s: k as f64 / fps,
        measured: Measurement::camera_only(
            None,
            origin,
            true,
            Default::default(),
            FusedPose {
                pose: origin,
                source: StepSource::Mvo,
                step_sigma_m: 0.0,
            },
        ),
        judged: Judgement {
            flag: WalkerFlag::Detected,
            reason: None,
            confidence: 1.0,
        },
        truth: Truth::default(),
    }
}
