//! Reading a recording: its metadata, its frames with their ticks, commands,
//! tracker state and truth, in time order or by position, whole or cut off.
//!
//! [`Recording::open`] scans the file (`crate::scan`) and decompresses only
//! the first chunk (the channels) and any chunk whose message indexes were
//! lost, so it is fast whatever the file's length. A frame's *position* is
//! its ordinal in the file, `0..frame_count()`; its *index* is the source's
//! sequence number, which skips where the source dropped frames.
//! [`FrameReader`] gives random access (one per thread for parallel work;
//! it caches the last chunk it decompressed); [`Recording::frames`] iterates.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use hal::Frame;
use mcap::records::Record;
use robot::EncoderReading;

use crate::channels::{self, METADATA_NAME};
use crate::messages::{
    Calibration, CommandRecord, EncoderRecord, EventRecord, FrameInfo, PoseRecord, RunMetadata, TrackerState,
    TruthRecord, FORMAT_VERSION,
};
use crate::scan::{scan, ChunkEntry};
use crate::{protobuf, RecordingError};

/// One channel of the file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub schema_name: String,
    pub message_encoding: String,
    /// Messages in the recovered chunks.
    pub messages: u64,
}

/// How much of the file could be used.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Recovery {
    /// The file lacks its proper end (it was cut off, or damaged).
    pub truncated: bool,
    pub file_bytes: u64,
    /// Bytes up to the end of the last whole record.
    pub recovered_bytes: u64,
    pub recovered_chunks: usize,
    pub recovered_frames: usize,
    /// Where and why reading stopped early.
    pub problem: Option<String>,
}

/// Where a recovered chunk ends in the file and which frames it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkSpan {
    /// Offset just past the chunk record.
    pub end_byte: u64,
    pub first_position: usize,
    pub frames: usize,
}

/// One frame and everything recorded with it.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedFrame {
    /// Ordinal of the frame in the file.
    pub position: usize,
    /// Pixels and timing.
    pub frame: Frame,
    /// Encoder readings recorded since the previous frame, in order.
    pub encoders: Vec<EncoderReading>,
    /// Wheel commands recorded since the previous frame, in order.
    pub commands: Vec<CommandRecord>,
    pub tracker: Option<TrackerState>,
    pub truth: Option<TruthRecord>,
    /// Events recorded since the previous frame (or, for the last frame,
    /// also those after it).
    pub events: Vec<EventRecord>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Image,
    FrameInfo,
    Encoders,
    Command,
    Tracker,
    Truth,
    Event,
    Other,
}

/// A recording opened for reading.
#[derive(Debug, Clone)]
pub struct Recording {
    path: PathBuf,
    metadata: RunMetadata,
    channels: BTreeMap<u16, ChannelInfo>,
    chunks: Vec<ChunkEntry>,
    /// Position of each chunk's first frame; one more entry, the total.
    chunk_first_frame: Vec<usize>,
    /// Capture time of every frame, ns (the image messages' log times).
    frame_times_ns: Vec<u64>,
    recovery: Recovery,
}

impl Recording {
    /// Opens `path`, recovering what a cut-off file holds.
    pub fn open(path: &Path) -> Result<Self, RecordingError> {
        let scan = scan(path)?;
        let not_ours = |reason: &str| RecordingError::NotWalkertrack {
            path: path.to_path_buf(),
            reason: reason.to_string(),
        };
        let raw_metadata = scan
            .metadata
            .get(METADATA_NAME)
            .ok_or_else(|| not_ours("it has no `walkertrack` metadata record"))?;
        let metadata = parse_metadata(path, raw_metadata)?;
        let mut recording = Self {
            path: path.to_path_buf(),
            metadata,
            channels: BTreeMap::new(),
            chunks: Vec::new(),
            chunk_first_frame: vec![0],
            frame_times_ns: Vec::new(),
            recovery: Recovery {
                truncated: !scan.complete,
                file_bytes: scan.file_bytes,
                recovered_bytes: scan.recovered_bytes,
                recovered_chunks: 0,
                recovered_frames: 0,
                problem: scan.problem.clone(),
            },
        };
        let mut file = open_file(path)?;
        let mut decoder = ChunkDecoder::default();
        for (i, chunk) in scan.chunks.into_iter().enumerate() {
            let needs_decoding = i == 0 || recording.channels.is_empty() || chunk.index.is_none();
            let counts = if needs_decoding {
                match decoder.records(&mut file, &chunk) {
                    Ok(records) => recording.count_records(records),
                    Err(reason) => {
                        recording.recovery.truncated = true;
                        recording.recovery.problem = Some(format!(
                            "chunk at byte {} is damaged ({reason}); frames after it are lost",
                            chunk.records_offset
                        ));
                        break;
                    }
                }
            } else {
                chunk.index.clone().unwrap_or_default()
            };
            let image_id = recording.channel_id(channels::IMAGE.topic);
            for (channel, times) in &counts {
                if let Some(info) = recording.channels.get_mut(channel) {
                    info.messages += times.len() as u64;
                }
                if Some(*channel) == image_id {
                    recording.frame_times_ns.extend_from_slice(times);
                }
            }
            recording.chunks.push(chunk);
            recording.chunk_first_frame.push(recording.frame_times_ns.len());
        }
        if recording.channel_id(channels::IMAGE.topic).is_none() {
            return Err(not_ours("it has no /camera/image channel"));
        }
        recording.recovery.recovered_chunks = recording.chunks.len();
        recording.recovery.recovered_frames = recording.frame_times_ns.len();
        Ok(recording)
    }

    /// Registers the channels of a decompressed chunk and counts its messages.
    fn count_records(&mut self, records: RecordIter<'_>) -> BTreeMap<u16, Vec<u64>> {
        let mut counts: BTreeMap<u16, Vec<u64>> = BTreeMap::new();
        for record in records.flatten() {
            match record {
                Record::Channel(channel) => {
                    self.channels.entry(channel.id).or_insert_with(|| ChannelInfo {
                        id: channel.id,
                        topic: channel.topic.clone(),
                        schema_name: String::new(),
                        message_encoding: channel.message_encoding.clone(),
                        messages: 0,
                    });
                    if let Some(schema) = channels::ALL.iter().find(|s| s.topic == channel.topic) {
                        if let Some(info) = self.channels.get_mut(&channel.id) {
                            info.schema_name = schema.schema_name.to_string();
                        }
                    }
                }
                Record::Message { header, .. } => {
                    counts.entry(header.channel_id).or_default().push(header.log_time)
                }
                _ => {}
            }
        }
        counts
    }

    fn channel_id(&self, topic: &str) -> Option<u16> {
        self.channels.values().find(|c| c.topic == topic).map(|c| c.id)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn metadata(&self) -> &RunMetadata {
        &self.metadata
    }

    pub fn calibration(&self) -> &Calibration {
        &self.metadata.calibration
    }

    pub fn channels(&self) -> impl Iterator<Item = &ChannelInfo> {
        self.channels.values()
    }

    pub fn recovery(&self) -> &Recovery {
        &self.recovery
    }

    /// The recovered chunks, in file order.
    pub fn chunk_spans(&self) -> Vec<ChunkSpan> {
        self.chunks
            .iter()
            .zip(self.chunk_first_frame.windows(2))
            .map(|(chunk, first)| ChunkSpan {
                end_byte: chunk.records_offset + chunk.records_len,
                first_position: first[0],
                frames: first[1] - first[0],
            })
            .collect()
    }

    /// Frames recovered.
    pub fn frame_count(&self) -> usize {
        self.frame_times_ns.len()
    }

    /// Capture time (exposure start) of the frame at `position`, seconds.
    pub fn frame_time_s(&self, position: usize) -> Option<f64> {
        self.frame_times_ns.get(position).map(|&ns| ns as f64 * 1e-9)
    }

    /// A reader for random access; make one per thread.
    pub fn reader(&self) -> Result<FrameReader<'_>, RecordingError> {
        Ok(FrameReader {
            recording: self,
            file: open_file(&self.path)?,
            decoder: ChunkDecoder::default(),
            cached_chunk: None,
            cached: Vec::new(),
        })
    }

    /// Every frame in time order.
    pub fn frames(&self) -> Result<Frames<'_>, RecordingError> {
        Ok(Frames {
            reader: self.reader()?,
            position: 0,
        })
    }

    fn kinds(&self) -> BTreeMap<u16, Kind> {
        let kind_of = |topic: &str| match topic {
            t if t == channels::IMAGE.topic => Kind::Image,
            t if t == channels::FRAME_INFO.topic => Kind::FrameInfo,
            t if t == channels::ENCODERS.topic => Kind::Encoders,
            t if t == channels::COMMAND.topic => Kind::Command,
            t if t == channels::TRACKER.topic => Kind::Tracker,
            t if t == channels::TRUTH.topic => Kind::Truth,
            t if t == channels::EVENTS.topic => Kind::Event,
            _ => Kind::Other,
        };
        self.channels
            .iter()
            .map(|(&id, c)| (id, kind_of(&c.topic)))
            .collect()
    }
}

/// Random access to the frames of a [`Recording`].
pub struct FrameReader<'r> {
    recording: &'r Recording,
    file: File,
    decoder: ChunkDecoder,
    cached_chunk: Option<usize>,
    cached: Vec<RecordedFrame>,
}

impl FrameReader<'_> {
    /// The frame at `position` (0-based ordinal in the file).
    pub fn frame(&mut self, position: usize) -> Result<RecordedFrame, RecordingError> {
        let recording = self.recording;
        let frames = recording.frame_count();
        if position >= frames {
            return Err(RecordingError::NoSuchFrame {
                path: recording.path.clone(),
                position,
                frames,
            });
        }
        // The chunk whose first frame is the last one at or before `position`.
        let chunk = recording
            .chunk_first_frame
            .partition_point(|&first| first <= position)
            - 1;
        if self.cached_chunk != Some(chunk) {
            self.load(chunk)?;
        }
        let offset = position - recording.chunk_first_frame[chunk];
        self.cached
            .get(offset)
            .cloned()
            .ok_or_else(|| RecordingError::BadMessage {
                path: recording.path.clone(),
                frame: position as u64,
                topic: channels::IMAGE.topic.to_string(),
                message: "the chunk holds fewer frames than its index says".to_string(),
            })
    }

    fn load(&mut self, chunk_i: usize) -> Result<(), RecordingError> {
        let recording = self.recording;
        let chunk = &recording.chunks[chunk_i];
        let first = recording.chunk_first_frame[chunk_i];
        self.cached_chunk = None;
        self.cached.clear();
        let bad = |frame: usize, topic: &str, message: String| RecordingError::BadMessage {
            path: recording.path.clone(),
            frame: frame as u64,
            topic: topic.to_string(),
            message,
        };
        let records = self
            .decoder
            .records(&mut self.file, chunk)
            .map_err(|reason| bad(first, "chunk", reason))?;
        let kinds = recording.kinds();
        let mut pending_encoders = Vec::new();
        let mut pending_commands = Vec::new();
        let mut pending_events = Vec::new();
        for record in records {
            let record = record.map_err(|reason| bad(first + self.cached.len(), "chunk", reason))?;
            let Record::Message { header, data } = record else {
                continue;
            };
            let kind = kinds.get(&header.channel_id).copied().unwrap_or(Kind::Other);
            let position = first + self.cached.len();
            let topic = recording
                .channels
                .get(&header.channel_id)
                .map(|c| c.topic.as_str())
                .unwrap_or("?");
            let json_error = |e: serde_json::Error| bad(position.saturating_sub(1), topic, e.to_string());
            match kind {
                Kind::Image => {
                    let frame = decode_image(&data, header.sequence, header.log_time, header.publish_time)
                        .map_err(|message| bad(position, topic, message))?;
                    self.cached.push(RecordedFrame {
                        position,
                        frame,
                        encoders: std::mem::take(&mut pending_encoders),
                        commands: std::mem::take(&mut pending_commands),
                        tracker: None,
                        truth: None,
                        events: std::mem::take(&mut pending_events),
                    });
                }
                Kind::FrameInfo => {
                    let info: FrameInfo = serde_json::from_slice(&data).map_err(json_error)?;
                    if let Some(current) = self.cached.last_mut() {
                        current.frame.index = info.frame;
                        current.frame.capture_time_s = info.capture_time_s;
                        current.frame.exposure_s = info.exposure_s;
                        current.frame.available_time_s = info.available_time_s;
                    }
                }
                Kind::Encoders => {
                    let reading: EncoderRecord = serde_json::from_slice(&data).map_err(json_error)?;
                    match self.cached.last_mut() {
                        Some(current) => current.encoders.push(reading.into()),
                        None => pending_encoders.push(reading.into()),
                    }
                }
                Kind::Command => {
                    let command: CommandRecord = serde_json::from_slice(&data).map_err(json_error)?;
                    match self.cached.last_mut() {
                        Some(current) => current.commands.push(command),
                        None => pending_commands.push(command),
                    }
                }
                Kind::Tracker => {
                    let state: TrackerState = serde_json::from_slice(&data).map_err(json_error)?;
                    if let Some(current) = self.cached.last_mut() {
                        current.tracker = Some(state);
                    }
                }
                Kind::Truth => {
                    let truth: TruthRecord = serde_json::from_slice(&data).map_err(json_error)?;
                    if let Some(current) = self.cached.last_mut() {
                        current.truth = Some(truth);
                    }
                }
                Kind::Event => {
                    let event: EventRecord = serde_json::from_slice(&data).map_err(json_error)?;
                    match self.cached.last_mut() {
                        Some(current) => current.events.push(event),
                        None => pending_events.push(event),
                    }
                }
                Kind::Other => {}
            }
        }
        self.cached_chunk = Some(chunk_i);
        Ok(())
    }
}

/// Frames in time order; see [`Recording::frames`].
pub struct Frames<'r> {
    reader: FrameReader<'r>,
    position: usize,
}

impl Iterator for Frames<'_> {
    type Item = Result<RecordedFrame, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.position >= self.reader.recording.frame_count() {
            return None;
        }
        let frame = self.reader.frame(self.position);
        // After an error, skip the rest of the damaged chunk's frames rather
        // than fail on each of them.
        self.position = match &frame {
            Ok(_) => self.position + 1,
            Err(_) => {
                let starts = &self.reader.recording.chunk_first_frame;
                let next = starts.partition_point(|&first| first <= self.position);
                starts.get(next).copied().unwrap_or(usize::MAX)
            }
        };
        Some(frame)
    }
}

fn decode_image(data: &[u8], sequence: u32, log_time: u64, publish_time: u64) -> Result<Frame, String> {
    let image = protobuf::decode_raw_image(data).map_err(|e| format!("bad RawImage: {}", e.0))?;
    if image.encoding != b"mono8" {
        return Err(format!(
            "image encoding is `{}`, walkertrack records mono8",
            String::from_utf8_lossy(image.encoding)
        ));
    }
    let expected = image.width as usize * image.height as usize;
    if image.data.len() != expected || image.step != image.width {
        return Err(format!(
            "{}x{} image with step {} has {} bytes of pixels",
            image.width,
            image.height,
            image.step,
            image.data.len()
        ));
    }
    Ok(Frame {
        index: u64::from(sequence),
        capture_time_s: log_time as f64 * 1e-9,
        exposure_s: 0.0,
        available_time_s: publish_time as f64 * 1e-9,
        width_px: image.width,
        height_px: image.height,
        pixels: image.data.to_vec(),
    })
}

fn open_file(path: &Path) -> Result<File, RecordingError> {
    File::open(path).map_err(|source| RecordingError::Io {
        path: path.to_path_buf(),
        action: "opening the recording",
        source,
    })
}

fn parse_metadata(path: &Path, raw: &BTreeMap<String, String>) -> Result<RunMetadata, RecordingError> {
    let bad = |key: &str, why: String| RecordingError::NotWalkertrack {
        path: path.to_path_buf(),
        reason: format!("metadata `{key}`: {why}"),
    };
    let get = |key: &str| {
        raw.get(key)
            .cloned()
            .ok_or_else(|| bad(key, "missing".to_string()))
    };
    let format_version: u32 = get("format_version")?
        .parse()
        .map_err(|e| bad("format_version", format!("{e}")))?;
    if format_version > FORMAT_VERSION {
        return Err(RecordingError::NewerFormat {
            path: path.to_path_buf(),
            found: format_version,
            supported: FORMAT_VERSION,
        });
    }
    let seed = match get("seed")?.as_str() {
        "" => None,
        s => Some(s.parse().map_err(|e| bad("seed", format!("{e}")))?),
    };
    let calibration: Calibration =
        serde_json::from_str(&get("calibration")?).map_err(|e| bad("calibration", e.to_string()))?;
    let start_pose: Option<PoseRecord> = match raw.get("start_pose").map(String::as_str) {
        None | Some("") => None,
        Some(s) => Some(serde_json::from_str(s).map_err(|e| bad("start_pose", e.to_string()))?),
    };
    Ok(RunMetadata {
        format_version,
        software_version: get("software_version")?,
        source: get("source")?,
        seed,
        calibration,
        scenario_toml: raw.get("scenario_toml").cloned().unwrap_or_default(),
        tracker_config_json: raw.get("tracker_config_json").cloned().unwrap_or_default(),
        start_pose,
    })
}

/// Decompresses chunks into a reused buffer.
#[derive(Default)]
struct ChunkDecoder {
    compressed: Vec<u8>,
    records: Vec<u8>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    fn records(&mut self, file: &mut File, chunk: &ChunkEntry) -> Result<RecordIter<'_>, String> {
        const MAX_CHUNK_BYTES: u64 = 1 << 30;
        if chunk.records_len > MAX_CHUNK_BYTES || chunk.uncompressed_len > MAX_CHUNK_BYTES {
            return Err(format!(
                "a chunk of {} bytes ({} uncompressed) is beyond what walkertrack writes",
                chunk.records_len, chunk.uncompressed_len
            ));
        }
        self.compressed.resize(chunk.records_len as usize, 0);
        file.seek(SeekFrom::Start(chunk.records_offset))
            .map_err(|e| e.to_string())?;
        file.read_exact(&mut self.compressed).map_err(|e| e.to_string())?;
        match chunk.compression.as_str() {
            "" => std::mem::swap(&mut self.records, &mut self.compressed),
            "zstd" => {
                self.records.clear();
                self.records.reserve(chunk.uncompressed_len as usize);
                let zstd = match &mut self.zstd {
                    Some(zstd) => zstd,
                    None => self
                        .zstd
                        .insert(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?),
                };
                zstd.decompress_to_buffer(&self.compressed[..], &mut self.records)
                    .map_err(|e| format!("zstd: {e}"))?;
            }
            other => {
                return Err(format!(
                    "chunk compressed with `{other}`, which walkertrack does not read"
                ))
            }
        }
        if self.records.len() as u64 != chunk.uncompressed_len {
            return Err(format!(
                "decompressed to {} bytes, the chunk says {}",
                self.records.len(),
                chunk.uncompressed_len
            ));
        }
        if chunk.uncompressed_crc != 0 && crc32fast::hash(&self.records) != chunk.uncompressed_crc {
            return Err("its checksum does not match".to_string());
        }
        Ok(RecordIter {
            bytes: &self.records,
            at: 0,
        })
    }
}

/// The records inside a decompressed chunk.
struct RecordIter<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Iterator for RecordIter<'a> {
    type Item = Result<Record<'a>, String>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.at >= self.bytes.len() {
            return None;
        }
        let head = self.bytes.get(self.at..self.at + 9);
        let parsed = head
            .and_then(|head| {
                let length = usize::try_from(u64::from_le_bytes(head[1..9].try_into().ok()?)).ok()?;
                let body_at = self.at + 9;
                let body = self.bytes.get(body_at..body_at.checked_add(length)?)?;
                Some((head[0], body, body_at + length))
            })
            .ok_or_else(|| format!("record at offset {} of the chunk runs past its end", self.at));
        Some(match parsed {
            Ok((opcode, body, end)) => {
                self.at = end;
                mcap::parse_record(opcode, body).map_err(|e| e.to_string())
            }
            Err(message) => {
                self.at = self.bytes.len();
                Err(message)
            }
        })
    }
}
