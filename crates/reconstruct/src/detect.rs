//! The settings of finding the walker offline (the `[detection]` table of
//! `reconstruct --config`), in physical units: the pixel sizes follow from
//! the walker's body length and the camera's metres per pixel, so footage
//! at 63 px/cm works like 0.63 mm/px. The finding itself is `locate` (what
//! moves against the floor, followed on the ground) over `motion` (the
//! aligned differences).

use serde::{Deserialize, Serialize};
use vision::{ThresholdDetector, ThresholdParams};

use crate::motion::MotionParams;
use crate::ReconstructError;

/// Whether the walker is darker or brighter than the floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolarityChoice {
    /// Found from what moves (or from the start pixel's surroundings).
    Auto,
    /// The walker is darker than the floor.
    Dark,
    /// The walker is brighter than the floor (infrared light).
    Bright,
}

/// How the walker is found in the recorded frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectionParams {
    /// The walker's body length, millimetres (Atta workers: about 10 to 15).
    pub walker_length_mm: f64,
    /// Whether the walker is darker or brighter than the floor.
    pub polarity: PolarityChoice,
    /// Where the walker is, when a person points at it: `[u, v]` pixels in
    /// frame `start_frame`; without it the walker is acquired by its motion.
    pub start_pixel: Option<[f64; 2]>,
    /// The frame index `start_pixel` refers to.
    pub start_frame: u64,
    /// The aligned differences (`motion`).
    pub motion: MotionParams,
    /// A frame is compared with the frames this far before and after it, s.
    pub view_offsets_s: Vec<f64>,
    /// Acquisition looks for a moving walker in windows this long, s.
    pub acquire_window_s: f64,
    /// The fastest the walker is followed at between frames, m/s.
    pub gate_speed_m_s: f64,
    /// The threshold detector that looks at a paused walker; its pixel
    /// sizes and contrast are set from the walker's size and the learned
    /// contrast, the rest is taken from here.
    pub threshold: ThresholdParams,
    /// A detection whose area differs from the run's median by more than
    /// this factor (either way) is doubtful.
    pub max_area_ratio: f64,
    /// A detection measured with less than this fraction of the walker's
    /// usual area (the median of its recent detections) is seen only in
    /// part, its centre uncertain: doubtful.
    pub min_area_fraction: f64,
    /// A refined walker shorter along its axis than this fraction of its
    /// usual length (the median of its recent refined detections) is seen
    /// only in part, though the part seen may hold most of its area (a
    /// walker over floor of its own grey: the visible end's coverage
    /// spreads onto the floor around it): doubtful.
    pub min_length_fraction: f64,
    /// Faster than this, a jump between frames is doubtful, m/s.
    pub max_speed_m_s: f64,
    /// A motion candidate whose peak difference (grey levels) is under
    /// this fraction of the walker's learned contrast is not the walker:
    /// where nothing moves and the noise all but vanishes (a still camera
    /// over a still walker, H.264 copying the blocks of a frozen view),
    /// a few grey levels of re-coding stand out of a noise floor of half a
    /// level, and would otherwise win the gate over the walker itself.
    pub min_contrast_fraction: f64,
    /// A refined walker whose body-frame shape correlates with the run's
    /// template (`template`: learned from the confident frames) at under
    /// this fraction of the confident frames' median score does not look
    /// like the walker: doubtful. 0 turns the check off.
    pub min_template_score: f64,
}

impl Default for DetectionParams {
    fn default() -> Self {
        Self {
            walker_length_mm: 12.0,
            polarity: PolarityChoice::Auto,
            start_pixel: None,
            start_frame: 0,
            motion: MotionParams::default(),
            view_offsets_s: vec![0.5, 1.0, 2.0, 4.0],
            acquire_window_s: 10.0,
            gate_speed_m_s: 0.1,
            threshold: ThresholdParams::default(),
            max_area_ratio: 3.0,
            min_area_fraction: 0.65,
            min_length_fraction: 0.8,
            max_speed_m_s: 0.3,
            min_contrast_fraction: 0.3,
            min_template_score: 0.75,
        }
    }
}

impl DetectionParams {
    /// `Err` naming the first parameter out of range.
    pub fn validate(&self) -> Result<(), ReconstructError> {
        let positive = |name: &'static str, value: f64| {
            config::limits::positive(value)
                .map(|_| ())
                .map_err(|_| ReconstructError::InvalidParameter {
                    name,
                    message: format!("must be a positive number, is {value}"),
                })
        };
        positive("detection.walker_length_mm", self.walker_length_mm)?;
        if self.walker_length_mm > 500.0 {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.walker_length_mm",
                message: format!(
                    "{} mm is no millimetric walker (at most 500)",
                    self.walker_length_mm
                ),
            });
        }
        positive("detection.acquire_window_s", self.acquire_window_s)?;
        positive("detection.gate_speed_m_s", self.gate_speed_m_s)?;
        positive("detection.max_speed_m_s", self.max_speed_m_s)?;
        positive("detection.motion.k_noise", self.motion.k_noise)?;
        if self.motion.min_views == 0 {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.motion.min_views",
                message: "must be at least 1".to_string(),
            });
        }
        if self.view_offsets_s.is_empty() || self.view_offsets_s.len() > 16 {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.view_offsets_s",
                message: format!("give 1 to 16 offsets, not {}", self.view_offsets_s.len()),
            });
        }
        for &offset in &self.view_offsets_s {
            positive("detection.view_offsets_s", offset)?;
            if offset > 60.0 {
                return Err(ReconstructError::InvalidParameter {
                    name: "detection.view_offsets_s",
                    message: format!("{offset} s is more than a minute"),
                });
            }
        }
        if !(self.min_contrast_fraction.is_finite() && (0.0..1.0).contains(&self.min_contrast_fraction)) {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.min_contrast_fraction",
                message: format!(
                    "must be at least 0 and below 1, is {}",
                    self.min_contrast_fraction
                ),
            });
        }
        if !(self.max_area_ratio.is_finite() && self.max_area_ratio > 1.0) {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.max_area_ratio",
                message: format!("must be above 1, is {}", self.max_area_ratio),
            });
        }
        if !(self.min_area_fraction.is_finite()
            && self.min_area_fraction > 0.0
            && self.min_area_fraction < 1.0)
        {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.min_area_fraction",
                message: format!("must be between 0 and 1, is {}", self.min_area_fraction),
            });
        }
        if !(self.min_length_fraction.is_finite()
            && self.min_length_fraction > 0.0
            && self.min_length_fraction < 1.0)
        {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.min_length_fraction",
                message: format!("must be between 0 and 1, is {}", self.min_length_fraction),
            });
        }
        if !(self.min_template_score.is_finite() && (0.0..1.0).contains(&self.min_template_score)) {
            return Err(ReconstructError::InvalidParameter {
                name: "detection.min_template_score",
                message: format!("must be at least 0 and under 1, is {}", self.min_template_score),
            });
        }
        if let Some([u, v]) = self.start_pixel {
            if !(u.is_finite() && v.is_finite()) {
                return Err(ReconstructError::InvalidParameter {
                    name: "detection.start_pixel",
                    message: format!("({u}, {v}) is not a pixel"),
                });
            }
        }
        ThresholdDetector::new(self.threshold)?;
        Ok(())
    }

    /// The walker's body length in pixels at `m_per_px`.
    pub fn length_px(&self, m_per_px: f64) -> f64 {
        self.walker_length_mm * 1e-3 / m_per_px
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_values_are_refused_by_name() {
        let bad = [
            DetectionParams {
                walker_length_mm: 0.0,
                ..Default::default()
            },
            DetectionParams {
                walker_length_mm: f64::NAN,
                ..Default::default()
            },
            DetectionParams {
                walker_length_mm: 2000.0,
                ..Default::default()
            },
            DetectionParams {
                view_offsets_s: vec![],
                ..Default::default()
            },
            DetectionParams {
                view_offsets_s: vec![1.0, -2.0],
                ..Default::default()
            },
            DetectionParams {
                max_area_ratio: 0.5,
                ..Default::default()
            },
            DetectionParams {
                start_pixel: Some([f64::INFINITY, 3.0]),
                ..Default::default()
            },
        ];
        for params in bad {
            assert!(params.validate().is_err(), "{params:?}");
        }
        DetectionParams::default().validate().unwrap();
    }

    #[test]
    fn sizes_follow_the_body_length_and_the_scale() {
        let params = DetectionParams::default();
        assert!((params.length_px(0.000634) - 18.93).abs() < 0.01);
        assert!((params.length_px(1.0 / 6300.0) - 75.6).abs() < 0.01);
    }
}
