//! How far a reconstruction is from the simulator's truth, both in the
//! reconstruction's own frame (relative to the first frame's camera, the
//! walker's origin at its first position), so no alignment is fitted: a
//! drift shows in full.
//!
//! - ATE (absolute trajectory error): `sqrt(mean |p_est - p_true|²)` over the
//!   frames, metres.
//! - Drift: the last frame's position error over the true path length, in
//!   percent.

use geometry::{Pose2, Vec2};
use serde::{Deserialize, Serialize};

use crate::pipeline::FrameResult;

/// The camera's reconstructed poses against the true ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraErrors {
    /// Absolute trajectory error of the camera's position, metres.
    pub ate_m: f64,
    /// Position error at the last frame, metres.
    pub final_error_m: f64,
    /// Largest position error over the frames, metres.
    pub max_error_m: f64,
    /// The true camera path, metres.
    pub path_m: f64,
    /// `final_error_m / path_m`, percent (0 for a camera that never moved).
    pub drift_percent: f64,
    /// Heading error at the last frame, radians.
    pub final_heading_error_rad: f64,
}

/// The walker's reconstructed positions against the true ones.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WalkerErrors {
    /// Absolute trajectory error of the walker's position, metres.
    pub ate_m: f64,
    /// Position error at the last frame with both positions, metres.
    pub final_error_m: f64,
    /// Largest position error over the frames, metres.
    pub max_error_m: f64,
    /// Frames with both a reconstructed and a true position.
    pub frames: usize,
}

/// Errors of estimated camera poses against true ones, pairwise `(estimate, truth)`.
pub fn camera_errors(pairs: &[(Pose2, Pose2)]) -> CameraErrors {
    let errors: Vec<f64> = pairs
        .iter()
        .map(|(e, t)| e.translation().distance(t.translation()))
        .collect();
    let mut path_m = 0.0;
    for pair in pairs.windows(2) {
        path_m += pair[0].1.translation().distance(pair[1].1.translation());
    }
    let final_error_m = errors.last().copied().unwrap_or(0.0);
    let final_heading_error_rad = pairs
        .last()
        .map(|(e, t)| geometry::wrap_angle(e.theta - t.theta).abs())
        .unwrap_or(0.0);
    CameraErrors {
        ate_m: rms(&errors),
        final_error_m,
        max_error_m: errors.iter().copied().fold(0.0, f64::max),
        path_m,
        drift_percent: if path_m > 0.0 {
            100.0 * final_error_m / path_m
        } else {
            0.0
        },
        final_heading_error_rad,
    }
}

/// Errors of the reconstructed walker against the truth, over the frames
/// that have both; `None` if none has.
pub fn walker_errors(results: &[FrameResult]) -> Option<WalkerErrors> {
    let estimate: Vec<Option<Vec2>> = results.iter().map(|r| r.measured.walker_m).collect();
    let truth: Vec<Option<Vec2>> = results.iter().map(|r| r.truth.walker_m).collect();
    position_errors(&estimate, &truth)
}

/// The walker under each camera source against the truth (`reconstruct
/// --camera all`, `reconstruction.json`'s `walker_by_camera`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WalkerBySource {
    /// Placed with the wheel odometry's camera trajectory.
    pub ro: WalkerErrors,
    /// Placed with the visual odometry's.
    pub mvo: WalkerErrors,
    /// Placed with the fused one.
    pub fused: WalkerErrors,
}

/// Errors of `estimate` against `truth`, frame by frame, over the frames
/// that have both; `None` where none has.
pub fn position_errors(estimate: &[Option<Vec2>], truth: &[Option<Vec2>]) -> Option<WalkerErrors> {
    let errors: Vec<f64> = estimate
        .iter()
        .zip(truth)
        .filter_map(|(e, t)| Some(e.as_ref()?.distance(*t.as_ref()?)))
        .collect();
    let final_error_m = *errors.last()?;
    Some(WalkerErrors {
        ate_m: rms(&errors),
        final_error_m,
        max_error_m: errors.iter().copied().fold(0.0, f64::max),
        frames: errors.len(),
    })
}

fn rms(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    (values.iter().map(|v| v * v).sum::<f64>() / values.len() as f64).sqrt()
}

/// Distance along consecutive points.
pub fn path_length(points: impl IntoIterator<Item = Vec2>) -> f64 {
    let mut length = 0.0;
    let mut last: Option<Vec2> = None;
    for p in points {
        if let Some(q) = last {
            length += p.distance(q);
        }
        last = Some(p);
    }
    length
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_drifting_sideways_has_its_drift_in_percent() {
        let truth: Vec<Pose2> = (0..=10).map(|k| Pose2::new(0.1 * k as f64, 0.0, 0.0)).collect();
        let estimate: Vec<Pose2> = truth.iter().map(|p| Pose2::new(p.x, 0.002 * p.x, 0.0)).collect();
        let pairs: Vec<_> = estimate.into_iter().zip(truth).collect();
        let e = camera_errors(&pairs);
        assert!((e.path_m - 1.0).abs() < 1e-12);
        assert!((e.final_error_m - 0.002).abs() < 1e-12);
        assert!((e.drift_percent - 0.2).abs() < 1e-9);
        let expected_rms =
            (0.002f64.powi(2) * (0..=10).map(|k| (k as f64 / 10.0).powi(2)).sum::<f64>() / 11.0).sqrt();
        assert!((e.ate_m - expected_rms).abs() < 1e-12);
    }
}
