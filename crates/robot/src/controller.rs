//! The camera-point controller: steers the ground point under the camera
//! straight towards a target by feedback linearisation of the unicycle.
//!
//! The camera point `c = (X + w cos Θ, Y + w sin Θ)` sits `w` ahead of the
//! axle, so its velocity is an invertible function of the body twist:
//!
//! ```text
//! ċ = [cos Θ  -w sin Θ] [v]        [v    ]   [ cos Θ      sin Θ   ] [u_x]
//!     [sin Θ   w cos Θ] [ω]   =>   [omega] = [-sin Θ / w  cos Θ / w] [u_y]
//! ```
//!
//! The controller asks for `u = k (target - c)` (first-order approach with
//! time constant `1 / k`), capped at `max_camera_speed_m_s` and zero within
//! `arrive_radius_m`, and converts it to wheel rim speeds
//! `v_R = v + ω d / 2`, `v_L = v - ω d / 2`, saturated by scaling both wheels
//! alike so that `ċ` keeps the direction of `u`. The caller then applies
//! [`WheelLimits::apply`] with its time step to limit acceleration.
//!
//! A mount yaw turns the camera about its vertical axis: it rotates the
//! image, but the camera point is still `robot ∘ (w, 0)`, so the controller
//! ignores the yaw. Targets are ground-frame points, metres.

use crate::error::require_positive;
use crate::{CameraMount, DiffDrive, RobotError, WheelLimits, WheelSpeeds};
use geometry::{Pose2, Vec2};
use serde::{Deserialize, Serialize};

/// Proportional controller for the camera point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPointController {
    /// Proportional gain `k`, 1/s: the wanted camera speed per metre of error.
    pub gain_per_s: f64,
    /// Cap on the wanted camera-point speed `|u|`, m/s.
    pub max_camera_speed_m_s: f64,
    /// Within this distance of the target the controller asks for no motion, metres.
    pub arrive_radius_m: f64,
}

impl Default for CameraPointController {
    /// Gain 2/s (time constant 0.5 s), 0.25 m/s cap (under the 0.3 m/s top
    /// wheel speed for every direction with the default geometry), 2 mm
    /// arrive radius (about three pixels of the paper's camera).
    fn default() -> Self {
        Self {
            gain_per_s: 2.0,
            max_camera_speed_m_s: 0.25,
            arrive_radius_m: 0.002,
        }
    }
}

impl CameraPointController {
    /// Checks that gain and speed cap are positive and finite and the arrive
    /// radius finite and not negative.
    pub fn validate(&self) -> Result<(), RobotError> {
        require_positive("gain_per_s", self.gain_per_s)?;
        require_positive("max_camera_speed_m_s", self.max_camera_speed_m_s)?;
        if !(self.arrive_radius_m.is_finite() && self.arrive_radius_m >= 0.0) {
            return Err(RobotError::InvalidParameter {
                field: "arrive_radius_m",
                value: self.arrive_radius_m,
                reason: "must be finite and not negative",
            });
        }
        Ok(())
    }

    /// The wanted camera-point velocity `u`, m/s, ground frame:
    /// `k (target - camera)` capped at `max_camera_speed_m_s`, zero within
    /// `arrive_radius_m` and for a non-finite input.
    pub fn camera_velocity(&self, camera_point: Vec2, target: Vec2) -> Vec2 {
        let error = target - camera_point;
        let distance_m = error.norm();
        if !distance_m.is_finite() || distance_m <= self.arrive_radius_m {
            return Vec2::ZERO;
        }
        let u = error * self.gain_per_s;
        let speed = u.norm();
        if speed > self.max_camera_speed_m_s {
            u * (self.max_camera_speed_m_s / speed)
        } else {
            u
        }
    }

    /// Wheel rim speeds that move the camera point of a robot at `robot`
    /// towards `target_camera_point`, speed-saturated by `limits` (ratio
    /// kept) but not acceleration-limited. A non-finite pose or target gives
    /// [`WheelSpeeds::ZERO`].
    pub fn command(
        &self,
        robot: &Pose2,
        target_camera_point: Vec2,
        drive: &DiffDrive,
        mount: &CameraMount,
        limits: &WheelLimits,
    ) -> WheelSpeeds {
        if !robot.is_finite() {
            return WheelSpeeds::ZERO;
        }
        let u = self.camera_velocity(mount.camera_point(robot), target_camera_point);
        let (sin, cos) = robot.theta.sin_cos();
        let v_m_s = cos * u.x + sin * u.y;
        let omega_rad_s = (-sin * u.x + cos * u.y) / mount.offset_m;
        limits.saturate_speed(drive.wheel_speeds(v_m_s, omega_rad_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::step_exact_arc;
    use proptest::prelude::*;
    use std::f64::consts::TAU;

    const DT_S: f64 = 0.01;

    /// Camera-point velocity of a robot at `robot` driving `wheels`.
    fn camera_velocity_of(robot: &Pose2, wheels: WheelSpeeds, drive: &DiffDrive, w: f64) -> Vec2 {
        let (v, omega) = drive.twist(wheels);
        let (s, c) = robot.theta.sin_cos();
        Vec2::new(v * c - w * omega * s, v * s + w * omega * c)
    }

    /// Closed loop at 100 Hz with exact-arc motion and acceleration limits.
    /// Returns the first time the camera point is within `arrive + 1 mm` of
    /// the target, after checking it stays there for a further second.
    fn time_to_arrive(start: Pose2, target: Vec2, t_max_s: f64) -> Option<f64> {
        let ctl = CameraPointController::default();
        let (drive, mount, limits) = (
            DiffDrive::default(),
            CameraMount::default(),
            WheelLimits::default(),
        );
        let close_m = ctl.arrive_radius_m + 0.001;
        let mut pose = start;
        let mut wheels = WheelSpeeds::ZERO;
        let mut arrived_at = None;
        let steps = ((t_max_s + 1.0) / DT_S).ceil() as usize;
        for k in 0..steps {
            let t = k as f64 * DT_S;
            let near = mount.camera_point(&pose).distance(target) <= close_m;
            match (arrived_at, near) {
                (None, true) => arrived_at = Some(t),
                (Some(_), false) => return None,
                (None, false) if t > t_max_s => return None,
                _ => {}
            }
            let wanted = ctl.command(&pose, target, &drive, &mount, &limits);
            wheels = limits.apply(wanted, wheels, DT_S);
            let (v, omega) = drive.twist(wheels);
            pose = step_exact_arc(&pose, v * DT_S, omega * DT_S);
        }
        arrived_at
    }

    /// Time bound for [`time_to_arrive`]: cruise at the cap until the error
    /// is `cap / k`, then the exponential `e^{-k t}` down to `arrive + 1 mm`,
    /// plus `cap / a_max` for the start-up ramp. At the wheel acceleration
    /// limit `a_max` the camera point accelerates at no less than about
    /// `0.97 a_max` in any direction (default geometry), so the ramp costs at
    /// most about `cap / (2 * 0.97 a_max)`; the margin is twice that, to cover
    /// the 10 ms sampling.
    fn arrival_bound_s(distance_m: f64) -> f64 {
        let ctl = CameraPointController::default();
        let close_m = ctl.arrive_radius_m + 0.001;
        let knee_m = ctl.max_camera_speed_m_s / ctl.gain_per_s;
        let cruise = (distance_m - knee_m).max(0.0) / ctl.max_camera_speed_m_s;
        let tail = (distance_m.min(knee_m) / close_m).ln().max(0.0) / ctl.gain_per_s;
        let ramp = ctl.max_camera_speed_m_s / WheelLimits::default().max_accel_m_s2;
        cruise + tail + ramp
    }

    #[test]
    fn default_is_valid_and_validate_rejects_bad_values() {
        assert_eq!(CameraPointController::default().validate(), Ok(()));
        let d = CameraPointController::default();
        assert!(CameraPointController { gain_per_s: 0.0, ..d }.validate().is_err());
        assert!(CameraPointController {
            max_camera_speed_m_s: f64::NAN,
            ..d
        }
        .validate()
        .is_err());
        assert!(CameraPointController {
            arrive_radius_m: -1e-3,
            ..d
        }
        .validate()
        .is_err());
        assert!(CameraPointController {
            arrive_radius_m: 0.0,
            ..d
        }
        .validate()
        .is_ok());
    }

    #[test]
    fn command_by_hand() {
        let ctl = CameraPointController::default();
        let (drive, mount, limits) = (
            DiffDrive::default(),
            CameraMount::default(),
            WheelLimits::default(),
        );
        // Camera at (0.44, 0), target 0.05 m straight ahead: u = (0.1, 0),
        // v = 0.1, ω = 0, both wheels 0.1 m/s.
        let w = ctl.command(&Pose2::IDENTITY, Vec2::new(0.49, 0.0), &drive, &mount, &limits);
        assert!(
            (w.right_m_s - 0.1).abs() < 1e-12 && (w.left_m_s - 0.1).abs() < 1e-12,
            "{w:?}"
        );
        // Target 0.05 m to the left: u = (0, 0.1), v = 0, ω = 0.1 / 0.44,
        // wheels ± ω d / 2 = ± 0.1 * 0.115 / 0.44.
        let w = ctl.command(&Pose2::IDENTITY, Vec2::new(0.44, 0.05), &drive, &mount, &limits);
        let side = 0.1 * 0.115 / 0.44;
        assert!(
            (w.right_m_s - side).abs() < 1e-12 && (w.left_m_s + side).abs() < 1e-12,
            "{w:?}"
        );
    }

    #[test]
    fn no_motion_within_the_arrive_radius_or_on_bad_input() {
        let ctl = CameraPointController::default();
        let (drive, mount, limits) = (
            DiffDrive::default(),
            CameraMount::default(),
            WheelLimits::default(),
        );
        let robot = Pose2::new(1.0, 1.0, 0.5);
        let camera = mount.camera_point(&robot);
        let inside = camera + Vec2::new(0.0015, 0.0);
        assert_eq!(
            ctl.command(&robot, inside, &drive, &mount, &limits),
            WheelSpeeds::ZERO
        );
        let outside = camera + Vec2::new(0.0025, 0.0);
        assert_ne!(
            ctl.command(&robot, outside, &drive, &mount, &limits),
            WheelSpeeds::ZERO
        );
        let nan_target = Vec2::new(f64::NAN, 0.0);
        assert_eq!(
            ctl.command(&robot, nan_target, &drive, &mount, &limits),
            WheelSpeeds::ZERO
        );
        let nan_pose = Pose2 { x: f64::NAN, ..robot };
        assert_eq!(
            ctl.command(&nan_pose, camera, &drive, &mount, &limits),
            WheelSpeeds::ZERO
        );
    }

    #[test]
    fn mount_yaw_does_not_change_the_command() {
        let ctl = CameraPointController::default();
        let (drive, limits) = (DiffDrive::default(), WheelLimits::default());
        let robot = Pose2::new(0.2, -0.3, 1.0);
        let target = Vec2::new(0.5, 0.5);
        let straight = ctl.command(&robot, target, &drive, &CameraMount::default(), &limits);
        let turned = CameraMount {
            yaw_rad: 0.7,
            ..CameraMount::default()
        };
        assert_eq!(ctl.command(&robot, target, &drive, &turned, &limits), straight);
    }

    #[test]
    fn first_step_moves_the_camera_towards_the_target() {
        let ctl = CameraPointController::default();
        let (drive, mount, limits) = (
            DiffDrive::default(),
            CameraMount::default(),
            WheelLimits::default(),
        );
        let target = Vec2::new(0.3, 0.2);
        for i in 0..16 {
            let robot = Pose2::new(-0.1, 0.05, TAU * f64::from(i) / 16.0);
            let before = mount.camera_point(&robot);
            let wanted = ctl.command(&robot, target, &drive, &mount, &limits);
            let wheels = limits.apply(wanted, WheelSpeeds::ZERO, DT_S);
            let (v, omega) = drive.twist(wheels);
            let after = mount.camera_point(&step_exact_arc(&robot, v * DT_S, omega * DT_S));
            let moved = after - before;
            let wanted_dir = target - before;
            let cosine = moved.dot(wanted_dir) / (moved.norm() * wanted_dir.norm());
            assert!(cosine > 0.9999, "heading {i}/16: cosine {cosine}");
        }
    }

    #[test]
    fn arrives_from_every_heading() {
        let target = Vec2::new(0.6, 0.4);
        for i in 0..16 {
            let start = Pose2::new(0.0, 0.0, TAU * f64::from(i) / 16.0);
            let distance = CameraMount::default().camera_point(&start).distance(target);
            let bound = arrival_bound_s(distance);
            let t = time_to_arrive(start, target, bound);
            assert!(t.is_some(), "heading {i}/16: no arrival within {bound:.2} s");
        }
    }

    proptest! {
        #[test]
        fn camera_moves_exactly_as_asked(x in -2.0f64..2.0, y in -2.0f64..2.0, th in -4.0f64..4.0,
                                         tx in -1.0f64..1.0, ty in -1.0f64..1.0) {
            // With limits that never bite, ċ = u exactly.
            let ctl = CameraPointController::default();
            let drive = DiffDrive::default();
            let mount = CameraMount::default();
            let loose = WheelLimits { max_speed_m_s: 10.0, max_accel_m_s2: 100.0 };
            let robot = Pose2::new(x, y, th);
            let camera = mount.camera_point(&robot);
            let target = camera + Vec2::new(tx, ty);
            let wheels = ctl.command(&robot, target, &drive, &mount, &loose);
            let u = ctl.camera_velocity(camera, target);
            prop_assert!((camera_velocity_of(&robot, wheels, &drive, mount.offset_m) - u).norm() < 1e-12);
        }

        #[test]
        fn saturation_keeps_the_direction(th in -4.0f64..4.0, tx in -1.0f64..1.0, ty in -1.0f64..1.0) {
            let ctl = CameraPointController::default();
            let drive = DiffDrive::default();
            let mount = CameraMount::default();
            let tight = WheelLimits { max_speed_m_s: 0.02, ..WheelLimits::default() };
            let robot = Pose2::new(0.0, 0.0, th);
            let camera = mount.camera_point(&robot);
            let target = camera + Vec2::new(tx, ty);
            prop_assume!(Vec2::new(tx, ty).norm() > ctl.arrive_radius_m);
            let wheels = ctl.command(&robot, target, &drive, &mount, &tight);
            prop_assert!(wheels.max_abs() <= 0.02 + 1e-15);
            let moved = camera_velocity_of(&robot, wheels, &drive, mount.offset_m);
            let u = ctl.camera_velocity(camera, target);
            prop_assert!(moved.cross(u).abs() < 1e-12 * u.norm() && moved.dot(u) > 0.0);
        }

        #[test]
        fn arrives_from_random_starts(x in -1.0f64..1.0, y in -1.0f64..1.0, th in -4.0f64..4.0,
                                      dist in 0.0f64..1.0, dir in -4.0f64..4.0) {
            let start = Pose2::new(x, y, th);
            let target = CameraMount::default().camera_point(&start) + Vec2::from_angle(dir) * dist;
            let bound = arrival_bound_s(dist);
            prop_assert!(time_to_arrive(start, target, bound).is_some(), "no arrival within {:.2} s", bound);
        }
    }
}
