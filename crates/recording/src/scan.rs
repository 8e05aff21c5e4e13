//! Finding what a recording holds without decompressing it, whole or cut.
//!
//! The MCAP data section is a sequence of records `opcode: u8, length: u64
//! LE, body`. The scan walks them from the header, reading only chunk headers
//! and the small records (metadata, message indexes) and seeking over chunk
//! contents, so opening a 10-minute recording reads kilobytes, not
//! gigabytes. It stops at the data section's end, or at the first record that
//! runs past the end of the file or does not parse: everything before that
//! point is recovered, and the scan says where and why it stopped.
//!
//! Complexity: O(chunks + message index entries) reads, each a few bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::{op, Record};

use crate::RecordingError;

/// The eight bytes every MCAP file starts (and, complete, ends) with.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// A compressed chunk of messages and where its contents lie.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkEntry {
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
    /// message indexes that follow the chunk (`None` if they were cut off).
    pub index: Option<BTreeMap<u16, Vec<u64>>>,
}

/// The top-level structure of a file, as far as it could be read.
#[derive(Debug, Clone, Default)]
pub struct Scan {
    pub file_bytes: u64,
    pub chunks: Vec<ChunkEntry>,
    /// Metadata records by name, as key-value maps.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// End of the last record read whole: everything before it is usable.
    pub recovered_bytes: u64,
    /// The file is whole: its data section ended properly (a DataEnd record)
    /// and the file ends with the MCAP magic.
    pub complete: bool,
    /// Why the scan stopped early, if it did: offset and reason.
    pub problem: Option<String>,
}

/// Scans the file at `path`.
pub fn scan(path: &Path) -> Result<Scan, RecordingError> {
    let io = |action, source| RecordingError::Io {
        path: path.to_path_buf(),
        action,
        source,
    };
    let file = File::open(path).map_err(|e| io("opening the recording", e))?;
    let file_bytes = file
        .metadata()
        .map_err(|e| io("reading the recording's size", e))?
        .len();
    let mut reader = BufReader::with_capacity(64 << 10, file);
    let mut magic = [0u8; 8];
    if file_bytes < 8 || reader.read_exact(&mut magic).is_err() || &magic != MAGIC {
        return Err(RecordingError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    let mut scan = Scan {
        file_bytes,
        recovered_bytes: 8,
        ..Scan::default()
    };
    let mut at = 8u64;
    loop {
        if at == file_bytes {
            scan.problem = Some(format!(
                "the file ends at byte {at} without the MCAP footer: it was cut off"
            ));
            break;
        }
        let mut head = [0u8; 9];
        if at + 9 > file_bytes || reader.read_exact(&mut head).is_err() {
            scan.problem = Some(format!("the record at byte {at} is cut off"));
            break;
        }
        let opcode = head[0];
        let length = u64::from_le_bytes(head[1..9].try_into().unwrap_or([0; 8]));
        let body_at = at + 9;
        let Some(end) = body_at.checked_add(length).filter(|&end| end <= file_bytes) else {
            scan.problem = Some(format!(
                "the record at byte {at} claims {length} bytes, past the end of the file: it was cut off"
            ));
            break;
        };
        match read_record(&mut reader, opcode, length, body_at, &mut scan) {
            Ok(Step::Continue) => {}
            Ok(Step::DataEnd) => {
                scan.recovered_bytes = end;
                let mut tail = [0u8; 8];
                let ends_with_magic = reader.seek(SeekFrom::End(-8)).is_ok()
                    && reader.read_exact(&mut tail).is_ok()
                    && &tail == MAGIC;
                scan.complete = ends_with_magic && file_bytes >= end + 8;
                if !scan.complete {
                    scan.problem = Some(format!(
                        "the summary after byte {end} is cut off or damaged; every frame before it was recovered"
                    ));
                }
                break;
            }
            Err(reason) => {
                scan.problem = Some(format!(
                    "the record at byte {at} (opcode {opcode:#04x}) is damaged: {reason}"
                ));
                break;
            }
        }
        if reader.seek(SeekFrom::Start(end)).is_err() {
            scan.problem = Some(format!("cannot seek to byte {end}"));
            break;
        }
        at = end;
        scan.recovered_bytes = end;
    }
    // A chunk whose message indexes were cut off is still whole and usable;
    // only records after the last whole one are lost.
    Ok(scan)
}

enum Step {
    Continue,
    DataEnd,
}

fn read_record(
    reader: &mut BufReader<File>,
    opcode: u8,
    length: u64,
    body_at: u64,
    scan: &mut Scan,
) -> Result<Step, String> {
    match opcode {
        op::CHUNK => {
            let chunk = read_chunk_header(reader, length, body_at)?;
            scan.chunks.push(chunk);
        }
        op::MESSAGE_INDEX => {
            let body = read_body(reader, length)?;
            let Record::MessageIndex(index) = mcap::parse_record(opcode, &body).map_err(|e| e.to_string())?
            else {
                return Err("not a message index".to_string());
            };
            let Some(chunk) = scan.chunks.last_mut() else {
                return Err("a message index before any chunk".to_string());
            };
            let times = index.records.iter().map(|entry| entry.log_time).collect();
            chunk
                .index
                .get_or_insert_with(BTreeMap::new)
                .insert(index.channel_id, times);
        }
        op::METADATA => {
            let body = read_body(reader, length)?;
            let Record::Metadata(metadata) = mcap::parse_record(opcode, &body).map_err(|e| e.to_string())?
            else {
                return Err("not a metadata record".to_string());
            };
            scan.metadata.insert(metadata.name, metadata.metadata);
        }
        op::DATA_END | op::FOOTER => return Ok(Step::DataEnd),
        _ => {}
    }
    Ok(Step::Continue)
}

/// Small records only: the largest the writer makes is a message index of
/// a few kilobytes; a huge length means garbage, not a record.
fn read_body(reader: &mut BufReader<File>, length: u64) -> Result<Vec<u8>, String> {
    const MAX_SMALL_RECORD: u64 = 64 << 20;
    if length > MAX_SMALL_RECORD {
        return Err(format!("{length} bytes is too long for this kind of record"));
    }
    let mut body = vec![0; length as usize];
    reader.read_exact(&mut body).map_err(|e| e.to_string())?;
    Ok(body)
}

/// Chunk body: message_start_time u64, message_end_time u64,
/// uncompressed_size u64, uncompressed_crc u32, compression (u32 length +
/// UTF-8), records (u64 length + bytes).
fn read_chunk_header(reader: &mut BufReader<File>, length: u64, body_at: u64) -> Result<ChunkEntry, String> {
    let mut fixed = [0u8; 32];
    reader.read_exact(&mut fixed).map_err(|e| e.to_string())?;
    let u64_at = |i: usize| u64::from_le_bytes(fixed[i..i + 8].try_into().unwrap_or([0; 8]));
    let compression_len = u32::from_le_bytes(fixed[28..32].try_into().unwrap_or([0; 4])) as u64;
    if compression_len > 64 {
        return Err(format!("compression name of {compression_len} bytes"));
    }
    let mut compression = vec![0u8; compression_len as usize];
    reader.read_exact(&mut compression).map_err(|e| e.to_string())?;
    let mut records_len = [0u8; 8];
    reader.read_exact(&mut records_len).map_err(|e| e.to_string())?;
    let records_len = u64::from_le_bytes(records_len);
    let header_len = 32 + compression_len + 8;
    if header_len + records_len != length {
        return Err(format!(
            "chunk of {length} bytes holds a header of {header_len} and records of {records_len}"
        ));
    }
    Ok(ChunkEntry {
        records_offset: body_at + header_len,
        records_len,
        uncompressed_len: u64_at(16),
        uncompressed_crc: u32::from_le_bytes(fixed[24..28].try_into().unwrap_or([0; 4])),
        compression: String::from_utf8(compression)
            .map_err(|_| "compression name is not UTF-8".to_string())?,
        message_start_ns: u64_at(0),
        message_end_ns: u64_at(8),
        index: None,
    })
}
