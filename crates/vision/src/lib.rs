//! Finding the walker in camera frames: detectors that work inside a region
//! of interest (ROI) and return a sub-pixel position, a size and a
//! confidence, or nothing; and acquisition, which finds a walker that starts
//! to move in front of a standing camera.
//!
//! Image conventions: 8-bit grey, row-major, column `u` right, row `v` down,
//! pixel centres at integers.

mod types;

pub use types::{Detection, Detector, GrayView, Roi};
