//! Polarity: whether the walker is darker than the floor (an ant under
//! daylight) or brighter (an animal lit by infrared lamps).
//!
//! The vision detectors look for a dark walker. A bright one becomes dark
//! in the negative image `I' = 255 - I`: [`Negative`] writes the negative
//! of a region of the frame (the ROI and a margin, or the whole frame for
//! acquisition) into a frame-sized buffer it keeps, and the detectors run
//! on that, so positions and areas come out unchanged.
//!
//! With [`Polarity::Auto`] (the default) the tracker finds the polarity
//! where it starts: it runs the detector on the frame and on its negative
//! around the starting point and keeps the polarity whose detection is the
//! more confident (contrast and size; the floor's own dark or bright
//! features have less contrast than the walker), then holds it for the run.
//! Cost: the negative of a 64 x 64 ROI is ~2 us; of the whole frame, while
//! acquiring, ~40 us.

use serde::{Deserialize, Serialize};
use vision::{GrayView, Roi};

/// Which way the walker differs from the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Polarity {
    /// Found where tracking starts, then kept.
    Auto,
    /// Darker than the floor.
    Dark,
    /// Brighter than the floor.
    Bright,
}

/// Pixels around a ROI that the negative also covers (the detector reads
/// nothing outside its ROI; the margin is for safety).
const MARGIN_PX: u32 = 4;

/// A frame-sized buffer holding the negative of part of the last frame.
#[derive(Debug, Default)]
pub struct Negative {
    pixels: Vec<u8>,
}

impl Negative {
    /// The negative of `roi` (and a margin) of `view`, as a view of the
    /// whole frame: only that region is valid.
    pub fn of_region<'a>(&'a mut self, view: &GrayView<'_>, roi: &Roi) -> GrayView<'a> {
        let (w, h) = (view.width as usize, view.height as usize);
        self.pixels.resize(w * h, 0);
        if view.pixels.len() == w * h {
            let u0 = roi.u0.saturating_sub(MARGIN_PX) as usize;
            let v0 = roi.v0.saturating_sub(MARGIN_PX) as usize;
            let u1 = (roi.u1.saturating_add(MARGIN_PX) as usize).min(w);
            let v1 = (roi.v1.saturating_add(MARGIN_PX) as usize).min(h);
            for v in v0..v1 {
                let (src, dst) = (
                    &view.pixels[v * w..(v + 1) * w],
                    &mut self.pixels[v * w..(v + 1) * w],
                );
                for (d, s) in dst[u0.min(u1)..u1].iter_mut().zip(&src[u0.min(u1)..u1]) {
                    *d = 255 - s;
                }
            }
        }
        GrayView {
            width: view.width,
            height: view.height,
            pixels: &self.pixels,
        }
    }

    /// The negative of the whole of `view`.
    pub fn of_frame<'a>(&'a mut self, view: &GrayView<'_>) -> GrayView<'a> {
        self.of_region(view, &view.full_roi())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_negative_covers_the_roi_and_its_margin() {
        let pixels: Vec<u8> = (0..40 * 30).map(|k| (k % 251) as u8).collect();
        let view = GrayView::new(40, 30, &pixels).unwrap();
        let mut negative = Negative::default();
        let roi = Roi {
            u0: 10,
            v0: 8,
            u1: 20,
            v1: 15,
        };
        let n = negative.of_region(&view, &roi);
        for v in 4..19 {
            for u in 6..24 {
                assert_eq!(n.at(u, v), 255 - view.at(u, v), "({u}, {v})");
            }
        }
        let whole = negative.of_frame(&view);
        assert!((0..30).all(|v| (0..40).all(|u| whole.at(u, v) == 255 - view.at(u, v))));
    }
}
