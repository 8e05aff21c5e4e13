//! Property tests of the receiver: whatever bytes arrive, it never panics,
//! never accepts a frame that was not sent, and finds every intact frame
//! that follows garbage.

use motor::message::{encode_frame, Message, MessageReceiver, Received, RejectReason};
use motor::{Faults, Telemetry};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use robot::EncoderCounts;

/// Fixed seed: a CRC-16 lets about 1 in 65536 random frames through its
/// check (the type and length checks stop most of those), so a random seed
/// would make a rare false failure possible; a fixed one makes the run
/// repeatable.
fn config() -> Config {
    Config {
        cases: 512,
        rng_seed: RngSeed::Fixed(0x5EED_0008),
        failure_persistence: None,
        ..Config::default()
    }
}

fn telemetry(t: u32) -> Message {
    Message::Telemetry(Telemetry {
        board_time_us: t,
        counts: EncoderCounts {
            right: t.wrapping_mul(3),
            left: t ^ 0xFFFF,
        },
        right_duty_permille: 120,
        left_duty_permille: -80,
        faults: Faults(0),
        ack_seq: 7,
        rx_crc_errors: 0,
        rx_dropped: 0,
    })
}

fn feed(bytes: &[u8]) -> (Vec<Received>, Vec<RejectReason>) {
    let mut rx = MessageReceiver::default();
    let (mut ok, mut bad) = (Vec::new(), Vec::new());
    for &b in bytes {
        match rx.push(b) {
            Some(Ok(r)) => ok.push(r),
            Some(Err(e)) => bad.push(e),
            None => {}
        }
    }
    (ok, bad)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_give_no_message(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let (ok, _) = feed(&bytes);
        prop_assert!(ok.is_empty(), "accepted {:?}", ok);
    }

    #[test]
    fn frames_after_garbage_are_found_intact(
        garbage in proptest::collection::vec(any::<u8>(), 0..300),
        times in proptest::collection::vec(any::<u32>(), 1..8),
    ) {
        let mut stream = garbage.clone();
        // The first frame after garbage may be swallowed by a partial frame
        // the garbage left open; a leading delimiter (which the driver
        // also sends) closes that.
        stream.push(0);
        for (seq, &t) in times.iter().enumerate() {
            stream.extend(encode_frame(seq as u8, &telemetry(t)));
        }
        let (ok, _) = feed(&stream);
        let want: Vec<Received> = times
            .iter()
            .enumerate()
            .map(|(seq, &t)| Received { seq: seq as u8, message: telemetry(t) })
            .collect();
        // Garbage may not itself decode to anything, so the frames are all there is.
        prop_assert_eq!(ok, want);
    }

    #[test]
    fn corrupted_frames_are_rejected(
        t in any::<u32>(),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..4),
    ) {
        let frame = encode_frame(3, &telemetry(t));
        let mut bad = frame.clone();
        let body = bad.len() - 1; // the delimiter stays
        for (index, bit) in &flips {
            bad[index.index(body)] ^= 1 << bit;
        }
        prop_assume!(bad != frame);
        let (ok, rejected) = feed(&bad);
        // Up to 3 flipped data bits: the CRC (Hamming distance 4 at this
        // length) catches every one. Flips in COBS code bytes, or that make a
        // zero and so split the frame, reshape the packet; then the CRC, the
        // type and the length checks together let through about one in 2^20.
        prop_assert!(ok.is_empty(), "accepted {:?}", ok);
        prop_assert!(!rejected.is_empty());
    }
}
