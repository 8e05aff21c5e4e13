//! The scan's use of a whole file's end: the footer, the summary it points
//! at (checked by its CRC), and the summary's chunk and metadata indexes,
//! which find what the walk of the data section could not reach and check
//! the chunk headers it read (they have no checksum of their own).

use super::*;

impl Walk {
    /// The footer and the summary it points at, if the file has them whole.
    pub(super) fn read_summary(&mut self) {
        let file_bytes = self.file_bytes();
        // Footer record: opcode, length 20, summary_start, summary_offset_start, crc; then the magic.
        const FOOTER_BYTES: u64 = 9 + 20;
        if file_bytes < 8 + FOOTER_BYTES + 8 {
            return;
        }
        let footer_at = file_bytes - 8 - FOOTER_BYTES;
        let mut footer = [0u8; FOOTER_BYTES as usize + 8];
        if self.src.read_at(footer_at, &mut footer).is_err() {
            return;
        }
        let tail_ok = &footer[FOOTER_BYTES as usize..] == MAGIC;
        let is_footer = footer[0] == op::FOOTER && footer[1..9] == 20u64.to_le_bytes();
        let mut damaged = |offset: u64, reason: String| {
            self.scan.damage.push(Damage {
                offset,
                bytes: file_bytes - offset,
                reason,
                lost: Lost::Nothing,
            })
        };
        if !is_footer {
            if tail_ok {
                damaged(
                    footer_at,
                    "the footer is damaged: the summary it points at cannot be found".to_string(),
                );
            }
            return;
        }
        self.footer_seen = true;
        self.data_end = footer_at;
        let u64_at = |i: usize| u64::from_le_bytes(footer[i..i + 8].try_into().unwrap_or([0; 8]));
        let summary_start = u64_at(9);
        let summary_crc = u32::from_le_bytes(footer[25..29].try_into().unwrap_or([0; 4]));
        if !tail_ok {
            damaged(
                file_bytes - 8,
                "the MCAP magic bytes at the end are damaged".to_string(),
            );
        }
        if summary_start == 0 {
            // A whole file without a summary: the data section ends at the footer.
            return;
        }
        if summary_start < 8 || summary_start > footer_at || footer_at - summary_start > MAX_SUMMARY_BYTES {
            damaged(
                footer_at,
                format!("the footer is damaged: it points at a summary at byte {summary_start}"),
            );
            return;
        }
        let Ok(mut bytes) = self
            .src
            .read_vec(summary_start, footer_at + 9 + 16 - summary_start)
        else {
            return;
        };
        if summary_crc != 0 && crc32fast::hash(&bytes) != summary_crc {
            damaged(
                summary_start,
                "the summary's checksum does not match: it is damaged and was not used".to_string(),
            );
            return;
        }
        bytes.truncate((footer_at - summary_start) as usize);
        match parse_summary(&bytes) {
            Ok(mut summary) => {
                summary.data_end = summary_start;
                self.data_end = summary_start;
                self.scan.summary = Some(summary);
            }
            Err(reason) => damaged(
                summary_start,
                format!("the summary is damaged ({reason}) and was not used"),
            ),
        }
    }

    /// Chunks the summary indexes that the walk did not reach.
    pub(super) fn use_chunk_index(&mut self) {
        let Some(summary) = self.scan.summary.clone() else {
            return;
        };
        let image_id = summary
            .channels
            .iter()
            .find(|c| c.topic == crate::channels::IMAGE.topic)
            .map(|c| c.id);
        for index in &summary.chunk_indexes {
            let at = index.chunk_start_offset;
            if let Some(found) = self.scan.chunks.iter().find(|c| c.offset == at) {
                // The header is read without a checksum: it must agree with the index.
                let agrees = found.records_len == index.compressed_size
                    && found.uncompressed_len == index.uncompressed_size
                    && found.compression == index.compression
                    && found.message_start_ns == index.message_start_time
                    && found.message_end_ns == index.message_end_time;
                if !agrees {
                    self.scan.damage.push(Damage {
                        offset: at,
                        bytes: found.records_offset - found.offset,
                        reason: format!(
                            "the header of the chunk at byte {at} disagrees with the summary's index"
                        ),
                        lost: Lost::Nothing,
                    });
                }
                continue;
            }
            if self.scan.chunks.iter().any(|c| c.offset < at && at < c.end()) {
                continue;
            }
            let from_header = self.read_head(at).filter(|head| {
                head.records_len == index.compressed_size
                    && head.uncompressed_len == index.uncompressed_size
                    && head.compression == index.compression
            });
            let header_damaged = from_header.is_none();
            let mut chunk = match from_header {
                Some(head) => head.entry(at, head.records_len),
                None => {
                    // The header is damaged: the index gives everything but the CRC,
                    // which is read where the header keeps it, and must then match.
                    let mut crc = [0u8; 4];
                    if self.src.read_at(at + 9 + 24, &mut crc).is_err() {
                        continue;
                    }
                    ChunkEntry {
                        offset: at,
                        records_offset: at + 9 + 32 + index.compression.len() as u64 + 8,
                        records_len: index.compressed_size,
                        uncompressed_len: index.uncompressed_size,
                        uncompressed_crc: u32::from_le_bytes(crc),
                        compression: index.compression.clone(),
                        message_start_ns: index.message_start_time,
                        message_end_ns: index.message_end_time,
                        index: None,
                        confirmed: false,
                    }
                }
            };
            if chunk.end() > self.data_end || !self.confirm(&chunk) {
                let frames = image_id.and_then(|id| self.indexed_frames(index, id));
                self.failures.push((
                    at,
                    format!("the chunk at byte {at} (indexed by the summary) is damaged"),
                ));
                self.lost_chunks.push((at, frames));
                continue;
            }
            chunk.confirmed = true;
            if header_damaged {
                self.scan.damage.push(Damage {
                    offset: at,
                    bytes: chunk.records_offset - at,
                    reason: format!(
                        "the header of the chunk at byte {at} is damaged; the summary's index and the chunk's checksum recovered it"
                    ),
                    lost: Lost::Nothing,
                });
            }
            // Whatever the walk read over this chunk was not records: damage.
            let (start, end) = (at, chunk.end());
            self.covered.retain(|&(s, e)| !(s < end && e > start));
            self.covered.push((start, end));
            self.scan.chunks.push(chunk);
        }
        self.scan.chunks.sort_by_key(|c| c.offset);
        // A chunk that overlaps the one before it cannot both be right;
        // the earlier was read first and keeps its place.
        let mut kept: Vec<ChunkEntry> = Vec::with_capacity(self.scan.chunks.len());
        for chunk in std::mem::take(&mut self.scan.chunks) {
            match kept.last() {
                Some(last) if chunk.offset < last.end() => self.failures.push((
                    chunk.offset,
                    format!("a chunk at byte {} overlaps the one before it", chunk.offset),
                )),
                _ => kept.push(chunk),
            }
        }
        self.scan.chunks = kept;
    }

    /// Frames in an indexed chunk, from its image channel's message index.
    fn indexed_frames(&mut self, index: &mcap::records::ChunkIndex, image_id: u16) -> Option<usize> {
        let at = *index.message_index_offsets.get(&image_id)?;
        let mut head = [0u8; 9];
        self.src.read_at(at, &mut head).ok()?;
        let length = u64::from_le_bytes(head[1..9].try_into().ok()?);
        if head[0] != op::MESSAGE_INDEX || length > MAX_SMALL_RECORD {
            return None;
        }
        let body = self.src.read_vec(at + 9, length).ok()?;
        match parse_record(op::MESSAGE_INDEX, &body) {
            Ok(Record::MessageIndex(index)) if index.channel_id == image_id => Some(index.records.len()),
            _ => None,
        }
    }

    /// Metadata records the summary indexes that the walk did not reach.
    pub(super) fn use_metadata_index(&mut self) {
        let Some(summary) = self.scan.summary.clone() else {
            return;
        };
        for index in &summary.metadata_indexes {
            if let Some(found) = self.scan.metadata.iter().find(|m| m.offset == index.offset) {
                if found.name != index.name {
                    self.scan.damage.push(Damage {
                        offset: index.offset,
                        bytes: index.length,
                        reason: format!(
                            "the metadata record `{}` at byte {} is damaged (its name reads `{}`)",
                            index.name,
                            index.offset,
                            found.name.escape_debug()
                        ),
                        lost: Lost::Nothing,
                    });
                }
                continue;
            }
            let mut opcode = [0u8; 1];
            let is_metadata =
                self.src.read_at(index.offset, &mut opcode).is_ok() && opcode[0] == op::METADATA;
            let read = if is_metadata {
                self.step(index.offset)
            } else {
                Err(String::new())
            };
            let found = self
                .scan
                .metadata
                .iter()
                .any(|m| m.offset == index.offset && m.name == index.name);
            match read {
                Ok(Step::Next(end)) if found => self.covered.push((index.offset, end)),
                _ => self.failures.push((
                    index.offset,
                    format!(
                        "the metadata record `{}` at byte {} is damaged",
                        index.name, index.offset
                    ),
                )),
            }
        }
        self.scan.metadata.sort_by_key(|m| m.offset);
    }
}

/// The records of a summary section: channels, schemas, chunk and metadata
/// indexes. Any record that does not parse makes the whole summary unusable.
pub(super) fn parse_summary(bytes: &[u8]) -> Result<SummaryInfo, String> {
    let mut summary = SummaryInfo::default();
    let mut at = 0usize;
    while at < bytes.len() {
        let head = bytes
            .get(at..at + 9)
            .ok_or_else(|| format!("a record at offset {at} of the summary is cut off"))?;
        let opcode = head[0];
        let length = usize::try_from(u64::from_le_bytes(head[1..9].try_into().unwrap_or([0; 8])))
            .map_err(|e| e.to_string())?;
        let body = at
            .checked_add(9)
            .and_then(|b| Some(b..b.checked_add(length)?))
            .and_then(|range| bytes.get(range))
            .ok_or_else(|| format!("a record at offset {at} of the summary runs past its end"))?;
        let parse = || parse_record(opcode, body).map_err(|e| format!("offset {at}: {e}"));
        match opcode {
            op::SCHEMA => {
                if let Record::Schema { header, data } = parse()? {
                    summary.schemas.insert(
                        header.id,
                        SchemaData {
                            name: header.name,
                            encoding: header.encoding,
                            data: data.into_owned(),
                        },
                    );
                }
            }
            op::CHANNEL => {
                if let Record::Channel(channel) = parse()? {
                    summary.channels.push(channel);
                }
            }
            op::CHUNK_INDEX => {
                if let Record::ChunkIndex(index) = parse()? {
                    summary.chunk_indexes.push(index);
                }
            }
            op::METADATA_INDEX => {
                if let Record::MetadataIndex(index) = parse()? {
                    summary.metadata_indexes.push(index);
                }
            }
            // Statistics, summary offsets, attachment indexes: not needed.
            _ => {}
        }
        at += 9 + length;
    }
    Ok(summary)
}
