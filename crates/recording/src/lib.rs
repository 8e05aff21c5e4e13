//! The recording of a run: every frame, encoder reading, command, tracker
//! decision and (in simulation) ground truth, in one MCAP file that Foxglove,
//! ROS 2 and the official MCAP readers open, that holds what offline
//! processing needs (the calibration, scenario, configuration, version and
//! seed), and that stays readable up to its last complete chunk when the run
//! is cut off at any byte.
//!
//! - [`RecordingWriter`] writes (`writer`); [`Recording`] reads, in order or by
//!   position (`reader`); `scan` finds the structure of whole or cut files;
//!   [`Inspection`] summarises one.
//! - `channels` lists the topics; `messages` the walkertrack message types;
//!   `protobuf` encodes the Foxglove messages. `docs/recording.md` is the
//!   user's description of the format.

pub mod channels;
mod error;
mod inspect;
pub mod messages;
pub mod protobuf;
mod reader;
mod scan;
mod writer;

pub use channels::METADATA_NAME;
pub use error::RecordingError;
pub use inspect::{Gap, Inspection};
pub use messages::{
    Calibration, CommandRecord, DetectionRecord, EncoderRecord, EventRecord, FrameInfo, PoseRecord,
    RoiRecord, RunMetadata, TrackerState, TruthRecord, FORMAT_VERSION,
};
pub use reader::{ChannelInfo, ChunkSpan, FrameReader, Frames, RecordedFrame, Recording, Recovery};
pub use writer::{time_ns, RecordingWriter, Sink, WriteSummary, WriterOptions};
