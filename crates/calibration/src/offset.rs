//! The camera offset `w` (and the camera's yaw) from turning in place.
//!
//! Turning in place about the axle midpoint `C`, the camera point (`w`
//! ahead of it, [`robot::CameraMount`]) runs on a circle of radius `w`:
//! at robot heading `θ_k` (from the encoders, unwrapped, `θ_0` the start)
//! it is at `C + w (cos θ_k, sin θ_k)` on the ground. Visual odometry
//! measures the camera's positions `c_k` in the first camera's ground frame,
//! which is the ground frame turned by `-(θ_0 + yaw)`. So
//!
//! ```text
//! c_k = C' + M (cos θ_k, sin θ_k),   M = w R(-yaw) = [[p, -q], [q, p]]
//! ```
//!
//! is linear in `(C'_x, C'_y, p, q)`: least squares over all frames gives
//! `w = √(p² + q²)` and `yaw = -atan2(q, p)` (for a camera whose point lies
//! on the robot's axis, as the mount assumes). With two frames this is the
//! chord rule `w = |c_1 - c_0| / (2 sin(Δθ/2))`. The residuals' variance
//! gives the standard deviation of `w`.
//!
//! The camera positions scale with `m_per_px`: calibrate it first. Best
//! results come from turning in small steps, stopping for each frame (no
//! motion blur, and the encoder reading matches the frame), over at least
//! 30°, slowly enough that consecutive frames overlap by most of their
//! area.

use geometry::{CameraModel, Vec2};
use vision::{pixel_motion_to_pose, GrayView, VisualOdometry, VisualOdometryParams};

use crate::CalibrationError;

/// The smallest total turn accepted, radians (5°): below it the circle is
/// too short an arc to give its radius.
pub const MIN_TURN_RAD: f64 = 0.087_266_462_599_716_48;

/// One observation: the robot's heading and the camera's position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnSample {
    /// Robot heading from the encoders, radians, unwrapped.
    pub robot_heading_rad: f64,
    /// Camera position in the first camera's ground frame, metres.
    pub camera_position_m: Vec2,
}

/// The fitted mount.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OffsetEstimate {
    /// `w`, metres.
    pub offset_m: f64,
    /// One standard deviation of `w`, metres.
    pub offset_sigma_m: f64,
    /// The camera's yaw relative to the robot, radians.
    pub yaw_rad: f64,
    /// RMS distance of the camera positions from the fitted circle, metres.
    pub rms_residual_m: f64,
    /// Samples used.
    pub samples: usize,
}

/// Fits `w` and the yaw to `samples` (see the module docs). Fails with
/// fewer than 2 samples, a non-finite one, or a turn smaller than
/// [`MIN_TURN_RAD`].
pub fn offset_from_turn(samples: &[TurnSample]) -> Result<OffsetEstimate, CalibrationError> {
    if samples.len() < 2 {
        return Err(CalibrationError::TooFew {
            what: "turn samples",
            got: samples.len(),
            need: 2,
        });
    }
    if let Some(bad) = samples
        .iter()
        .find(|s| !(s.robot_heading_rad.is_finite() && s.camera_position_m.is_finite()))
    {
        return Err(CalibrationError::InvalidMeasurement {
            field: "turn sample",
            value: bad.robot_heading_rad,
            reason: "headings and positions must be finite",
        });
    }
    let headings = samples.iter().map(|s| s.robot_heading_rad);
    let turn = headings.clone().fold(f64::NEG_INFINITY, f64::max) - headings.fold(f64::INFINITY, f64::min);
    if turn < MIN_TURN_RAD {
        return Err(CalibrationError::InvalidMeasurement {
            field: "turn_rad",
            value: turn,
            reason: "turn the robot in place by at least 5° (30° or more is better)",
        });
    }
    // Normal equations of rows [1, 0, cos, -sin] = x and [0, 1, sin, cos] = y.
    let mut normal = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for s in samples {
        let (sin, cos) = s.robot_heading_rad.sin_cos();
        for (row, value) in [
            ([1.0, 0.0, cos, -sin], s.camera_position_m.x),
            ([0.0, 1.0, sin, cos], s.camera_position_m.y),
        ] {
            for r in 0..4 {
                rhs[r] += row[r] * value;
                for c in 0..4 {
                    normal[r][c] += row[r] * row[c];
                }
            }
        }
    }
    let inverse = invert4(normal).ok_or_else(|| CalibrationError::Motion {
        reason: "the headings do not determine a circle".to_string(),
    })?;
    let x: Vec<f64> = (0..4)
        .map(|r| (0..4).map(|c| inverse[r][c] * rhs[c]).sum())
        .collect();
    let (centre, p, q) = (Vec2::new(x[0], x[1]), x[2], x[3]);
    let squared: f64 = samples
        .iter()
        .map(|s| {
            let (sin, cos) = s.robot_heading_rad.sin_cos();
            let model = Vec2::new(centre.x + p * cos - q * sin, centre.y + p * sin + q * cos);
            s.camera_position_m.distance(model).powi(2)
        })
        .sum();
    let dof = (2 * samples.len()).saturating_sub(4).max(1) as f64;
    let variance = squared / dof;
    let offset_m = p.hypot(q);
    // w = |(p, q)|: its variance along the direction of (p, q).
    let (up, uq) = if offset_m > 0.0 {
        (p / offset_m, q / offset_m)
    } else {
        (1.0, 0.0)
    };
    let var_w =
        variance * (up * up * inverse[2][2] + 2.0 * up * uq * inverse[2][3] + uq * uq * inverse[3][3]);
    Ok(OffsetEstimate {
        offset_m,
        offset_sigma_m: var_w.max(0.0).sqrt(),
        yaw_rad: -q.atan2(p),
        rms_residual_m: (squared / samples.len() as f64).sqrt(),
        samples: samples.len(),
    })
}

/// The inverse of a 4 x 4 matrix by Gauss-Jordan elimination with partial
/// pivoting; `None` if singular.
fn invert4(mut m: [[f64; 4]; 4]) -> Option<[[f64; 4]; 4]> {
    let mut inv = [[0.0; 4]; 4];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..4 {
        let pivot = (col..4).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if m[pivot][col].abs() < 1e-12 {
            return None;
        }
        m.swap(col, pivot);
        inv.swap(col, pivot);
        let d = m[col][col];
        for k in 0..4 {
            m[col][k] /= d;
            inv[col][k] /= d;
        }
        for row in 0..4 {
            if row != col {
                let f = m[row][col];
                for k in 0..4 {
                    m[row][k] -= f * m[col][k];
                    inv[row][k] -= f * inv[col][k];
                }
            }
        }
    }
    Some(inv)
}

/// Runs visual odometry over `frames` (grey pixels of `camera`'s size, with
/// the robot heading from the encoders at each) and fits the offset to the
/// frames it registered; frames whose registration failed are left out.
/// Fails if a frame has the wrong size or fewer than half the frames
/// register.
pub fn offset_from_frames<'a>(
    frames: impl IntoIterator<Item = (&'a [u8], f64)>,
    camera: &CameraModel,
    params: &VisualOdometryParams,
) -> Result<OffsetEstimate, CalibrationError> {
    let motion = |e: vision::VisionError| CalibrationError::Motion {
        reason: e.to_string(),
    };
    let mut vo = VisualOdometry::new(params.clone(), camera.width_px, camera.height_px).map_err(motion)?;
    let mut samples = Vec::new();
    let mut total = 0usize;
    for (pixels, robot_heading_rad) in frames {
        total += 1;
        let view = GrayView::new(camera.width_px, camera.height_px, pixels).ok_or_else(|| {
            CalibrationError::Motion {
                reason: format!(
                    "a frame has {} bytes, the camera's are {} x {}",
                    pixels.len(),
                    camera.width_px,
                    camera.height_px
                ),
            }
        })?;
        let step = vo.process(&view, None, None).map_err(motion)?;
        if step.is_ok() {
            let pose = pixel_motion_to_pose(camera, &step.pose_px);
            samples.push(TurnSample {
                robot_heading_rad,
                camera_position_m: pose.translation(),
            });
        }
    }
    if 2 * samples.len() < total {
        return Err(CalibrationError::Motion {
            reason: format!(
                "only {} of {total} frames registered; turn more slowly, or over a floor with more texture",
                samples.len()
            ),
        });
    }
    offset_from_turn(&samples)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hal::{Drive, Frame, FrameSource};
    use robot::WheelSpeeds;
    use sim::{Scenario, Simulator};

    #[test]
    fn a_circle_of_known_radius_and_yaw_comes_back() {
        let (w, yaw) = (0.44, 0.05);
        let centre = Vec2::new(0.3, -0.2);
        let samples: Vec<TurnSample> = (0..10)
            .map(|k| {
                let theta = 0.05 * f64::from(k);
                // Ground position turned into the first camera's frame.
                let ground = Vec2::new(w * theta.cos(), w * theta.sin());
                TurnSample {
                    robot_heading_rad: theta,
                    camera_position_m: centre + ground.rotated(-yaw),
                }
            })
            .collect();
        let e = offset_from_turn(&samples).unwrap();
        assert!(
            (e.offset_m - w).abs() < 1e-9 && (e.yaw_rad - yaw).abs() < 1e-9,
            "{e:?}"
        );
        assert!(e.offset_sigma_m < 1e-9);
        assert!(offset_from_turn(&samples[..1]).is_err());
        let short: Vec<TurnSample> = samples
            .iter()
            .map(|s| TurnSample {
                robot_heading_rad: 0.001 * s.robot_heading_rad,
                ..*s
            })
            .collect();
        assert!(offset_from_turn(&short).is_err());
    }

    #[test]
    fn simulated_frames_of_a_turn_in_place_give_the_mount() {
        let scenario = Scenario::preset("atta").unwrap();
        let mut sim = Simulator::new(&scenario).unwrap();
        let camera = *sim.camera_model();
        let (width, height) = (camera.width_px, camera.height_px);
        // Turn left at 0.25 rad/s for 2.4 s (about 34°), a frame each 1/fps.
        let turn = scenario.robot.drive.wheel_speeds(0.0, 0.25);
        let mut frame = Frame::new(width, height);
        let mut frames: Vec<(Vec<u8>, f64)> = Vec::new();
        let count = (2.4 * scenario.fps) as usize;
        let start_rad = sim.robot_pose().theta;
        for _ in 0..count {
            sim.command(turn).unwrap();
            sim.next_frame(&mut frame).unwrap();
            let truth = *sim.last_truth().unwrap();
            // Unwrapped, as encoder headings are.
            frames.push((
                frame.pixels.clone(),
                geometry::wrap_angle(truth.robot.theta - start_rad),
            ));
        }
        sim.command(WheelSpeeds::ZERO).unwrap();
        let e = offset_from_frames(
            frames.iter().map(|(p, h)| (p.as_slice(), *h)),
            &camera,
            &VisualOdometryParams::default(),
        )
        .unwrap();
        let mount = scenario.robot.mount;
        assert!(
            (e.offset_m / mount.offset_m - 1.0).abs() < 0.005,
            "{e:?} vs {mount:?}"
        );
        assert!((e.yaw_rad - mount.yaw_rad).abs() < 0.01, "{e:?}");
    }
}
