//! Whole experiments put together from the libraries: the closed loop in
//! the simulator with its recording (`simulate`); later, the demo and the
//! paper's validation. The binary parses arguments and calls these; tests
//! call them directly.

mod error;
pub mod output;
pub mod simulate;

pub use error::ExperimentError;
pub use output::prepare_dir;
pub use simulate::{simulate, tracker_params, Start, Summary, LOG_HEADER, RECORDING_FILE};
