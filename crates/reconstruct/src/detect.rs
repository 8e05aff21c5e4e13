//! Finding the walker in every frame, offline: where the real-time tracker
//! had one frame's budget and a narrow ROI, this may look wider, use the
//! camera's motion to predict, and judge each detection against the run's
//! typical walker.
//!
//! Per frame: the expected pixel is the real-time detection if the recording
//! has one, else the previous frame's detection carried by the camera's
//! motion, else nothing (the whole frame is searched). The threshold
//! detector (`vision::ThresholdDetector`: local Otsu, compact blobs, a
//! coverage-weighted centroid) runs in a square ROI of side
//! `2 * roi_half_px + 1` around it, and if that finds nothing, once more over
//! the whole frame. A detection is *doubtful* when its confidence is below
//! `min_confidence`, its area is off the running median by more than the
//! factor `max_area_ratio`, or (judged later, on the ground) the walker would
//! have moved faster than `max_speed_m_s`.

use geometry::Vec2;
use serde::{Deserialize, Serialize};
use vision::{Detection, Detector, GrayView, Roi, ThresholdDetector, ThresholdParams};

use crate::ReconstructError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionParams {
    pub threshold: ThresholdParams,
    /// Half side of the search square around the expected pixel, pixels.
    pub roi_half_px: f64,
    /// Detections below this confidence are doubtful (0 to 1).
    pub min_confidence: f64,
    /// A detection whose area differs from the run's median by more than
    /// this factor (either way) is doubtful.
    pub max_area_ratio: f64,
    /// Faster than this, a jump between frames is doubtful, m/s.
    pub max_speed_m_s: f64,
    /// Radius of the disc around the walker that visual odometry ignores, pixels.
    pub mask_radius_px: f64,
}

impl Default for DetectionParams {
    fn default() -> Self {
        Self {
            threshold: ThresholdParams::default(),
            roi_half_px: 48.0,
            min_confidence: 0.2,
            max_area_ratio: 2.0,
            max_speed_m_s: 0.3,
            mask_radius_px: 30.0,
        }
    }
}

impl DetectionParams {
    pub fn validate(&self) -> Result<(), ReconstructError> {
        let positive = |name: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ReconstructError::InvalidParameter {
                    name,
                    message: format!("must be positive, is {value}"),
                })
            }
        };
        positive("detection.roi_half_px", self.roi_half_px)?;
        positive("detection.max_speed_m_s", self.max_speed_m_s)?;
        positive("detection.mask_radius_px", self.mask_radius_px)?;
        if !(self.max_area_ratio.is_finite() && self.max_area_ratio > 1.0) {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.max_area_ratio",
                message: format!("must be above 1, is {}", self.max_area_ratio),
            });
        }
        if !(0.0..=1.0).contains(&self.min_confidence) {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.min_confidence",
                message: format!("must be within 0 to 1, is {}", self.min_confidence),
            });
        }
        ThresholdDetector::new(self.threshold)?;
        Ok(())
    }
}

/// The per-thread detector; see the module documentation.
pub struct WalkerDetector {
    params: DetectionParams,
    detector: ThresholdDetector,
    /// Areas seen so far, for the expected area (median of the last ones).
    recent_areas: Vec<f64>,
    sorted: Vec<f64>,
}

const AREA_MEMORY: usize = 31;

impl WalkerDetector {
    pub fn new(params: DetectionParams) -> Result<Self, ReconstructError> {
        params.validate()?;
        Ok(Self {
            detector: ThresholdDetector::new(params.threshold)?,
            params,
            recent_areas: Vec::with_capacity(AREA_MEMORY),
            sorted: Vec::with_capacity(AREA_MEMORY),
        })
    }

    pub fn params(&self) -> &DetectionParams {
        &self.params
    }

    /// The median area of the recent detections, pixels.
    pub fn expected_area_px(&mut self) -> Option<f64> {
        if self.recent_areas.is_empty() {
            return None;
        }
        self.sorted.clear();
        self.sorted.extend_from_slice(&self.recent_areas);
        self.sorted.sort_by(f64::total_cmp);
        Some(self.sorted[self.sorted.len() / 2])
    }

    /// Finds the walker near `expected` (anywhere without it); returns the
    /// detection and whether it is doubtful by confidence or area.
    pub fn detect(&mut self, frame: &GrayView<'_>, expected: Option<Vec2>) -> Option<(Detection, bool)> {
        let area = self.expected_area_px();
        let near = expected
            .and_then(|e| Roi::around(e, self.params.roi_half_px, frame.width, frame.height))
            .and_then(|roi| self.detector.detect(frame, &roi, expected, area));
        let found = near.or_else(|| self.detector.detect(frame, &frame.full_roi(), expected, area))?;
        let area_ok = area.is_none_or(|a| {
            let ratio = found.area_px / a;
            ratio <= self.params.max_area_ratio && ratio >= 1.0 / self.params.max_area_ratio
        });
        let doubtful = found.confidence < self.params.min_confidence || !area_ok;
        if !doubtful {
            if self.recent_areas.len() == AREA_MEMORY {
                self.recent_areas.remove(0);
            }
            self.recent_areas.push(found.area_px);
        }
        Some((found, doubtful))
    }
}
