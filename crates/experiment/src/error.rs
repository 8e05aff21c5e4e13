//! What can stop an experiment, said so the user knows what to fix.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Scenario(#[from] sim::SimError),
    #[error(transparent)]
    Tracker(#[from] tracker::TrackerError),
    #[error(transparent)]
    Recording(#[from] recording::RecordingError),
    #[error(transparent)]
    Reconstruct(#[from] reconstruct::ReconstructError),
    #[error(transparent)]
    Motor(#[from] motor::MotorError),
    #[error("{path}: {message}")]
    Config { path: PathBuf, message: String },
    #[error("{}:{line}: {key}: {message}", path.display())]
    ConfigAt {
        path: PathBuf,
        line: usize,
        key: String,
        message: String,
    },
    #[error("{path} already holds files; choose another --out folder, or pass --overwrite to replace them")]
    OutputOccupied { path: PathBuf },
    #[error(
        "{path} is a symbolic link in the output folder; walkertrack never writes through links, even \
         with --overwrite: remove it, or choose another --out folder"
    )]
    OutputLink { path: PathBuf },
    #[error("--start-pixel {u},{v} is outside the {width_px}x{height_px} frame")]
    StartPixel {
        u: f64,
        v: f64,
        width_px: u32,
        height_px: u32,
    },
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
}
