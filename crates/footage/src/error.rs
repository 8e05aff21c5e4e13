//! What can go wrong reading footage or importing it, said so a user knows
//! what to do about it: every variant names the file and, where there is
//! one, the fix.

use std::path::PathBuf;

use recording::RecordingError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum FootageError {
    /// An option is out of range (zero, negative, NaN or infinite); checked
    /// before anything is read.
    #[error("{field} = {value}: {reason}")]
    InvalidOption {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("{path}: no such file or folder")]
    NotFound { path: PathBuf },
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{dir}: no images in this folder (walkertrack reads files ending in .png, .jpg or .jpeg, \
         in natural order of their names)"
    )]
    EmptyFolder { dir: PathBuf },
    #[error("{dir}: no image {index}; the folder holds {images}")]
    NoSuchImage {
        dir: PathBuf,
        index: usize,
        images: usize,
    },
    /// Images carry no timing, so their frame rate must be given.
    #[error("{path}: a folder of images has no frame rate; give the rate the frames were taken at (--fps)")]
    FpsRequired { path: PathBuf },
    #[error(
        "{file}: the image is {width_px}x{height_px} pixels but {first} is {want_width_px}x{want_height_px}; \
         all frames of a footage must have the same size (crop or scale them alike first)"
    )]
    SizeMismatch {
        file: PathBuf,
        width_px: u32,
        height_px: u32,
        first: PathBuf,
        want_width_px: u32,
        want_height_px: u32,
    },
    #[error("{file}: not a readable {format} image: {message}")]
    Decode {
        file: PathBuf,
        format: &'static str,
        message: String,
    },
    #[error("{file}: {what} is not supported; convert the images to 8-bit grey or RGB PNG first")]
    Unsupported { file: PathBuf, what: String },
    #[error(
        "{width_px}x{height_px} pixels is larger than the {max_pixels} pixels walkertrack accepts for a frame \
         ({path})"
    )]
    FrameTooLarge {
        path: PathBuf,
        width_px: u64,
        height_px: u64,
        max_pixels: u64,
    },
    /// `ffmpeg` or `ffprobe` could not be started.
    #[error(
        "{video}: reading a video needs the `{program}` program, which is not installed (or not on PATH). \
         Install ffmpeg (Debian/Ubuntu: `apt install ffmpeg`; macOS: `brew install ffmpeg`), or extract \
         the frames to a folder first (`ffmpeg -i VIDEO frames/frame_%06d.png`) and give the folder with --fps"
    )]
    FfmpegMissing { program: PathBuf, video: PathBuf },
    #[error("{video}: `{program}` failed ({status}): {stderr}")]
    FfmpegFailed {
        video: PathBuf,
        program: PathBuf,
        status: String,
        stderr: String,
    },
    #[error("{video}: no video stream found ({detail})")]
    NoVideoStream { video: PathBuf, detail: String },
    #[error("{video}: the video does not say its frame rate; give it (--fps)")]
    VideoFpsUnknown { video: PathBuf },
    /// The decoder's output stopped inside a frame.
    #[error(
        "{video}: the decoded stream ends inside frame {frame} ({got_bytes} of {want_bytes} bytes){stderr}"
    )]
    TruncatedVideo {
        video: PathBuf,
        frame: u64,
        got_bytes: usize,
        want_bytes: usize,
        /// What ffmpeg said, prefixed with `: `, or empty.
        stderr: String,
    },
    /// The frame buffer handed in differs from the source's frame size.
    #[error(
        "frame buffer is {got_width_px}x{got_height_px}, the footage is {want_width_px}x{want_height_px}"
    )]
    BufferSize {
        got_width_px: u32,
        got_height_px: u32,
        want_width_px: u32,
        want_height_px: u32,
    },
    #[error(transparent)]
    Camera {
        #[from]
        source: geometry::GeometryError,
    },
    #[error(transparent)]
    Recording {
        #[from]
        source: RecordingError,
    },
}

/// Checks that `value` is positive and finite; `reason` says what the
/// option is and how to give it.
pub(crate) fn require_positive(
    field: &'static str,
    value: f64,
    reason: &'static str,
) -> Result<(), FootageError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FootageError::InvalidOption { field, value, reason })
    }
}
