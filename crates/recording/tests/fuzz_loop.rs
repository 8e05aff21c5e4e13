//! The fuzz target's checks (`fuzz/fuzz_targets/recording_reader.rs`) on
//! stable Rust, without cargo-fuzz: the seed corpus kept in
//! `fuzz/corpus/recording_reader/` mutated the way AFL's havoc stage does
//! (bit flips, interesting values at 1, 4 and 8 bytes, blocks deleted,
//! duplicated, inserted, overwritten, spliced from another seed, cuts),
//! seeded, a few thousand times. Whatever the bytes: no panic, and a file
//! that `recover` writes reads back sound with the frames it said.
//!
//! `cargo test -p walkertrack-recording --test fuzz_loop -- --ignored
//! write_seed_corpus` writes the seeds again (they are deterministic).

mod support;

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use recording::{Inspection, Recording, RecordingWriter};
use support::*;

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/recording_reader")
}

fn seeds() -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(corpus_dir())
        .expect("the seed corpus is in the repository")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("seed-"))
        })
        .collect();
    paths.sort();
    paths.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

/// What the fuzz target does with one input (`recover` only when asked:
/// it syncs its output to the disk, which is slow next to the rest).
fn exercise(data: &[u8], dir: &Path, with_recover: bool) {
    let input = dir.join("in.mcap");
    let output = dir.join("out.mcap");
    std::fs::write(&input, data).unwrap();
    if let Ok(mut recording) = Recording::open(&input) {
        if let Ok(frames) = recording.frames() {
            for frame in frames.take(1000) {
                let _ = frame;
            }
        }
        if recording.verify().is_ok() {
            let _ = Inspection::of(&recording);
            let _ = recording.damaged_frames();
            if let Ok(frames) = recording.frames() {
                for frame in frames.take(1000) {
                    let _ = frame;
                }
            }
        }
    }
    if !with_recover {
        return;
    }
    let _ = std::fs::remove_file(&output);
    if let Ok(report) = recording::recover(&input, &output, true) {
        let clean = Recording::open_verified(&output).expect("a recovered file opens");
        assert_eq!(clean.frame_count(), report.frames);
        assert!(clean.recovery().problem.is_none(), "{:?}", clean.recovery());
    }
}

const INTERESTING: [u64; 8] = [0, 1, 0x7f, 0x80, 0xff, 0xffff, 0xffff_ffff, u64::MAX];

/// One havoc mutation.
fn mutate(bytes: &mut Vec<u8>, others: &[Vec<u8>], rng: &mut ChaCha8Rng) {
    if bytes.is_empty() {
        bytes.push(rng.random());
        return;
    }
    let n = bytes.len();
    let at = rng.random_range(0..n);
    match rng.random_range(0..9) {
        0 => bytes[at] ^= 1 << rng.random_range(0..8),
        1 => bytes[at] = rng.random(),
        2 => {
            let width = [1usize, 4, 8][rng.random_range(0..3)];
            let value = INTERESTING[rng.random_range(0..INTERESTING.len())].to_le_bytes();
            let end = (at + width).min(n);
            bytes[at..end].copy_from_slice(&value[..end - at]);
        }
        3 => {
            let len = rng.random_range(1..=(n - at).min(512));
            bytes.drain(at..at + len);
        }
        4 => {
            let len = rng.random_range(1..=(n - at).min(512));
            let block = bytes[at..at + len].to_vec();
            let to = rng.random_range(0..=bytes.len());
            bytes.splice(to..to, block);
        }
        5 => {
            let len = rng.random_range(1..64);
            let block: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            bytes.splice(at..at, block);
        }
        6 => {
            let len = rng.random_range(1..=(n - at).min(512));
            let from = rng.random_range(0..n - len + 1);
            let block = bytes[from..from + len].to_vec();
            bytes[at..at + len].copy_from_slice(&block);
        }
        7 => {
            let other = &others[rng.random_range(0..others.len())];
            let cut = rng.random_range(0..=other.len());
            bytes.truncate(at);
            bytes.extend_from_slice(&other[cut..]);
        }
        _ => bytes.truncate(at),
    }
}

#[test]
fn the_reader_survives_mutated_seeds() {
    let seeds = seeds();
    assert!(seeds.len() >= 3, "the seed corpus is missing");
    let dir = scratch_dir("fuzz_loop");
    // The seeds themselves first (one is what the fuzzer once found: a
    // metadata string claiming 2.7 GB in a 7 kB file).
    for seed in &seeds {
        exercise(seed, &dir, true);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0xf022);
    const ROUNDS: usize = 1500;
    for round in 0..ROUNDS {
        let mut bytes = seeds[round % seeds.len()].clone();
        for _ in 0..rng.random_range(1..=6) {
            mutate(&mut bytes, &seeds, &mut rng);
        }
        exercise(&bytes, &dir, round % 60 == 0);
    }
}

/// Writes the seed corpus: a whole recording of 6 small frames, the same cut
/// in its third chunk, and the same with a bit flipped in a chunk.
#[test]
#[ignore = "writes the seed corpus into the repository"]
fn write_seed_corpus() {
    let dir = corpus_dir();
    let path = dir.join("seed-whole.mcap");
    let _ = std::fs::remove_file(&path);
    let (width, height) = (16, 12);
    let mut writer = RecordingWriter::create(&path, &metadata(width, height), options()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for k in 0..6 {
        let w = frame_data(k, &mut rng, width, height);
        writer.write_frame(&w.frame).unwrap();
        writer.write_encoders(w.encoders).unwrap();
        writer.write_tracker(&w.tracker).unwrap();
        writer.write_command(w.command).unwrap();
        writer.write_truth(&w.truth).unwrap();
    }
    writer.finish().unwrap();
    let whole = std::fs::read(&path).unwrap();
    let spans = Recording::open(&path).unwrap().chunk_spans();
    let cut = (spans[2].start_byte + spans[2].end_byte) as usize / 2;
    std::fs::write(dir.join("seed-cut.mcap"), &whole[..cut]).unwrap();
    let mut flipped = whole.clone();
    flipped[(spans[1].start_byte + spans[1].end_byte) as usize / 2] ^= 0x20;
    std::fs::write(dir.join("seed-flipped.mcap"), flipped).unwrap();
}
