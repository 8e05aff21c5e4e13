//! What is written reads back exactly: pixels bit for bit, poses, ticks and
//! decisions value for value, in order and by position.

mod support;

use rand::seq::SliceRandom;
use rand::SeedableRng;
use recording::{Recording, RecordingError, RecordingWriter};
use support::*;

fn assert_frame_matches(read: &recording::RecordedFrame, written: &Written) {
    assert_same_frame(&read.frame, &written.frame);
    assert_eq!(read.encoders, vec![written.encoders]);
    assert_eq!(read.commands, vec![written.command]);
    assert_eq!(read.tracker, Some(written.tracker));
    assert_eq!(read.truth, Some(written.truth));
}

#[test]
fn everything_reads_back_exactly_in_order() {
    let dir = scratch_dir("in_order");
    let (path, written) = write_recording(&dir, "run.mcap", 40);
    let recording = Recording::open(&path).unwrap();
    assert_eq!(recording.frame_count(), 40);
    assert!(!recording.recovery().truncated, "{:?}", recording.recovery());
    assert_eq!(recording.metadata(), &metadata(WIDTH, HEIGHT));
    assert!(recording.chunk_spans().len() > 5, "small chunks expected");
    let mut count = 0;
    for (read, written) in recording.frames().unwrap().zip(&written) {
        let read = read.unwrap();
        assert_eq!(read.position, count);
        assert_frame_matches(&read, written);
        count += 1;
    }
    assert_eq!(count, 40);
}

#[test]
fn random_access_gives_the_same_frames() {
    let dir = scratch_dir("random_access");
    let (path, written) = write_recording(&dir, "run.mcap", 40);
    let recording = Recording::open(&path).unwrap();
    let mut positions: Vec<usize> = (0..40).collect();
    positions.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
    let mut reader = recording.reader().unwrap();
    for p in positions {
        assert_frame_matches(&reader.frame(p).unwrap(), &written[p]);
    }
    assert!(matches!(
        reader.frame(40),
        Err(RecordingError::NoSuchFrame {
            position: 40,
            frames: 40,
            ..
        })
    ));
}

#[test]
fn channel_counts_and_frame_times_come_from_the_index() {
    let dir = scratch_dir("channels");
    let (path, written) = write_recording(&dir, "run.mcap", 25);
    let recording = Recording::open(&path).unwrap();
    let count = |topic: &str| {
        recording
            .channels()
            .find(|c| c.topic == topic)
            .map(|c| c.messages)
    };
    assert_eq!(count("/camera/image"), Some(25));
    assert_eq!(count("/tf"), Some(50));
    assert_eq!(count("/truth"), Some(25));
    for (p, w) in written.iter().enumerate() {
        let t = recording.frame_time_s(p).unwrap();
        assert!((t - w.frame.capture_time_s).abs() < 1e-9);
    }
    let inspection = recording::Inspection::of(&recording);
    assert_eq!(inspection.frames, 25);
    assert!(!inspection.truncated);
    // A frame is dropped every ten: gaps after positions 9 and 19.
    let gaps: Vec<usize> = inspection.gaps.iter().map(|g| g.after_position).collect();
    assert_eq!(gaps, vec![9, 19]);
    assert!(inspection.gaps.iter().all(|g| g.missing_frames == 1));
}

#[test]
fn full_size_frames_round_trip() {
    let dir = scratch_dir("full_size");
    let path = dir.join("run.mcap");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut writer = RecordingWriter::create(&path, &metadata(512, 512), options()).unwrap();
    let frames: Vec<_> = (0..4).map(|k| frame_data(k, &mut rng, 512, 512).frame).collect();
    for frame in &frames {
        writer.write_frame(frame).unwrap();
    }
    let summary = writer.finish().unwrap();
    assert_eq!(summary.frames, 4);
    let recording = Recording::open(&path).unwrap();
    let read: Vec<_> = recording.frames().unwrap().map(|f| f.unwrap().frame).collect();
    assert_eq!(read.len(), frames.len());
    for (read, written) in read.iter().zip(&frames) {
        assert_same_frame(read, written);
    }
}

#[test]
fn an_existing_recording_is_never_overwritten_unless_asked() {
    let dir = scratch_dir("overwrite");
    let (path, _) = write_recording(&dir, "run.mcap", 3);
    let before = std::fs::read(&path).unwrap();
    let refused = RecordingWriter::create(&path, &metadata(WIDTH, HEIGHT), options());
    assert!(matches!(refused, Err(RecordingError::Exists { .. })));
    assert_eq!(std::fs::read(&path).unwrap(), before);
    let options = recording::WriterOptions {
        overwrite: true,
        ..options()
    };
    let writer = RecordingWriter::create(&path, &metadata(WIDTH, HEIGHT), options).unwrap();
    writer.finish().unwrap();
    assert_eq!(Recording::open(&path).unwrap().frame_count(), 0);
}

#[test]
fn a_frame_of_the_wrong_size_is_refused() {
    let dir = scratch_dir("wrong_size");
    let mut writer =
        RecordingWriter::create(&dir.join("run.mcap"), &metadata(WIDTH, HEIGHT), options()).unwrap();
    let err = writer.write_frame(&hal::Frame::new(32, 32)).unwrap_err();
    assert!(err.to_string().contains("32x32"), "{err}");
}

#[test]
fn the_same_data_writes_the_same_bytes() {
    let dir = scratch_dir("determinism");
    let (a, _) = write_recording(&dir, "a.mcap", 20);
    let (b, _) = write_recording(&dir, "b.mcap", 20);
    assert_eq!(std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
}
