//! COBS framing: how frames are cut out of the byte stream.
//!
//! Consistent Overhead Byte Stuffing rewrites a packet so that it contains no
//! zero byte, at a cost of one byte per 254; a single 0x00 then ends every
//! frame. A receiver that starts in the middle of a frame, or sees garbage,
//! resynchronises at the next 0x00 without any timer. [`FrameDecoder`] is that
//! receiver: bytes in, whole decoded packets (or the reason one was dropped)
//! out.

/// The byte that ends every frame on the wire.
pub const DELIMITER: u8 = 0x00;

/// COBS-encodes `packet` and appends it, followed by the delimiter, to `out`.
///
/// The encoded length is `packet.len() + 1 + packet.len() / 254` bytes plus
/// the delimiter.
pub fn encode_into(packet: &[u8], out: &mut Vec<u8>) {
    let mut code_index = out.len();
    out.push(0); // placeholder for the first code byte
    let mut code: u8 = 1;
    for (i, &byte) in packet.iter().enumerate() {
        if byte == 0 {
            out[code_index] = code;
            code_index = out.len();
            out.push(0);
            code = 1;
        } else {
            out.push(byte);
            code += 1;
            // A full block of 254 bytes closes; the next opens only if more
            // bytes follow, which keeps the encoding canonical.
            if code == 0xFF && i + 1 < packet.len() {
                out[code_index] = code;
                code_index = out.len();
                out.push(0);
                code = 1;
            }
        }
    }
    out[code_index] = code;
    out.push(DELIMITER);
}

/// Why an encoded frame could not be decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CobsError {
    /// A code byte points past the end of the frame (bytes were lost).
    Truncated,
    /// A zero byte inside the frame body, which COBS never produces.
    ZeroInBody,
}

/// Decodes one COBS frame (without its delimiter) into `out`, replacing its
/// contents.
pub fn decode_into(frame: &[u8], out: &mut Vec<u8>) -> Result<(), CobsError> {
    out.clear();
    let mut i = 0;
    while i < frame.len() {
        let code = frame[i];
        if code == 0 {
            return Err(CobsError::ZeroInBody);
        }
        let end = i + usize::from(code);
        if end > frame.len() {
            return Err(CobsError::Truncated);
        }
        for &byte in &frame[i + 1..end] {
            if byte == 0 {
                return Err(CobsError::ZeroInBody);
            }
            out.push(byte);
        }
        i = end;
        // A code of 0xFF means 254 data bytes with no zero after them; any
        // other code implies a zero, except at the very end of the frame.
        if code != 0xFF && i < frame.len() {
            out.push(0);
        }
    }
    Ok(())
}

/// What the decoder made of the bytes up to a delimiter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoded<'a> {
    /// A whole packet, COBS removed (checksum not yet checked).
    Packet(&'a [u8]),
    /// A frame longer than the decoder's limit was dropped.
    Oversized,
    /// A frame whose COBS structure was broken was dropped.
    Malformed,
}

/// Streaming frame receiver: accumulates bytes until a delimiter, then
/// decodes them. Empty frames (two delimiters in a row) are skipped silently,
/// so a sender may prefix a delimiter to flush a partial frame at the other
/// end. Frames longer than `max_encoded_len` are dropped whole: the decoder
/// discards bytes until the next delimiter, so memory stays bounded whatever
/// arrives.
#[derive(Debug, Clone)]
pub struct FrameDecoder {
    max_encoded_len: usize,
    encoded: Vec<u8>,
    overflowed: bool,
    decoded: Vec<u8>,
}

impl FrameDecoder {
    /// A decoder that accepts encoded frames of at most `max_encoded_len`
    /// bytes (delimiter not counted).
    pub fn new(max_encoded_len: usize) -> Self {
        Self {
            max_encoded_len,
            encoded: Vec::with_capacity(max_encoded_len),
            overflowed: false,
            decoded: Vec::with_capacity(max_encoded_len),
        }
    }

    /// Feeds one byte; returns what a completed frame decoded to, or `None`
    /// while a frame is still open (or an empty frame was skipped).
    pub fn push(&mut self, byte: u8) -> Option<Decoded<'_>> {
        if byte != DELIMITER {
            if self.encoded.len() < self.max_encoded_len {
                self.encoded.push(byte);
            } else {
                self.overflowed = true;
            }
            return None;
        }
        let overflowed = std::mem::replace(&mut self.overflowed, false);
        if overflowed {
            self.encoded.clear();
            return Some(Decoded::Oversized);
        }
        if self.encoded.is_empty() {
            return None;
        }
        let result = decode_into(&self.encoded, &mut self.decoded);
        self.encoded.clear();
        match result {
            Ok(()) => Some(Decoded::Packet(&self.decoded)),
            Err(_) => Some(Decoded::Malformed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn encode(packet: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        encode_into(packet, &mut out);
        out
    }

    #[test]
    fn textbook_vectors() {
        // From the COBS paper and its Wikipedia page.
        assert_eq!(encode(&[0x00]), [0x01, 0x01, 0x00]);
        assert_eq!(encode(&[0x00, 0x00]), [0x01, 0x01, 0x01, 0x00]);
        assert_eq!(
            encode(&[0x11, 0x22, 0x00, 0x33]),
            [0x03, 0x11, 0x22, 0x02, 0x33, 0x00]
        );
        assert_eq!(
            encode(&[0x11, 0x00, 0x00, 0x00]),
            [0x02, 0x11, 0x01, 0x01, 0x01, 0x00]
        );
        let run: Vec<u8> = (1..=254).collect();
        let encoded = encode(&run);
        assert_eq!(encoded[0], 0xFF);
        assert_eq!(encoded.len(), 256);
    }

    #[test]
    fn oversized_frames_are_dropped_and_the_next_one_decodes() {
        let mut decoder = FrameDecoder::new(8);
        let mut results = Vec::new();
        for &b in [1u8; 20].iter().chain(&[DELIMITER]).chain(&encode(&[5, 6, 0, 7])) {
            if let Some(d) = decoder.push(b) {
                results.push(match d {
                    Decoded::Packet(p) => Some(p.to_vec()),
                    _ => None,
                });
            }
        }
        assert_eq!(results, vec![None, Some(vec![5, 6, 0, 7])]);
    }

    #[test]
    fn truncated_code_is_malformed() {
        let mut out = Vec::new();
        assert_eq!(decode_into(&[0x05, 1, 2], &mut out), Err(CobsError::Truncated));
    }

    proptest! {
        #[test]
        fn round_trip(packet in proptest::collection::vec(any::<u8>(), 1..600)) {
            let encoded = encode(&packet);
            prop_assert!(!encoded[..encoded.len() - 1].contains(&0));
            let mut decoder = FrameDecoder::new(1024);
            let mut got = None;
            for &b in &encoded {
                if let Some(Decoded::Packet(p)) = decoder.push(b) {
                    got = Some(p.to_vec());
                }
            }
            prop_assert_eq!(got, Some(packet));
        }
    }
}
