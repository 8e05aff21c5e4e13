//! What can go wrong writing or reading a recording, said so a user knows
//! what to do about it.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum RecordingError {
    /// Refused: the file exists and overwriting was not asked for.
    #[error(
        "{path}: a recording already exists there; choose another path or pass --overwrite to replace it"
    )]
    Exists { path: PathBuf },
    /// The disk is full: the file is valid up to its last complete chunk.
    #[error(
        "{path}: the disk is full after {frames} frames; the recording is kept, readable up to its last \
         complete chunk. Free some space before the next run"
    )]
    DiskFull { path: PathBuf, frames: u64 },
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: writing the MCAP file failed: {message}")]
    Write { path: PathBuf, message: String },
    /// The file is not an MCAP recording at all.
    #[error("{path}: not an MCAP file (it does not start with the MCAP magic bytes)")]
    NotMcap { path: PathBuf },
    /// The file is walkertrack's, but its metadata record (the calibration
    /// and settings) is damaged and no sound copy is left.
    #[error(
        "{path}: the recording's metadata record is damaged ({reason}); without the calibration it holds \
         the frames cannot be used"
    )]
    DamagedMetadata { path: PathBuf, reason: String },
    /// Refused: `recover` would write where it must not.
    #[error("{path}: {reason}")]
    Refused { path: PathBuf, reason: String },
    /// The file is MCAP but lacks what walkertrack writes.
    #[error("{path}: not a walkertrack recording: {reason}")]
    NotWalkertrack { path: PathBuf, reason: String },
    #[error(
        "{path}: written by a newer walkertrack (recording format {found}, this program reads up to \
         {supported}); update walkertrack"
    )]
    NewerFormat {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    /// A message inside an otherwise readable chunk does not decode.
    #[error("{path}: frame {frame}: {topic}: {message}")]
    BadMessage {
        path: PathBuf,
        frame: u64,
        topic: String,
        message: String,
    },
    /// Random access past the recovered frames.
    #[error("{path}: frame position {position} does not exist (the recording holds {frames} frames)")]
    NoSuchFrame {
        path: PathBuf,
        position: usize,
        frames: usize,
    },
    /// A frame handed to the writer differs in size from the calibration's.
    #[error("frame {frame} is {width_px}x{height_px} pixels, the recording's camera is {want_width_px}x{want_height_px}")]
    FrameSize {
        frame: u64,
        width_px: u32,
        height_px: u32,
        want_width_px: u32,
        want_height_px: u32,
    },
}
