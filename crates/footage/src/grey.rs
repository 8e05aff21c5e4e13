//! Turning decoded pixels of any common layout into the instrument's 8-bit
//! grey.
//!
//! Colour becomes luma with the ITU-R BT.601 weights,
//! `Y = 0.299 R + 0.587 G + 0.114 B`: the weights of JPEG's YCbCr, so a colour
//! JPEG gives back (within rounding) the luma it stored, and a grey pixel
//! stored as RGB (`R = G = B`) keeps its value exactly. The weights are held
//! in 1/65536ths (they sum to exactly 65536, so white stays 255). 16-bit
//! samples scale to 8 bits with rounding, `round(v * 255 / 65535)`, which
//! undoes the usual 8-to-16-bit widening (`v * 257`) exactly. Alpha is
//! ignored: a camera frame has no transparency, and an alpha channel in
//! footage is an artefact of the tool that saved it.

/// BT.601 luma weights of R, G and B in 1/65536ths.
const LUMA_WEIGHTS: [u32; 3] = [19_595, 38_470, 7_471];

/// How one decoded pixel is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Layout {
    /// Samples per pixel: 1 grey, 2 grey + alpha, 3 RGB, 4 RGBA.
    pub channels: usize,
    /// Whether samples are 16-bit big-endian (PNG's order) rather than 8-bit.
    pub sixteen_bit: bool,
}

impl Layout {
    pub fn bytes_per_pixel(&self) -> usize {
        self.channels * if self.sixteen_bit { 2 } else { 1 }
    }
}

/// Writes the grey value of each pixel of `decoded` (laid out as `layout`)
/// into `grey`, one byte per pixel; `decoded` holds exactly
/// `grey.len()` pixels.
pub(crate) fn to_grey(decoded: &[u8], layout: Layout, grey: &mut [u8]) {
    let step = layout.bytes_per_pixel();
    for (out, pixel) in grey.iter_mut().zip(decoded.chunks_exact(step)) {
        let sample = |i: usize| -> u32 {
            if layout.sixteen_bit {
                u32::from(u16::from_be_bytes([pixel[2 * i], pixel[2 * i + 1]]))
            } else {
                u32::from(pixel[i])
            }
        };
        let value = if layout.channels >= 3 {
            let weighted: u32 = (0..3).map(|i| LUMA_WEIGHTS[i] * sample(i)).sum();
            // Round to nearest; at most 65536 * 65535 + 32768, within u32.
            (weighted + 32_768) >> 16
        } else {
            sample(0)
        };
        *out = if layout.sixteen_bit {
            ((value * 255 + 32_767) / 65_535) as u8
        } else {
            value as u8
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_rgb_keeps_its_value_and_colours_weigh_as_bt601() {
        let rgb = [7, 7, 7, 255, 255, 255, 255, 0, 0, 0, 255, 0, 0, 0, 255];
        let mut grey = [0; 5];
        to_grey(
            &rgb,
            Layout {
                channels: 3,
                sixteen_bit: false,
            },
            &mut grey,
        );
        assert_eq!(grey, [7, 255, 76, 150, 29]);
    }

    #[test]
    fn sixteen_bit_rounds_and_undoes_widening() {
        let mut decoded = Vec::new();
        for v8 in 0..=255u16 {
            decoded.extend_from_slice(&(v8 * 257).to_be_bytes());
        }
        decoded.extend_from_slice(&128u16.to_be_bytes()); // 0.498 -> 0
        decoded.extend_from_slice(&129u16.to_be_bytes()); // 0.502 -> 1
        let mut grey = vec![0; 258];
        to_grey(
            &decoded,
            Layout {
                channels: 1,
                sixteen_bit: true,
            },
            &mut grey,
        );
        assert!((0..=255).all(|v| grey[v] == v as u8));
        assert_eq!(&grey[256..], &[0, 1]);
    }

    #[test]
    fn alpha_is_ignored_and_sixteen_bit_rgba_reaches_white() {
        let rgba16 = [0xff; 8];
        let grey_alpha = [9, 0];
        let mut out = [0; 1];
        to_grey(
            &rgba16,
            Layout {
                channels: 4,
                sixteen_bit: true,
            },
            &mut out,
        );
        assert_eq!(out, [255]);
        to_grey(
            &grey_alpha,
            Layout {
                channels: 2,
                sixteen_bit: false,
            },
            &mut out,
        );
        assert_eq!(out, [9]);
    }
}
