//! Fuzz target: the motor protocol's decoder (COBS frames, CRC, messages)
//! on an arbitrary byte stream, as the serial link hands it over. Whatever
//! the bytes: each frame is a message or a reason to reject it, never a
//! panic; and every message accepted encodes back to a frame that decodes
//! to a message encoding to the same bytes (bytes, not values: a gain may
//! be a NaN, which equals nothing).

#![no_main]

use libfuzzer_sys::fuzz_target;
use motor::message::{decode_packet, encode_frame, MessageReceiver};

fuzz_target!(|data: &[u8]| {
    let mut receiver = MessageReceiver::default();
    for &byte in data {
        if let Some(Ok(received)) = receiver.push(byte) {
            let frame = encode_frame(received.seq, &received.message);
            let mut again = MessageReceiver::default();
            let decoded = frame.iter().find_map(|&b| again.push(b));
            let Some(Ok(decoded)) = decoded else {
                panic!("{received:?} encoded to a frame that does not decode: {decoded:?}");
            };
            assert_eq!(encode_frame(decoded.seq, &decoded.message), frame);
        }
    }
    let _ = decode_packet(data);
    let mut out = Vec::new();
    let _ = motor::cobs::decode_into(data, &mut out);
});
