//! A recording cut at any byte, overwritten with garbage, or not a recording
//! at all: never a panic, every complete chunk recovered, clear errors.

mod support;

use std::io::{Seek, SeekFrom, Write};
use std::path::Path;

use rand::{Rng, SeedableRng};
use recording::{Recording, RecordingError, RecordingWriter, Sink};
use support::*;

fn cut_copy(source: &[u8], len: usize, path: &Path) {
    std::fs::write(path, &source[..len]).unwrap();
}

/// What a reader must recover from the first `cut` bytes: every chunk that
/// ends at or before the cut.
fn expected_frames(full: &Recording, cut: u64) -> usize {
    full.chunk_spans()
        .iter()
        .filter(|span| span.end_byte <= cut)
        .map(|span| span.frames)
        .sum()
}

#[test]
fn a_recording_cut_at_random_bytes_recovers_its_complete_chunks() {
    let dir = scratch_dir("cut");
    let (path, written) = write_recording(&dir, "run.mcap", 60);
    let bytes = std::fs::read(&path).unwrap();
    let full = Recording::open(&path).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let mut cuts: Vec<usize> = (0..150).map(|_| rng.random_range(0..bytes.len())).collect();
    // The edges: inside the magic, the header, the channel chunk, the
    // metadata, exactly at chunk ends, and just before the end.
    cuts.extend([
        0,
        1,
        7,
        8,
        9,
        30,
        bytes.len() - 1,
        bytes.len() - 8,
        bytes.len() - 9,
    ]);
    cuts.extend(
        full.chunk_spans()
            .iter()
            .flat_map(|s| [s.end_byte as usize, s.end_byte as usize + 1]),
    );
    let cut_path = dir.join("cut.mcap");
    let mut opened = 0;
    for cut in cuts {
        cut_copy(&bytes, cut, &cut_path);
        match Recording::open(&cut_path) {
            Ok(recording) => {
                opened += 1;
                let want = expected_frames(&full, cut as u64);
                assert_eq!(recording.frame_count(), want, "cut at {cut}");
                assert_eq!(recording.recovery().recovered_frames, want);
                assert!(
                    recording.recovery().truncated || cut >= bytes.len() - 8,
                    "cut at {cut}"
                );
                for (read, original) in recording.frames().unwrap().zip(&written) {
                    let read = read.unwrap();
                    assert_same_frame(&read.frame, &original.frame);
                    assert_eq!(read.tracker, Some(original.tracker));
                }
            }
            // Only a file cut before its metadata is not a recording yet.
            Err(RecordingError::NotMcap { .. }) | Err(RecordingError::NotWalkertrack { .. }) => {
                assert!(
                    cut < full.chunk_spans()[0].end_byte as usize + 2000,
                    "cut at {cut} refused"
                );
            }
            Err(e) => panic!("cut at {cut}: {e}"),
        }
    }
    assert!(opened > 100);
}

#[test]
fn garbage_after_a_cut_is_ignored() {
    let dir = scratch_dir("garbage_tail");
    let (path, _) = write_recording(&dir, "run.mcap", 30);
    let bytes = std::fs::read(&path).unwrap();
    let full = Recording::open(&path).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for trial in 0..30 {
        let cut = rng.random_range(bytes.len() / 3..bytes.len());
        let mut damaged = bytes[..cut].to_vec();
        damaged.extend((0..rng.random_range(1..5000)).map(|_| rng.random::<u8>()));
        let damaged_path = dir.join(format!("damaged-{trial}.mcap"));
        std::fs::write(&damaged_path, &damaged).unwrap();
        let recording = Recording::open(&damaged_path).unwrap();
        assert!(recording.recovery().truncated);
        assert!(recording.recovery().problem.is_some());
        // Garbage can only cost the chunk it hit.
        assert!(recording.frame_count() >= expected_frames(&full, cut as u64));
        for frame in recording.frames().unwrap() {
            frame.unwrap();
        }
    }
}

#[test]
fn garbage_inside_a_chunk_costs_that_chunk_only() {
    let dir = scratch_dir("garbage_inside");
    let (path, written) = write_recording(&dir, "run.mcap", 40);
    let full = Recording::open(&path).unwrap();
    let spans = full.chunk_spans();
    let victim = spans[3];
    let mut bytes = std::fs::read(&path).unwrap();
    // Scribble over the middle of the fourth chunk's compressed records.
    let at = victim.end_byte as usize - 40;
    for b in &mut bytes[at..at + 16] {
        *b ^= 0x5a;
    }
    let damaged = dir.join("damaged.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let recording = Recording::open(&damaged).unwrap();
    let mut good = 0;
    let mut bad = 0;
    for frame in recording.frames().unwrap() {
        match frame {
            Ok(frame) => {
                assert_same_frame(&frame.frame, &written[frame.position].frame);
                good += 1;
            }
            Err(e) => {
                assert!(
                    e.to_string().contains("checksum") || e.to_string().contains("zstd"),
                    "{e}"
                );
                bad += 1;
            }
        }
    }
    assert_eq!(bad, 1, "one error for the damaged chunk");
    assert_eq!(good, 40 - victim.frames);
}

#[test]
fn files_that_are_not_recordings_get_clear_errors() {
    let dir = scratch_dir("not_recordings");
    let text = dir.join("notes.txt");
    std::fs::write(&text, "t,x,y\n0,0,0\n").unwrap();
    let err = Recording::open(&text).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }), "{err}");
    assert!(err.to_string().contains("notes.txt"));
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(
        Recording::open(&empty),
        Err(RecordingError::NotMcap { .. })
    ));
    let missing = Recording::open(&dir.join("missing.mcap")).unwrap_err();
    assert!(missing.to_string().contains("missing.mcap"), "{missing}");
    // A valid MCAP file from another program.
    let foreign = dir.join("foreign.mcap");
    let mut writer =
        mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&foreign).unwrap())).unwrap();
    let channel = writer
        .add_channel(0, "/chatter", "json", &Default::default())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 1,
        publish_time: 1,
    };
    writer.write_to_known_channel(&header, b"{}").unwrap();
    writer.finish().unwrap();
    drop(writer);
    let err = Recording::open(&foreign).unwrap_err();
    assert!(matches!(err, RecordingError::NotWalkertrack { .. }), "{err}");
}

/// A file that fills up after `capacity` bytes, like a full disk.
struct FullDisk {
    file: std::fs::File,
    capacity: u64,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let at = self.file.stream_position()?;
        let room = self.capacity.saturating_sub(at) as usize;
        if room == 0 {
            return Err(std::io::Error::from(std::io::ErrorKind::StorageFull));
        }
        self.file.write(&buf[..buf.len().min(room)])
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Sink for FullDisk {
    fn sync(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn a_full_disk_gives_a_clear_error_and_a_readable_file() {
    let dir = scratch_dir("full_disk");
    let path = dir.join("run.mcap");
    let disk = FullDisk {
        file: std::fs::File::create(&path).unwrap(),
        capacity: 60_000,
    };
    let mut writer = RecordingWriter::with_sink(disk, &path, &metadata(WIDTH, HEIGHT), options()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut written = Vec::new();
    let err = loop {
        let data = frame_data(written.len() as u64, &mut rng, WIDTH, HEIGHT);
        if let Err(e) = writer.write_frame(&data.frame) {
            break e;
        }
        written.push(data);
        assert!(written.len() < 10_000, "the disk never filled");
    };
    assert!(matches!(err, RecordingError::DiskFull { .. }), "{err}");
    assert!(err.to_string().contains("disk is full"), "{err}");
    drop(writer);
    let recording = Recording::open(&path).unwrap();
    assert!(recording.recovery().truncated);
    assert!(recording.frame_count() > 0 && recording.frame_count() <= written.len());
    for frame in recording.frames().unwrap() {
        let frame = frame.unwrap();
        assert_same_frame(&frame.frame, &written[frame.position].frame);
    }
}
