//! What can go wrong calibrating or reading `robot.toml`. Configuration
//! errors read `file:line: key: message`, as scenario files' do.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum CalibrationError {
    /// A value in `robot.toml` is missing, unknown, of the wrong type or out
    /// of range; `field` is the dotted key (`calibration.m_per_px`).
    #[error("{}:{line}: {field}: {message}", path.display())]
    Config {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
    #[error("{}: {action}: {source}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// A measurement handed to a calibration is unusable (zero distance,
    /// no rotation, a non-finite value); `field` names it.
    #[error("{field} = {value}: {reason}")]
    InvalidMeasurement {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// Too few runs, corners or frames to estimate anything.
    #[error("{what}: {got} given, at least {need} needed")]
    TooFew {
        what: &'static str,
        got: usize,
        need: usize,
    },
    /// No checkerboard was found in the image.
    #[error("no checkerboard found: {reason}")]
    NoBoard { reason: String },
    /// Visual odometry could not follow the camera through the turn.
    #[error("the camera's motion could not be measured: {reason}")]
    Motion { reason: String },
}

/// `Ok(value)` if finite and positive, else the error naming `field`.
pub(crate) fn require_positive(field: &'static str, value: f64) -> Result<f64, CalibrationError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(CalibrationError::InvalidMeasurement {
            field,
            value,
            reason: "must be positive and finite",
        })
    }
}
