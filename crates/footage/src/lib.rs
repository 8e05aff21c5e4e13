//! Footage without a robot, fed to the instrument: a folder of images or a
//! video file as a camera ([`FootageSource`], a [`hal::FrameSource`]), and
//! its import as a walkertrack recording ([`import`]) that the offline
//! reconstruction reads like a robot's.
//!
//! - Images (`images`): `.png` (any PNG: grey, RGB, palette, with or
//!   without alpha, 1 to 16 bits) and `.jpg`/`.jpeg` (baseline and
//!   progressive, grey or colour) files of one folder, in natural order of
//!   their names (`frame_2` before `frame_10`), all the same size; other
//!   and hidden files are ignored. Colour becomes grey with the BT.601 luma
//!   weights, 16-bit samples are rounded to 8 bits (`grey`).
//! - Videos (`video`): any file the installed `ffmpeg` decodes, through the
//!   `ffmpeg` and `ffprobe` programs (no C library is linked).
//! - [`ImageFolder`] also reads a folder's images by position, so the
//!   offline reconstruction can read footage without importing it.
//! - Timing (`source`): frame `k` is captured at `k / fps`, with the given
//!   exposure, and available at once. Frames keep their size: the camera
//!   model is built for it.
//! - Errors ([`FootageError`]) name the file and say what to do; bad input
//!   (a corrupt image, a cut-off video, a zero or NaN option) is an error,
//!   never a panic.

mod error;
mod grey;
mod images;
mod import;
mod source;
mod video;

pub use error::FootageError;
pub use images::ImageFolder;
pub use import::{footage_calibration, import, ImportOptions, ImportSummary, SOURCE_NAME};
pub use source::{FootageSource, SourceOptions, MAX_FRAME_PIXELS};
