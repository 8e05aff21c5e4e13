//! The robot: differential-drive kinematics, wheel encoders, odometry, the
//! camera mount, wheel limits and the camera-point controller.
//!
//! Frames (REP-103, metres and radians, angles counter-clockwise):
//!
//! * **ground**: the fixed floor frame poses are expressed in; for odometry
//!   it is wherever the [`Odometry`] was started.
//! * **robot body**: origin midway between the wheel contact points, x
//!   forward, y left. A robot pose [`geometry::Pose2`] maps body to ground.
//! * **camera**: the ground point under the camera's optical centre, `w`
//!   ahead of the axle ([`CameraMount::offset_m`]), heading the robot's plus
//!   the mount yaw: `camera = robot ∘ (w, 0, yaw)`.
//!
//! Wheel quantities are rim speeds in m/s ([`WheelSpeeds`]) and wheel angles
//! in radians, positive when the wheel drives the robot forward. Encoder
//! counters wrap ([`tick_delta`], [`EncoderTracker`]).

mod controller;
mod encoder;
mod error;
mod kinematics;
mod limits;
mod mount;
mod odometry;

pub use controller::CameraPointController;
pub use encoder::{counts_from_angle, tick_delta, EncoderCounts, EncoderReading, EncoderTracker};
pub use error::RobotError;
pub use kinematics::{DiffDrive, WheelSpeeds};
pub use limits::WheelLimits;
pub use mount::CameraMount;
pub use odometry::{step_exact_arc, step_runge_kutta2, Odometry, OdometryMethod};
