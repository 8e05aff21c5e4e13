//! The offline reconstruction (paper §III.C-D): from a recording, the
//! walker's trajectory on the ground, as precise as the pixels allow.
//!
//! - `frames`: the seam to the frames (`FrameStore`: a recording, or a
//!   folder of images read where it is).
//! - `wheel_odometry`: the camera trajectory from the encoder ticks (RO).
//! - visual odometry (MVO) is `vision::VisualOdometry`, run per segment in
//!   `pipeline`.
//! - `fusion`: both combined step by step, MVO where the floor has features,
//!   RO where it has not.
//! - `detect` (the settings, in physical units), `motion` (what moves
//!   against the aligned floor) and `locate` (acquisition, following,
//!   re-seeding): the walker in every frame; `refine` and `refine_pass`: its
//!   measurement against the floor seen in neighbouring frames; `judge`:
//!   doubtful frames flagged from the whole run, never filled in, with
//!   `template` (the walker's look learned from the run); `flood`: their
//!   region growing.
//! - `corrections`: a person's corrections, which re-seed the walker.
//! - `pipeline`: the passes (parallel over segments of frames), composition
//!   on the ground with the first position as origin (`docs/reconstruction.md`).
//! - `metrics`: errors against the simulator's truth; `output`: the files;
//!   `mosaic`: the frames pasted into one image of the floor; `rerun`: a
//!   reconstruction again after new corrections, only where they reach;
//!   `restore`: a reconstruction rebuilt from its files, for `rerun`.

mod camera_track;
pub mod corrections;
pub mod detect;
mod error;
mod flood;
mod frame_result;
pub mod frames;
pub mod fusion;
mod judge;
mod lead_in;
pub mod locate;
pub mod metrics;
pub mod mosaic;
pub mod motion;
pub mod output;
pub mod pipeline;
mod reason;
pub mod reference;
pub mod refine;
mod refine_pass;
pub mod rerun;
pub mod restore;
pub mod template;
pub mod wheel_odometry;

pub use camera_track::CameraTrack;
pub use corrections::{Correction, Corrections};
pub use detect::{DetectionParams, PolarityChoice};
pub use error::ReconstructError;
pub use frames::{FrameRead, FrameStore, ImageFootage};
pub use fusion::{FusedPose, FusionParams, StepSource};
pub use metrics::{CameraErrors, WalkerErrors};
pub use motion::Polarity;
pub use pipeline::{
    camera_pass, kept_bytes, reconstruct, reconstruct_file, reconstruct_with, walker_on_ground, CameraPass,
    CameraSource, FrameResult, Judgement, Measurement, ReconstructParams, Reconstruction, Summary, Truth,
    WalkerFlag,
};
pub use reason::Reason;
