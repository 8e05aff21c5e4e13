//! Background subtraction: the walker is what is darker than a slowly
//! learnt image of the floor.
//!
//! The background `B` is a running average of the whole frame, per pixel:
//! `B <- B + alpha (I - B)` after each frame (`alpha = learning_rate`; the
//! first frame initialises `B = I`), so it remembers about the last
//! `1 / alpha` frames. Inside the ROI a pixel is foreground if `B - I > k
//! sigma` (`k = threshold_sigmas`, `sigma = noise_sigma_level`, the
//! camera's noise in grey levels; `B` averages the noise away, so the
//! difference has about the sensor's own `sigma`). Only darkening counts:
//! the walker is darker than the floor, and the place it left (brighter
//! than a `B` that still remembers it) would otherwise be a ghost joined to
//! it. The foreground forms 8-connected components weighted by `B - I`
//! ([`crate::blob`]); the one nearest `expected` (or the heaviest) with an
//! area in `[min_area_px, max_area_px]` is reported, confidence `clamp(mean
//! (B - I) / (k sigma) - 1, 0, 1) * size_match`.
//!
//! Buffers: one `f32` per frame pixel for `B`, allocated at the first frame
//! (or at a change of frame size); nothing after. Cost: `O(W H)` per frame
//! for the update (a multiply-add per pixel) plus `O(N)` in the ROI.
//!
//! Measured on the `atta` preset in a 64 x 64 ROI (300 frames): robot
//! standing, median error 0.64 px, 76 % of frames within 2 px, none found
//! in the first frames (the walker is part of the first `B`); camera
//! driving at 5 cm/s, median 0.71 px, 96 % within 2 px.
//!
//! Failure cases: **a moving camera** shifts the floor under `B`, whose
//! smear makes floor features darker than it foreground (the walker, much
//! darker, still stands out on the simulated floors, but the estimate
//! wanders); a walker present when `B` starts is invisible until it has
//! left its place; a walker that stands still fades into `B` over about
//! `1 / alpha` frames and `B` keeps its trail; a darkening of the light is
//! foreground until learnt. [`Detector::reset`] forgets `B`.

use serde::{Deserialize, Serialize};

use crate::blob::{ChangeBlobs, ChangeLimits};
use crate::error::{require_area_range, require_positive, VisionError};
use crate::{Detection, Detector, GrayView, Roi};
use geometry::Vec2;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BackgroundParams {
    /// `alpha`, per frame, in (0, 1].
    pub learning_rate: f64,
    /// The camera's noise, grey levels (standard deviation).
    pub noise_sigma_level: f64,
    /// `k`: foreground is more than `k` noise sigmas darker than the background.
    pub threshold_sigmas: f64,
    /// Smallest foreground component kept, pixels.
    pub min_area_px: u32,
    /// Largest foreground component kept, pixels.
    pub max_area_px: u32,
}

impl Default for BackgroundParams {
    fn default() -> Self {
        Self {
            learning_rate: 0.05,
            noise_sigma_level: 2.0,
            threshold_sigmas: 5.0,
            min_area_px: 15,
            max_area_px: 2000,
        }
    }
}

impl BackgroundParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        if !(self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            return Err(VisionError::invalid(
                "learning_rate",
                self.learning_rate,
                "must be in (0, 1]",
            ));
        }
        require_positive("noise_sigma_level", self.noise_sigma_level)?;
        require_positive("threshold_sigmas", self.threshold_sigmas)?;
        require_area_range(("min_area_px", "max_area_px"), self.min_area_px, self.max_area_px)
    }

    fn threshold_level(&self) -> f64 {
        self.threshold_sigmas * self.noise_sigma_level
    }
}

/// The background-subtraction detector of the module doc.
#[derive(Debug)]
pub struct BackgroundSubtraction {
    params: BackgroundParams,
    background: Vec<f32>,
    /// Size of the frames `background` was learnt from, `None` before the first.
    size: Option<(u32, u32)>,
    blobs: ChangeBlobs,
}

impl BackgroundSubtraction {
    pub fn new(params: BackgroundParams) -> Result<Self, VisionError> {
        params.validate()?;
        Ok(Self {
            params,
            background: Vec::new(),
            size: None,
            blobs: ChangeBlobs::default(),
        })
    }

    pub fn params(&self) -> &BackgroundParams {
        &self.params
    }

    /// The learnt background, row-major, grey levels; empty before the first frame.
    pub fn background(&self) -> &[f32] {
        if self.size.is_some() {
            &self.background
        } else {
            &[]
        }
    }
}

impl Detector for BackgroundSubtraction {
    fn detect(
        &mut self,
        frame: &GrayView<'_>,
        roi: &Roi,
        expected: Option<Vec2>,
        expected_area_px: Option<f64>,
    ) -> Option<Detection> {
        // A malformed or empty frame is not learnt.
        frame.clip(&frame.full_roi())?;
        let size = (frame.width, frame.height);
        if self.size != Some(size) {
            self.background.clear();
            self.background.extend(frame.pixels.iter().map(|&p| f32::from(p)));
            self.size = Some(size);
            return None;
        }
        let result = frame.clip(roi).and_then(|roi| {
            let threshold = self.params.threshold_level() as f32;
            let weights = &mut self.blobs.weights;
            weights.clear();
            for v in roi.v0..roi.v1 {
                let start = v as usize * frame.width as usize;
                let learnt = &self.background[start + roi.u0 as usize..start + roi.u1 as usize];
                weights.extend(frame.row(v, roi.u0, roi.u1).iter().zip(learnt).map(|(&p, &b)| {
                    let change = b - f32::from(p);
                    if change > threshold {
                        change
                    } else {
                        0.0
                    }
                }));
            }
            let limits = ChangeLimits {
                min_area_px: self.params.min_area_px,
                max_area_px: self.params.max_area_px,
                threshold_level: self.params.threshold_level(),
            };
            self.blobs.detect(&roi, limits, expected, expected_area_px)
        });
        let alpha = self.params.learning_rate as f32;
        for (b, &p) in self.background.iter_mut().zip(frame.pixels) {
            *b += alpha * (f32::from(p) - *b);
        }
        result
    }

    fn reset(&mut self) {
        self.size = None;
    }

    fn name(&self) -> &'static str {
        "background subtraction"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Image;

    fn floor(seed: u64) -> Image {
        let mut image = Image::flat(64, 64, 140);
        image.noise(2.0, seed);
        image
    }

    #[test]
    fn a_walker_arriving_on_a_learnt_floor_is_found() {
        let mut d = BackgroundSubtraction::new(BackgroundParams::default()).unwrap();
        let roi = floor(0).view().full_roi();
        for seed in 0..30 {
            assert!(
                d.detect(&floor(seed).view(), &roi, None, None).is_none(),
                "frame {seed}"
            );
        }
        assert_eq!(d.background().len(), 64 * 64);
        assert!(d.background().iter().all(|b| (b - 140.0).abs() < 4.0));
        let centre = Vec2::new(30.4, 33.7);
        let mut walker = floor(99);
        walker.ellipse(centre, 8.0, 2.5, 0.5, 28.0);
        let found = d.detect(&walker.view(), &roi, None, None).expect("foreground");
        assert!(
            found.position_px.distance(centre) < 0.1,
            "{:?}",
            found.position_px
        );
        assert_eq!(found.confidence, 1.0);
        assert_eq!(d.name(), "background subtraction");
    }

    #[test]
    fn a_walker_that_stays_fades_into_the_background() {
        let mut d = BackgroundSubtraction::new(BackgroundParams::default()).unwrap();
        let mut image = floor(0);
        let roi = image.view().full_roi();
        d.detect(&image.view(), &roi, None, None);
        image.ellipse(Vec2::new(32.0, 32.0), 8.0, 2.5, 0.0, 28.0);
        assert!(d.detect(&image.view(), &roi, None, None).is_some());
        let seen = (0..200)
            .filter(|_| d.detect(&image.view(), &roi, None, None).is_some())
            .count();
        assert!(seen < 100, "still foreground after {seen} frames");
        assert!(d.detect(&image.view(), &roi, None, None).is_none());
    }

    #[test]
    fn reset_forgets_and_bad_inputs_give_none() {
        let mut d = BackgroundSubtraction::new(BackgroundParams::default()).unwrap();
        let image = floor(0);
        let roi = image.view().full_roi();
        d.detect(&image.view(), &roi, None, None);
        d.reset();
        assert!(d.background().is_empty());
        let malformed = GrayView {
            width: 64,
            height: 64,
            pixels: &image.pixels[..10],
        };
        assert!(d.detect(&malformed, &roi, None, None).is_none());
        assert!(d.background().is_empty());
        d.detect(&image.view(), &roi, None, None);
        let outside = Roi {
            u0: 64,
            v0: 64,
            u1: 80,
            v1: 80,
        };
        assert!(d.detect(&image.view(), &outside, None, None).is_none());
    }

    #[test]
    fn parameters_are_checked_by_name() {
        let d = BackgroundParams::default();
        let name = |p: BackgroundParams| match p.validate() {
            Err(VisionError::InvalidParameter { parameter, .. }) => parameter,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            name(BackgroundParams {
                learning_rate: 0.0,
                ..d
            }),
            "learning_rate"
        );
        assert_eq!(
            name(BackgroundParams {
                learning_rate: 1.5,
                ..d
            }),
            "learning_rate"
        );
        assert_eq!(
            name(BackgroundParams {
                noise_sigma_level: -1.0,
                ..d
            }),
            "noise_sigma_level"
        );
        assert_eq!(
            name(BackgroundParams {
                threshold_sigmas: f64::INFINITY,
                ..d
            }),
            "threshold_sigmas"
        );
        assert_eq!(name(BackgroundParams { min_area_px: 0, ..d }), "min_area_px");
        let p: BackgroundParams = toml::from_str("learning_rate = 0.1").unwrap();
        assert_eq!(p.learning_rate, 0.1);
        assert!(toml::from_str::<BackgroundParams>("alpha = 0.1").is_err());
    }
}
