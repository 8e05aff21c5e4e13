//! [`FootageSource`]: footage as the instrument's camera, a
//! [`hal::FrameSource`] (and [`hal::Clock`]) over a folder of images or a
//! video file, with the timing a camera would give.
//!
//! Frame `k` (from 0) was captured at `k / fps` seconds, exposed for
//! `exposure_s`, and is available at its capture time: footage has no
//! transport delay to model. The rate is the user's when given, else the
//! video's own; images carry none, so a folder needs it given.

use std::path::{Path, PathBuf};

use hal::{Clock, Frame, FrameSource, HalError};

use crate::error::require_positive;
use crate::images::ImageFolder;
use crate::video::Video;
use crate::FootageError;

/// The largest frame accepted, pixels (8192 x 8192): a frame buffer is
/// allocated from the size a file claims, and a corrupt header or an
/// absurd video must give an error, not exhaust the memory.
pub const MAX_FRAME_PIXELS: u64 = 8192 * 8192;

/// How to read footage.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceOptions {
    /// Frame rate, frames per second. Required for a folder of images; for
    /// a video it replaces the rate the file declares (for slow-motion
    /// footage, give the rate it was shot at). Positive and finite.
    pub fps: Option<f64>,
    /// Exposure time of every frame, seconds; 0 (unknown) by default.
    /// Finite and not negative.
    pub exposure_s: f64,
    /// The `ffmpeg` program that decodes videos: a name looked up on `PATH`
    /// or a path.
    pub ffmpeg_program: PathBuf,
    /// The `ffprobe` program that reads a video's size and rate.
    pub ffprobe_program: PathBuf,
}

impl Default for SourceOptions {
    fn default() -> Self {
        Self {
            fps: None,
            exposure_s: 0.0,
            ffmpeg_program: PathBuf::from("ffmpeg"),
            ffprobe_program: PathBuf::from("ffprobe"),
        }
    }
}

impl SourceOptions {
    /// Checks `fps` (when given) is positive and finite and `exposure_s`
    /// finite and not negative.
    pub fn validate(&self) -> Result<(), FootageError> {
        if let Some(fps) = self.fps {
            require_positive(
                "fps",
                fps,
                "the frame rate must be a positive number of frames per second",
            )?;
        }
        if !(self.exposure_s.is_finite() && self.exposure_s >= 0.0) {
            return Err(FootageError::InvalidOption {
                field: "exposure_s",
                value: self.exposure_s,
                reason: "the exposure must be zero (unknown) or a positive number of seconds",
            });
        }
        Ok(())
    }
}

#[derive(Debug)]
enum Kind {
    Images(ImageFolder),
    Video(Video),
}

/// Footage handed out frame by frame in its order, with camera timing.
#[derive(Debug)]
pub struct FootageSource {
    path: PathBuf,
    kind: Kind,
    width_px: u32,
    height_px: u32,
    fps: f64,
    exposure_s: f64,
    next_index: u64,
    now_s: f64,
}

impl FootageSource {
    /// Opens `path`: a folder is read as images (see the crate's docs for
    /// which files count and their order), a file as a video through
    /// ffmpeg. Validates `options` first, then reads only the first image's
    /// header or the video's metadata. Fails when the path does not exist,
    /// the folder holds no image, the first image does not decode, ffmpeg is
    /// missing or fails, no frame rate is known, or the frame is larger than
    /// [`MAX_FRAME_PIXELS`].
    pub fn open(path: &Path, options: &SourceOptions) -> Result<Self, FootageError> {
        options.validate()?;
        let metadata = std::fs::metadata(path).map_err(|source| match source.kind() {
            std::io::ErrorKind::NotFound => FootageError::NotFound {
                path: path.to_path_buf(),
            },
            _ => FootageError::Io {
                path: path.to_path_buf(),
                action: "reading the footage",
                source,
            },
        })?;
        let (kind, (width_px, height_px), fps) = if metadata.is_dir() {
            let fps = options.fps.ok_or_else(|| FootageError::FpsRequired {
                path: path.to_path_buf(),
            })?;
            let folder = ImageFolder::open(path)?;
            let size = folder.frame_size();
            (Kind::Images(folder), size, fps)
        } else {
            let video = Video::open(path, &options.ffmpeg_program, &options.ffprobe_program)?;
            let probe = *video.probe();
            let fps = options
                .fps
                .or(probe.fps)
                .ok_or_else(|| FootageError::VideoFpsUnknown {
                    video: path.to_path_buf(),
                })?;
            (Kind::Video(video), (probe.width_px, probe.height_px), fps)
        };
        let pixels = u64::from(width_px) * u64::from(height_px);
        if pixels > MAX_FRAME_PIXELS {
            return Err(FootageError::FrameTooLarge {
                path: path.to_path_buf(),
                width_px: u64::from(width_px),
                height_px: u64::from(height_px),
                max_pixels: MAX_FRAME_PIXELS,
            });
        }
        Ok(Self {
            path: path.to_path_buf(),
            kind,
            width_px,
            height_px,
            fps,
            exposure_s: options.exposure_s,
            next_index: 0,
            now_s: 0.0,
        })
    }

    /// The folder or video file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The frame rate the timing follows, frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// How many frames there are, when known before reading them: always
    /// for images, for a video when its container records it.
    pub fn frame_count(&self) -> Option<u64> {
        match &self.kind {
            Kind::Images(folder) => Some(folder.len() as u64),
            Kind::Video(video) => video.probe().frames,
        }
    }

    /// Frames handed out so far.
    pub fn frames_read(&self) -> u64 {
        self.next_index
    }

    /// Writes the next frame, pixels and timing, into `frame` (which must be
    /// [`FrameSource::frame_size`]); `Ok(false)` after the last. The typed
    /// errors of [`FrameSource::next_frame`]: a corrupt or differently
    /// sized image, a failed or cut-off video decode, a wrong buffer.
    pub fn read_frame(&mut self, frame: &mut Frame) -> Result<bool, FootageError> {
        if (frame.width_px, frame.height_px) != (self.width_px, self.height_px)
            || frame.pixels.len() != self.width_px as usize * self.height_px as usize
        {
            return Err(FootageError::BufferSize {
                got_width_px: frame.width_px,
                got_height_px: frame.height_px,
                want_width_px: self.width_px,
                want_height_px: self.height_px,
            });
        }
        let read = match &mut self.kind {
            Kind::Images(folder) => folder.read_into(&mut frame.pixels)?,
            Kind::Video(video) => video.read_into(&mut frame.pixels)?,
        };
        if !read {
            return Ok(false);
        }
        let index = self.next_index;
        // From the index, not accumulated, so long footage does not drift.
        let capture_time_s = index as f64 / self.fps;
        frame.index = index;
        frame.capture_time_s = capture_time_s;
        frame.exposure_s = self.exposure_s;
        frame.available_time_s = capture_time_s;
        self.next_index += 1;
        self.now_s = capture_time_s;
        Ok(true)
    }
}

impl FrameSource for FootageSource {
    fn frame_size(&self) -> (u32, u32) {
        (self.width_px, self.height_px)
    }

    /// [`FootageSource::read_frame`] in the loop's terms: the end is
    /// [`HalError::EndOfStream`], a wrong buffer [`HalError::FrameSize`],
    /// anything else [`HalError::Device`] with the footage error's message.
    fn next_frame(&mut self, frame: &mut Frame) -> Result<(), HalError> {
        match self.read_frame(frame) {
            Ok(true) => Ok(()),
            Ok(false) => Err(HalError::EndOfStream {
                source_name: format!("footage {}", self.path.display()),
            }),
            Err(FootageError::BufferSize {
                got_width_px,
                got_height_px,
                want_width_px,
                want_height_px,
            }) => Err(HalError::FrameSize {
                got_width: got_width_px,
                got_height: got_height_px,
                want_width: want_width_px,
                want_height: want_height_px,
            }),
            Err(e) => Err(HalError::Device {
                device: format!("footage {}", self.path.display()),
                message: e.to_string(),
            }),
        }
    }
}

/// The footage's clock: the time the last frame handed out became
/// available (0 before the first), as a camera's loop would see it.
impl Clock for FootageSource {
    fn now_s(&self) -> f64 {
        self.now_s
    }
}
