//! Where the reconstruction reads its frames: the seam between the pipeline
//! and the files. A [`FrameStore`] gives frames by position, each with what
//! was recorded beside it (encoder readings, the real-time tracker's state,
//! the truth); the pipeline consumes it and does not know whether it is a
//! walkertrack recording ([`recording::Recording`]) or a folder of images
//! read directly ([`ImageFootage`], no import: each image is decoded where
//! it is needed, which costs less than writing and re-reading a compressed
//! recording).
//!
//! After the first pass the pipeline needs only pixels; [`Pixels`] serves
//! them from memory when the first pass kept them (within
//! `ReconstructParams::memory_budget_mb`), else from the store again.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use footage::ImageFolder;
use hal::Frame;
use recording::{Calibration, RecordedFrame, Recording};

use crate::ReconstructError;

/// Frames by position, with their calibration.
pub trait FrameStore: Sync {
    /// The file or folder, for messages.
    fn path(&self) -> &Path;
    /// The camera calibration the frames were recorded with.
    fn calibration(&self) -> Calibration;
    /// Number of frames, positions `0..frame_count()`.
    fn frame_count(&self) -> usize;
    /// A reader for random access; one per thread.
    fn reader(&self) -> Result<Box<dyn FrameRead + '_>, ReconstructError>;
    /// The run's set-up as its recording says it
    /// (`recording::RunMetadata::setup`: the source, the start, the
    /// `[experiment]` record, the PID gains, the tracker's settings), which
    /// the reconstruction's summary carries as `run`; `None` for footage.
    fn setup(&self) -> Option<serde_json::Value> {
        None
    }
}

/// Random access to a [`FrameStore`]'s frames.
pub trait FrameRead {
    /// The frame at `position` (zero-based), pixels and metadata.
    fn frame(&mut self, position: usize) -> Result<RecordedFrame, ReconstructError>;
}

impl FrameStore for Recording {
    fn path(&self) -> &Path {
        Recording::path(self)
    }

    fn calibration(&self) -> Calibration {
        *Recording::calibration(self)
    }

    fn frame_count(&self) -> usize {
        Recording::frame_count(self)
    }

    fn reader(&self) -> Result<Box<dyn FrameRead + '_>, ReconstructError> {
        Ok(Box::new(Recording::reader(self)?))
    }

    fn setup(&self) -> Option<serde_json::Value> {
        Some(self.metadata().setup())
    }
}

impl FrameRead for recording::FrameReader<'_> {
    fn frame(&mut self, position: usize) -> Result<RecordedFrame, ReconstructError> {
        Ok(recording::FrameReader::frame(self, position)?)
    }
}

/// A folder of images (PNG, JPEG) read by position: frame `k` is the `k`-th
/// image in natural order of the names, captured at `k / fps`.
pub struct ImageFootage {
    images: ImageFolder,
    calibration: Calibration,
    fps: f64,
    exposure_s: f64,
}

impl ImageFootage {
    /// Opens `dir` (its first image's header only) with the scale and the
    /// frame rate the user gives; both are checked.
    pub fn open(dir: &Path, m_per_px: f64, fps: f64) -> Result<Self, ReconstructError> {
        let options = footage::SourceOptions {
            fps: Some(fps),
            ..Default::default()
        };
        options.validate()?;
        let images = ImageFolder::open(dir)?;
        let (width_px, height_px) = images.frame_size();
        let calibration = footage::footage_calibration(width_px, height_px, m_per_px, fps)?;
        Ok(Self {
            images,
            calibration,
            fps,
            exposure_s: options.exposure_s,
        })
    }
}

impl FrameStore for ImageFootage {
    fn path(&self) -> &Path {
        self.images.dir()
    }

    fn calibration(&self) -> Calibration {
        self.calibration
    }

    fn frame_count(&self) -> usize {
        self.images.len()
    }

    fn reader(&self) -> Result<Box<dyn FrameRead + '_>, ReconstructError> {
        Ok(Box::new(ImageReader {
            footage: self,
            scratch: Vec::new(),
        }))
    }
}

struct ImageReader<'a> {
    footage: &'a ImageFootage,
    scratch: Vec<u8>,
}

impl FrameRead for ImageReader<'_> {
    fn frame(&mut self, position: usize) -> Result<RecordedFrame, ReconstructError> {
        let (width_px, height_px) = self.footage.images.frame_size();
        let mut frame = Frame::new(width_px, height_px);
        self.footage
            .images
            .read_at(position, &mut self.scratch, &mut frame.pixels)?;
        // From the index, not accumulated, so long footage does not drift.
        let capture_time_s = position as f64 / self.footage.fps;
        frame.index = position as u64;
        frame.capture_time_s = capture_time_s;
        frame.exposure_s = self.footage.exposure_s;
        frame.available_time_s = capture_time_s;
        Ok(RecordedFrame {
            position,
            frame,
            encoders: Vec::new(),
            commands: Vec::new(),
            tracker: None,
            truth: None,
            events: Vec::new(),
        })
    }
}

/// The pixels of frames by position, for the passes after the first.
pub(crate) enum Pixels<'a> {
    /// Kept by the first pass.
    Memory(&'a [Arc<Vec<u8>>]),
    /// Read again.
    Store {
        reader: Box<dyn FrameRead + 'a>,
        path: PathBuf,
        width_px: u32,
        height_px: u32,
    },
}

impl<'a> Pixels<'a> {
    pub fn new(
        store: &'a dyn FrameStore,
        kept: Option<&'a [Arc<Vec<u8>>]>,
    ) -> Result<Self, ReconstructError> {
        Ok(match kept {
            Some(kept) => Pixels::Memory(kept),
            None => {
                let calibration = store.calibration();
                Pixels::Store {
                    reader: store.reader()?,
                    path: store.path().to_path_buf(),
                    width_px: calibration.width_px,
                    height_px: calibration.height_px,
                }
            }
        })
    }

    /// Frame `position`'s pixels, checked to be of the calibration's size.
    pub fn get(&mut self, position: usize) -> Result<Arc<Vec<u8>>, ReconstructError> {
        match self {
            Pixels::Memory(kept) => kept
                .get(position)
                .cloned()
                .ok_or(ReconstructError::InvalidParameter {
                    name: "frame position",
                    message: format!("{position} is past the last frame"),
                }),
            Pixels::Store {
                reader,
                path,
                width_px,
                height_px,
            } => {
                let frame = reader.frame(position)?.frame;
                if (frame.width_px, frame.height_px) != (*width_px, *height_px)
                    || frame.pixels.len() != *width_px as usize * *height_px as usize
                {
                    return Err(ReconstructError::FrameSize {
                        path: path.clone(),
                        position,
                        width_px: frame.width_px,
                        height_px: frame.height_px,
                        want_width_px: *width_px,
                        want_height_px: *height_px,
                    });
                }
                Ok(Arc::new(frame.pixels))
            }
        }
    }
}
