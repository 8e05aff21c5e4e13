//! CRC-16/CCITT-FALSE, the checksum that closes every frame.
//!
//! Polynomial `x^16 + x^12 + x^5 + 1` (0x1021), initial value 0xFFFF, no
//! reflection, no final XOR; the check value of the ASCII bytes `123456789`
//! is 0x29B1. It detects every error of up to 3 flipped bits and every burst
//! of up to 16 bits in frames as short as ours, which is why it was chosen
//! over a simple sum. The firmware's `crc16_ccitt` in `firmware/src/protocol.c`
//! is the same function, bit for bit.

/// The CRC-16/CCITT-FALSE of `data`.
pub fn crc16_ccitt(data: &[u8]) -> u16 {
    let mut crc: u16 = 0xFFFF;
    for &byte in data {
        crc ^= u16::from(byte) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_value() {
        assert_eq!(crc16_ccitt(b"123456789"), 0x29B1);
        assert_eq!(crc16_ccitt(&[]), 0xFFFF);
    }
}
