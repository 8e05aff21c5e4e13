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
                // Checked: a damaged size must be an error, not an abort.
                self.records
                    .try_reserve_exact(chunk.uncompressed_len as usize)
                    .map_err(|_| {
                        format!(
                            "{} bytes uncompressed cannot be allocated",
                            chunk.uncompressed_len
                        )
                    })?;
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
                    op::SCHEMA | op::CHANNEL | op::MESSAGE => parse_record(opcode, body),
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

/// `mcap::parse_record`, after checking that every length inside the body
/// (strings, maps, arrays) fits in it. The parser reserves a string's
/// claimed length before reading it, so a damaged length of 2 GB in a
/// 100-byte record would otherwise allocate 2 GB (or abort).
pub fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    lengths_fit(opcode, body).map_err(|what| format!("a {what} runs past the end of its record"))?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// Walks the layout of the record kinds walkertrack parses; `Err` names the
/// field whose length does not fit.
fn lengths_fit(opcode: u8, body: &[u8]) -> Result<(), &'static str> {
    let mut at = Fields { body, at: 0 };
    match opcode {
        op::HEADER => {
            at.string()?;
            at.string()?;
        }
        op::SCHEMA => {
            at.skip(2)?;
            at.string()?;
            at.string()?;
            at.string()?; // the data: u32 length + bytes, as a string is
        }
        op::CHANNEL => {
            at.skip(4)?;
            at.string()?;
            at.string()?;
            at.string_map()?;
        }
        op::METADATA => {
            at.string()?;
            at.string_map()?;
        }
        op::METADATA_INDEX => {
            at.skip(16)?;
            at.string()?;
        }
        op::CHUNK_INDEX => {
            at.skip(32)?;
            at.sized(|_| Ok(()))?; // message index offsets
            at.skip(8)?;
            at.string()?;
        }
        // Fixed fields, or arrays read entry by entry without reserving.
        _ => {}
    }
    Ok(())
}

/// A cursor over a record body that checks each length prefix.
struct Fields<'a> {
    body: &'a [u8],
    at: usize,
}

impl Fields<'_> {
    fn skip(&mut self, n: usize) -> Result<(), &'static str> {
        self.at = self
            .at
            .checked_add(n)
            .filter(|&end| end <= self.body.len())
            .ok_or("field")?;
        Ok(())
    }

    fn u32(&mut self) -> Result<usize, &'static str> {
        let bytes = self.body.get(self.at..self.at + 4).ok_or("length")?;
        self.at += 4;
        Ok(u32::from_le_bytes(bytes.try_into().map_err(|_| "length")?) as usize)
    }

    fn string(&mut self) -> Result<(), &'static str> {
        let len = self.u32()?;
        self.skip(len).map_err(|_| "string")
    }

    /// A u32 byte length, then `inside` over exactly those bytes.
    fn sized(
        &mut self,
        inside: impl FnOnce(&mut Fields<'_>) -> Result<(), &'static str>,
    ) -> Result<(), &'static str> {
        let len = self.u32()?;
        let start = self.at;
        self.skip(len).map_err(|_| "map")?;
        let mut inner = Fields {
            body: &self.body[start..start + len],
            at: 0,
        };
        inside(&mut inner)
    }

    fn string_map(&mut self) -> Result<(), &'static str> {
        self.sized(|map| {
            while map.at < map.body.len() {
                map.string()?;
                map.string()?;
            }
            Ok(())
        })
    }
}
