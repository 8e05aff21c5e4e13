//! Frame differencing: the walker is where the image changed since the
//! previous frame.
//!
//! Inside the ROI, a pixel changed if `|I_k - I_{k-1}| > threshold_level`
//! (grey levels); the changed pixels form 8-connected components weighted
//! by `|I_k - I_{k-1}|` ([`crate::blob`]), and the one nearest `expected`
//! (or the heaviest) with an area in `[min_area_px, max_area_px]` is
//! reported: its weighted centroid, area, shape, and confidence
//! `clamp(mean change / threshold - 1, 0, 1) * size_match`.
//!
//! The detector keeps its own copy of the whole previous frame (so the ROI
//! may move between frames), written in place: no allocation after the
//! first frame. The first frame, and the first after a change of frame
//! size or a [`Detector::reset`], only fills that copy and returns `None`.
//! Cost: `O(N)` over the ROI plus one copy of the frame, `memcpy` speed.
//!
//! Noise: the difference of two frames has `sqrt(2)` times the sensor
//! noise (2.8 grey levels for the simulated camera), so the default
//! threshold of 20 is about 7 sigma.
//!
//! Measured on the `atta` preset in a 64 x 64 ROI (300 frames), robot
//! standing: found in 69 % of frames, median error 2.1 px (the ant moves
//! about a pixel a frame, so only its outline changes).
//!
//! Failure cases: **a moving camera makes the whole floor change**, and the
//! floor texture's edges then form components everywhere (use the
//! threshold detector while the robot moves); a walker that stands still
//! vanishes; a walker that moved by less than its length shows only the
//! crescents at its front and back (the changed region joins the old and
//! the new place, so the centroid lags by about half a frame's displacement).

use serde::{Deserialize, Serialize};

use crate::blob::{ChangeBlobs, ChangeLimits};
use crate::error::{require_area_range, require_level, VisionError};
use crate::{Detection, Detector, GrayView, Roi};
use geometry::Vec2;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DifferencingParams {
    /// A pixel changed if its grey level moved by more than this.
    pub threshold_level: f64,
    /// Smallest changed component kept, pixels.
    pub min_area_px: u32,
    /// Largest changed component kept, pixels.
    pub max_area_px: u32,
}

impl Default for DifferencingParams {
    fn default() -> Self {
        Self {
            threshold_level: 20.0,
            min_area_px: 10,
            max_area_px: 2000,
        }
    }
}

impl DifferencingParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        require_level("threshold_level", self.threshold_level)?;
        require_area_range(("min_area_px", "max_area_px"), self.min_area_px, self.max_area_px)
    }
}

/// The frame-differencing detector of the module doc.
#[derive(Debug)]
pub struct FrameDifferencing {
    params: DifferencingParams,
    previous: Vec<u8>,
    /// Size of the frame in `previous`, `None` before the first frame.
    previous_size: Option<(u32, u32)>,
    blobs: ChangeBlobs,
}

impl FrameDifferencing {
    pub fn new(params: DifferencingParams) -> Result<Self, VisionError> {
        params.validate()?;
        Ok(Self {
            params,
            previous: Vec::new(),
            previous_size: None,
            blobs: ChangeBlobs::default(),
        })
    }

    pub fn params(&self) -> &DifferencingParams {
        &self.params
    }
}

impl Detector for FrameDifferencing {
    fn detect(
        &mut self,
        frame: &GrayView<'_>,
        roi: &Roi,
        expected: Option<Vec2>,
        expected_area_px: Option<f64>,
    ) -> Option<Detection> {
        // A malformed or empty frame is not kept.
        frame.clip(&frame.full_roi())?;
        let size = (frame.width, frame.height);
        let result = match (self.previous_size == Some(size), frame.clip(roi)) {
            (true, Some(roi)) => {
                let threshold = self.params.threshold_level as f32;
                let weights = &mut self.blobs.weights;
                weights.clear();
                for v in roi.v0..roi.v1 {
                    let start = v as usize * frame.width as usize;
                    let old = &self.previous[start + roi.u0 as usize..start + roi.u1 as usize];
                    weights.extend(frame.row(v, roi.u0, roi.u1).iter().zip(old).map(|(&new, &old)| {
                        let change = f32::from(new.abs_diff(old));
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
                    threshold_level: self.params.threshold_level,
                };
                self.blobs.detect(&roi, limits, expected, expected_area_px)
            }
            _ => None,
        };
        self.previous.clear();
        self.previous.extend_from_slice(frame.pixels);
        self.previous_size = Some(size);
        result
    }

    fn reset(&mut self) {
        self.previous_size = None;
    }

    fn name(&self) -> &'static str {
        "frame differencing"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Image;

    fn scene(centre: Vec2, seed: u64) -> Image {
        let mut image = Image::flat(64, 64, 140);
        image.ellipse(centre, 8.0, 2.5, 0.0, 28.0).noise(2.0, seed);
        image
    }

    #[test]
    fn the_first_frame_only_primes() {
        let mut d = FrameDifferencing::new(DifferencingParams::default()).unwrap();
        let image = scene(Vec2::new(30.0, 30.0), 1);
        let view = image.view();
        assert!(d.detect(&view, &view.full_roi(), None, None).is_none());
        // The same scene again (new noise): nothing changed.
        let again = scene(Vec2::new(30.0, 30.0), 2);
        assert!(d.detect(&again.view(), &view.full_roi(), None, None).is_none());
        assert_eq!(d.name(), "frame differencing");
    }

    #[test]
    fn a_jump_shows_both_places_and_expectation_picks_one() {
        let mut d = FrameDifferencing::new(DifferencingParams::default()).unwrap();
        let (old, new) = (Vec2::new(16.0, 20.0), Vec2::new(44.0, 40.0));
        let first = scene(old, 1);
        let roi = first.view().full_roi();
        assert!(d.detect(&first.view(), &roi, None, None).is_none());
        let second = scene(new, 2);
        let found = d
            .detect(&second.view(), &roi, Some(Vec2::new(40.0, 40.0)), None)
            .expect("changed");
        assert!(found.position_px.distance(new) < 0.2, "{:?}", found.position_px);
        assert!(found.confidence > 0.9);
        // The old place changed as much: it is found when expected there.
        let mut d2 = FrameDifferencing::new(DifferencingParams::default()).unwrap();
        d2.detect(&first.view(), &roi, None, None);
        let ghost = d2.detect(&second.view(), &roi, Some(old), None).expect("changed");
        assert!(ghost.position_px.distance(old) < 0.2);
    }

    #[test]
    fn reset_and_size_changes_start_again_and_bad_rois_give_none() {
        let mut d = FrameDifferencing::new(DifferencingParams::default()).unwrap();
        let a = scene(Vec2::new(16.0, 20.0), 1);
        let b = scene(Vec2::new(44.0, 40.0), 2);
        let roi = a.view().full_roi();
        d.detect(&a.view(), &roi, None, None);
        d.reset();
        assert!(d.detect(&b.view(), &roi, None, None).is_none());
        // A ROI outside the image gives None but the frame is still kept.
        let outside = Roi {
            u0: 70,
            v0: 0,
            u1: 90,
            v1: 10,
        };
        assert!(d.detect(&a.view(), &outside, None, None).is_none());
        assert!(d.detect(&b.view(), &roi, None, None).is_some());
        let small = Image::flat(32, 32, 140);
        assert!(d.detect(&small.view(), &roi, None, None).is_none());
    }

    #[test]
    fn a_moving_camera_changes_the_whole_floor() {
        // A striped floor shifted by 3 px under a walker that kept its place
        // in the image: every stripe edge changes, and the heaviest change
        // is not the walker.
        let floor = |shift: usize| {
            let mut image = Image::flat(64, 64, 140);
            for (k, p) in image.pixels.iter_mut().enumerate() {
                if ((k % 64) + shift) / 4 % 2 == 0 {
                    *p = 90;
                }
            }
            image.ellipse(Vec2::new(32.0, 32.0), 8.0, 2.5, 0.0, 28.0);
            image
        };
        let mut d = FrameDifferencing::new(DifferencingParams::default()).unwrap();
        let roi = floor(0).view().full_roi();
        d.detect(&floor(0).view(), &roi, None, None);
        let moved = d.detect(&floor(3).view(), &roi, None, None);
        assert!(
            moved.is_none_or(|m| m.position_px.distance(Vec2::new(32.0, 32.0)) > 5.0),
            "{moved:?}"
        );
    }

    #[test]
    fn parameters_are_checked_by_name() {
        let d = DifferencingParams::default();
        let name = |p: DifferencingParams| match p.validate() {
            Err(VisionError::InvalidParameter { parameter, .. }) => parameter,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            name(DifferencingParams {
                threshold_level: 0.0,
                ..d
            }),
            "threshold_level"
        );
        assert_eq!(name(DifferencingParams { min_area_px: 0, ..d }), "min_area_px");
        assert_eq!(name(DifferencingParams { max_area_px: 5, ..d }), "max_area_px");
        let p: DifferencingParams = toml::from_str("threshold_level = 12.5").unwrap();
        assert_eq!(p.threshold_level, 12.5);
        assert!(toml::from_str::<DifferencingParams>("threshold = 12").is_err());
    }
}
