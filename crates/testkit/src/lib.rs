//! What the tests of several crates share, so that it is written once: a
//! headless Chromium found, started and driven over the DevTools protocol
//! (`chromium`), a Foxglove WebSocket client written from the protocol's
//! specification (`foxglove`), and standard base64 decoding
//! (`decode_base64`: the protocol's screenshots, Foxglove's schemas). A
//! dev-dependency only: nothing here ships in the binary.

pub mod chromium;
pub mod foxglove;

/// Standard base64 (with or without `=` padding), decoded; `None` for a
/// character outside the alphabet.
pub fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => u32::from(c - b'A'),
            b'a'..=b'z' => u32::from(c - b'a') + 26,
            b'0'..=b'9' => u32::from(c - b'0') + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        })
    };
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    for chunk in text.trim_end_matches('=').as_bytes().chunks(4) {
        let digits = chunk.iter().map(|&c| value(c)).collect::<Option<Vec<u32>>>()?;
        if digits.len() < 2 {
            return None;
        }
        let n = digits.iter().fold(0u32, |acc, d| (acc << 6) | d) << (6 * (4 - digits.len()));
        out.extend_from_slice(&n.to_be_bytes()[1..digits.len()]);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_decodes_padded_and_not() {
        assert_eq!(decode_base64("Zg==").unwrap(), b"f");
        assert_eq!(decode_base64("Zm8=").unwrap(), b"fo");
        assert_eq!(decode_base64("Zm9v").unwrap(), b"foo");
        assert_eq!(decode_base64("Zm9vYg").unwrap(), b"foob");
        assert_eq!(decode_base64("Zm9v!"), None);
    }
}
