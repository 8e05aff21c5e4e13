//! Trajectory analysis for walkertrack (paper §IV): mean squared displacement
//! and its exponent gamma, turn symmetry, the trajectory statistics of trajr,
//! yupi and traja, comparisons between trajectories or ensembles, plots.

pub mod circular;
pub mod compare;
pub mod correlation;
pub mod error;
pub mod gamma;
pub mod gls;
pub mod groups;
pub mod io;
pub mod msd;
pub mod pauses;
pub mod plot;
pub mod report;
pub mod smoothing;
pub mod special;
pub mod stats;
pub mod trajectory;
pub mod turns;

pub use error::AnalysisError;
pub use report::{analyze, AnalysisParams, Report, MAX_BINS};
pub use trajectory::Trajectory;
