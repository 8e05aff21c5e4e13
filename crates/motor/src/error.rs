//! The motor crate's errors: one enum, each variant saying what went wrong
//! and what to do about it.

use hal::HalError;
use thiserror::Error;

/// Why the motor board link could not do what was asked.
#[derive(Debug, Error)]
pub enum MotorError {
    /// The serial port could not be opened or configured.
    #[error("cannot open {device}: {message}; check the device path and that this user may use it (group dialout)")]
    Open { device: String, message: String },
    /// Writing to or reading from the port failed.
    #[error("{device}: serial i/o failed: {message}; check the cable")]
    Io { device: String, message: String },
    /// The board did not answer a request in time.
    #[error("{device}: no answer to {request} within {waited_s:.3} s; check that the board runs the walkertrack firmware at the configured baud rate")]
    NoReply {
        device: String,
        request: &'static str,
        waited_s: f64,
    },
    /// The board does not speak the protocol version this driver speaks.
    #[error("{device}: the board refused protocol version {host_version} (it speaks {board_min}..={board_max}); flash the firmware from this repository's firmware/ or update walkertrack")]
    VersionRefused {
        device: String,
        host_version: u8,
        board_min: u8,
        board_max: u8,
    },
    /// The board answered a command with an error status.
    #[error("{device}: the board refused {request}: {status}")]
    Refused {
        device: String,
        request: &'static str,
        status: String,
    },
    /// The board stopped talking; it is treated as gone until reconnected.
    #[error("{device}: board lost: {message}")]
    Lost { device: String, message: String },
    /// A parameter or command value is out of range.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidParameter {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
}

impl From<MotorError> for HalError {
    /// The real-time loop sees every motor failure as a device error whose
    /// message names the cause and the remedy.
    fn from(e: MotorError) -> Self {
        let device = match &e {
            MotorError::Open { device, .. }
            | MotorError::Io { device, .. }
            | MotorError::NoReply { device, .. }
            | MotorError::VersionRefused { device, .. }
            | MotorError::Refused { device, .. }
            | MotorError::Lost { device, .. } => device.clone(),
            MotorError::InvalidParameter { .. } => "motor board".to_string(),
        };
        let text = e.to_string();
        let message = text
            .strip_prefix(&format!("{device}: "))
            .map(str::to_string)
            .unwrap_or(text);
        HalError::Device { device, message }
    }
}
