//! One chunk's contents: decompressing it into a reused buffer, checking it
//! against its checksum, and walking the records inside it.
//!
//! Everything here takes bytes that may be damaged: a length past the end, a
//! zstd stream that does not decode, a checksum that does not match, a
//! record that does not parse all come back as a reason (`String`) naming
//! what failed, never a panic. Only the record kinds walkertrack writes
//! inside chunks (schemas, channels, messages) are parsed; anything else is
//! handed on unparsed, so a record kind whose parser trusts its input is
//! never given damaged bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};

use mcap::records::{op, Record};

/// A compressed chunk of messages and where its contents lie.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkEntry {
    /// File offset of the chunk record (its opcode byte).
    pub offset: u64,
    /// File offset of the chunk's compressed records.
    pub records_offset: u64,
    pub records_len: u64,
    pub uncompressed_len: u64,
    /// CRC-32 of the uncompressed records; 0 when the writer did not compute one.
    pub uncompressed_crc: u32,
    pub compression: String,
    pub message_start_ns: u64,
    pub message_end_ns: u64,
    /// Per channel, the log times of its messages in this chunk, from the
    /// message indexes that follow the chunk (`None` if they were cut off
    /// or damaged).
    pub index: Option<BTreeMap<u16, Vec<u64>>>,
    /// The chunk was found despite damage around it (its length field, or
    /// by searching forward for it): it is used only once its checksum has
    /// confirmed it, and the scan has already done so.
    pub confirmed: bool,
}

impl ChunkEntry {
    /// Offset just past the chunk record.
    pub fn end(&self) -> u64 {
        self.records_offset + self.records_len
    }
}

/// The largest chunk walkertrack writes is 4 MiB uncompressed; anything
/// beyond this is a damaged size, not a chunk to allocate for.
pub const MAX_CHUNK_BYTES: u64 = 1 << 30;

/// Schemas, channels and message times found inside one chunk.
#[derive(Debug, Clone, Default)]
pub struct ChunkContents {
    /// Per channel, each message's log time and sequence number, in order.
    pub messages: BTreeMap<u16, Vec<(u64, u32)>>,
    pub channels: Vec<mcap::records::Channel>,
    /// Schema id -> name, encoding, data.
    pub schemas: BTreeMap<u16, SchemaData>,
}

/// A schema as the file holds it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemaData {
    pub name: String,
    pub encoding: String,
    pub data: Vec<u8>,
}

impl ChunkContents {
    /// Per channel, the log times only (as a message index gives them).
    pub fn times(&self) -> BTreeMap<u16, Vec<u64>> {
        self.messages
            .iter()
            .map(|(&channel, messages)| (channel, messages.iter().map(|&(t, _)| t).collect()))
            .collect()
    }
}

/// Decompresses chunks into a reused buffer.
#[derive(Default)]
pub struct ChunkDecoder {
    compressed: Vec<u8>,
    records: Vec<u8>,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

impl ChunkDecoder {
    /// The chunk's records, decompressed and checked against its CRC.
    pub fn records(&mut self, file: &mut File, chunk: &ChunkEntry) -> Result<RecordIter<'_>, String> {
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

    /// Decompresses and checks the chunk, and lists what it holds. Any
    /// record inside that does not parse makes the whole chunk unusable:
    /// its checksum passed, so the damage predates the checksum.
    pub fn contents(&mut self, file: &mut File, chunk: &ChunkEntry) -> Result<ChunkContents, String> {
        let mut contents = ChunkContents::default();
        for record in self.records(file, chunk)? {
            match record? {
                Record::Message { header, .. } => contents
                    .messages
                    .entry(header.channel_id)
                    .or_default()
                    .push((header.log_time, header.sequence)),
                Record::Channel(channel) => contents.channels.push(channel),
                Record::Schema { header, data } => {
                    contents.schemas.insert(
                        header.id,
                        SchemaData {
                            name: header.name,
                            encoding: header.encoding,
                            data: data.into_owned(),
                        },
                    );
                }
                _ => {}
            }
        }
        Ok(contents)
    }
}

/// The records inside a decompressed chunk.
pub struct RecordIter<'a> {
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
                match opcode {
                    op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                        mcap::parse_record(opcode, body).map_err(|e| e.to_string())
                    }
                    _ => Ok(Record::Unknown {
                        opcode,
                        data: std::borrow::Cow::Borrowed(body),
                    }),
                }
            }
            Err(message) => {
                self.at = self.bytes.len();
                Err(message)
            }
        })
    }
}
