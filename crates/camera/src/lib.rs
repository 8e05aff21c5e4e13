//! The robot's camera: a V4L2 capture device (a Raspberry Pi camera or a
//! USB camera) as a [`hal::FrameSource`] of 8-bit grey frames, 512 x 512 by
//! default, with capture timestamps on the run's clock and indices that
//! show dropped frames.
//!
//! * [`convert`]: pure conversion of the sensor's bytes (GREY, YUYV, UYVY,
//!   NV12, YU12; MJPEG after decoding) into the frame, by centre crop or
//!   area scaling ([`Fit`]), planned once ([`Resampler`]), run per frame
//!   without allocating.
//! * [`timing`]: buffer timestamps (`CLOCK_MONOTONIC`) to run seconds,
//!   sequence numbers to frame indices.
//! * [`V4l2Camera`] (Linux): opening with clear errors when there is no
//!   camera, negotiation, streaming.
//!
//! Devices are opened with `linuxvideo` (pure Rust, no system libraries at
//! build time); the streaming itself is this crate's (`stream`), because
//! `linuxvideo`'s stream does not give the buffers' timestamps and sequence
//! numbers. Footage (videos, image folders) is `footage::FootageSource`.

pub mod convert;
#[cfg(target_os = "linux")]
mod device;
mod error;
mod options;
#[cfg(target_os = "linux")]
mod stream;
pub mod timing;

pub use convert::{Fit, LumaLayout, Resampler, SensorFormat};
#[cfg(target_os = "linux")]
pub use device::{list_video_devices, CameraInfo, V4l2Camera};
pub use error::CameraError;
pub use options::CameraOptions;
pub use timing::{ClockMapping, SequenceCounter};
