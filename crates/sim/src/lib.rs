//! The simulated instrument: a floor, a walker on it, a robot carrying a
//! downward camera over it, all deterministic from one seed and faster than
//! real time, with ground truth for every frame.
//!
//! - [`floor`]: procedural floors (concrete, gravel, wood, homogeneous, an
//!   LCD screen) generated on demand around the camera;
//! - [`walker`]: walker models (the paper's virtual walker, a correlated
//!   random walk with pauses, a Lévy walk, replay of a recorded track);
//! - [`body`]: how the walker looks (drawn, or a sprite picture: [`sprite`]);
//! - [`picture`], [`builtin`]: PNG and JPEG pictures (floor photographs,
//!   sprites), from files or compiled in;
//! - [`physics`]: motors, wheel slip and the true pose;
//! - [`sensor`]: rendering, noise, vignetting, motion blur; [`effects`]:
//!   defocus, shadows, gain drift, JPEG compression;
//! - [`scenario`] and its TOML overrides: named experiment presets;
//! - [`simulator`]: all of it behind the `hal` traits the real-time loop uses.

pub mod body;
pub mod builtin;
pub mod effects;
pub mod error;
pub mod floor;
pub mod open_loop;
mod overrides;
pub mod physics;
pub mod picture;
pub mod rng;
pub mod scenario;
pub mod sensor;
pub mod simulator;
pub mod sprite;
mod validate;
pub mod walker;

pub use error::SimError;
pub use open_loop::OpenLoopPath;
pub use scenario::{Scenario, PRESETS};
pub use simulator::{FrameTruth, Simulator};
