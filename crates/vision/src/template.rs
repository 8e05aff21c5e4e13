//! Template matching: the walker is where the ROI looks most like a
//! picture of it.
//!
//! Template and ROI are first smoothed by the binomial kernel `[1 2 1]^T
//! [1 2 1] / 16`: the walker's sharp edges otherwise make the correlation
//! peak pointed, and the sub-pixel fit below would lock to whole pixels.
//! The score of the template `T` (`n` pixels) placed with its top-left
//! corner at `p` is the normalised cross-correlation
//!
//! ```text
//! NCC(p) = (n S_TI - S_T S_I) / sqrt((n S_TT - S_T^2) (n S_II - S_I^2))
//! ```
//!
//! with `S_I`, `S_II` the sum and sum of squares of the image under the
//! template (from integral images of the ROI, `O(1)` per placement) and
//! `S_TI` the sum of products (a direct `n`-term dot product per
//! placement). NCC is in `[-1, 1]` and blind to the floor's brightness and
//! contrast. The best placement inside the ROI (the template must fit
//! entirely) is refined to sub-pixel by the maximum of the quadratic
//! surface through its 3 x 3 neighbourhood of scores (not two 1-D
//! parabolas: the walker's elongated, tilted correlation peak couples the
//! axes), clamped to half a pixel. The walker is then where it was in the
//! template. Confidence is the NCC peak (clamped at 0); a peak below
//! `min_score` gives `None`.
//!
//! The template is given ([`TemplateMatcher::with_template`]) or cut, a
//! square of side `2 half_size_px + 1` around the first detection of the
//! threshold detector with confidence at least `cut_min_confidence`
//! (until then the threshold detector's answers are returned). Area,
//! length and orientation are those of the walker in the template.
//!
//! Cost: `O(n M)` for `M` placements: 625 x 1600 multiply-adds for a
//! 25 x 25 template in a 64 x 64 ROI, about 0.2 ms (`benches/detect.rs`).
//! Buffers are kept between calls.
//!
//! Measured on the `atta` preset in a 64 x 64 ROI (300 frames, template
//! cut at the first): median error 0.8 px with the camera driving, 1.1 px
//! standing, 94 to 96 % of frames within 2 px, a few jumps of 20 px. On a
//! flat floor with the walker translated, 0.15 px (unit tests).
//!
//! Failure cases: the square template holds the floor around the walker as
//! well, so on a textured floor the match is pulled towards where that
//! floor matches best; the walker turning (NCC drops fast beyond ~20
//! degrees: call [`Detector::reset`] to cut a new template) or changing
//! posture; a walker nearer the ROI's border than `half_size_px` (the
//! template cannot be placed there); floor texture that resembles the
//! walker.

use serde::{Deserialize, Serialize};

use crate::error::VisionError;
use crate::threshold::{ThresholdDetector, ThresholdParams};
use crate::{Detection, Detector, GrayView, Roi};
use geometry::Vec2;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TemplateParams {
    /// A cut template is `2 half_size_px + 1` pixels square.
    pub half_size_px: u32,
    /// The smallest NCC peak reported (-1 to 1).
    pub min_score: f64,
    /// A threshold detection must be at least this confident to be cut as the template.
    pub cut_min_confidence: f64,
    /// The threshold detector that finds the walker to cut, and checks a given template.
    pub threshold: ThresholdParams,
}

impl Default for TemplateParams {
    fn default() -> Self {
        Self {
            half_size_px: 12,
            min_score: 0.5,
            cut_min_confidence: 0.5,
            threshold: ThresholdParams::default(),
        }
    }
}

impl TemplateParams {
    pub fn validate(&self) -> Result<(), VisionError> {
        if !(1..=64).contains(&self.half_size_px) {
            return Err(VisionError::invalid(
                "half_size_px",
                f64::from(self.half_size_px),
                "must be between 1 and 64 pixels",
            ));
        }
        if !(-1.0..=1.0).contains(&self.min_score) {
            return Err(VisionError::invalid(
                "min_score",
                self.min_score,
                "must be between -1 and 1",
            ));
        }
        if !(0.0..=1.0).contains(&self.cut_min_confidence) {
            return Err(VisionError::invalid(
                "cut_min_confidence",
                self.cut_min_confidence,
                "must be between 0 and 1",
            ));
        }
        self.threshold.validate()
    }
}

/// A picture of the walker, ready to correlate.
#[derive(Debug, Clone)]
struct Template {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
    sum: f64,
    /// `sqrt(n S_TT - S_T^2)`, positive.
    spread: f64,
    /// Walker position minus the template's top-left pixel, pixels.
    walker_offset: Vec2,
    walker: Detection,
}

impl Template {
    /// The picture `raw` (`width x height`), smoothed; `None` for a flat
    /// picture (no correlation is defined).
    fn new(width: usize, height: usize, raw: &[u8], walker: Detection, top_left: Vec2) -> Option<Self> {
        let mut pixels = Vec::with_capacity(raw.len());
        smooth(raw, width, height, &mut pixels);
        let n = pixels.len() as f64;
        let sum: f64 = pixels.iter().map(|&p| f64::from(p)).sum();
        let sum_sq: f64 = pixels.iter().map(|&p| f64::from(p) * f64::from(p)).sum();
        let spread = (n * sum_sq - sum * sum).max(0.0).sqrt();
        (spread > 0.0).then(|| Self {
            width,
            height,
            pixels,
            sum,
            spread,
            walker_offset: walker.position_px - top_left,
            walker,
        })
    }
}

/// The template matcher of the module doc.
#[derive(Debug)]
pub struct TemplateMatcher {
    params: TemplateParams,
    template: Option<Template>,
    /// A given template survives [`Detector::reset`]; a cut one does not.
    given: bool,
    threshold: ThresholdDetector,
    /// The ROI as it is, then smoothed.
    raw: Vec<u8>,
    patch: Vec<u8>,
    /// Integral images of the smoothed ROI, `(rw + 1) x (rh + 1)`.
    integral: Vec<u32>,
    integral_sq: Vec<u64>,
    scores: Vec<f32>,
}

impl TemplateMatcher {
    /// A matcher that cuts its template from the first good detection.
    pub fn new(params: TemplateParams) -> Result<Self, VisionError> {
        params.validate()?;
        Ok(Self {
            params,
            template: None,
            given: false,
            threshold: ThresholdDetector::new(params.threshold)?,
            raw: Vec::new(),
            patch: Vec::new(),
            integral: Vec::new(),
            integral_sq: Vec::new(),
            scores: Vec::new(),
        })
    }

    /// A matcher with a given template, which must show the walker: the
    /// threshold detector must find it there (its position in the template
    /// is where matches report the walker).
    pub fn with_template(params: TemplateParams, template: &GrayView<'_>) -> Result<Self, VisionError> {
        let mut matcher = Self::new(params)?;
        let invalid = |reason| VisionError::InvalidTemplate {
            width_px: template.width,
            height_px: template.height,
            reason,
        };
        if template.clip(&template.full_roi()).is_none() || template.width < 3 || template.height < 3 {
            return Err(invalid("must hold width x height pixels, at least 3 x 3"));
        }
        let centre = Vec2::new(
            0.5 * f64::from(template.width - 1),
            0.5 * f64::from(template.height - 1),
        );
        let walker = matcher
            .threshold
            .detect(template, &template.full_roi(), Some(centre), None)
            .ok_or(invalid("shows no dark blob that the threshold detector finds"))?;
        let t = Template::new(
            template.width as usize,
            template.height as usize,
            template.pixels,
            walker,
            Vec2::ZERO,
        )
        .ok_or(invalid("is flat"))?;
        matcher.template = Some(t);
        matcher.given = true;
        Ok(matcher)
    }

    pub fn params(&self) -> &TemplateParams {
        &self.params
    }

    /// Whether a template is held (given, or cut from a detection).
    pub fn has_template(&self) -> bool {
        self.template.is_some()
    }

    /// Cuts the template around a detection, if the square fits in the frame.
    fn cut(&self, frame: &GrayView<'_>, walker: Detection) -> Option<Template> {
        let h = i64::from(self.params.half_size_px);
        let (cu, cv) = (
            walker.position_px.x.round() as i64,
            walker.position_px.y.round() as i64,
        );
        let (u0, v0) = (cu - h, cv - h);
        let side = 2 * h + 1;
        if u0 < 0 || v0 < 0 || u0 + side > i64::from(frame.width) || v0 + side > i64::from(frame.height) {
            return None;
        }
        let (u0, v0, side) = (u0 as u32, v0 as u32, side as u32);
        let pixels: Vec<u8> = (v0..v0 + side)
            .flat_map(|v| frame.row(v, u0, u0 + side).iter().copied())
            .collect();
        let top_left = Vec2::new(f64::from(u0), f64::from(v0));
        Template::new(side as usize, side as usize, &pixels, walker, top_left)
    }

    /// Copies `roi`, smooths it into `self.patch` and fills its integral images.
    fn prepare(&mut self, frame: &GrayView<'_>, roi: &Roi) {
        let (rw, rh) = (roi.width() as usize, roi.height() as usize);
        self.raw.clear();
        for v in roi.v0..roi.v1 {
            self.raw.extend_from_slice(frame.row(v, roi.u0, roi.u1));
        }
        smooth(&self.raw, rw, rh, &mut self.patch);
        let stride = rw + 1;
        self.integral.clear();
        self.integral.resize(stride * (rh + 1), 0);
        self.integral_sq.clear();
        self.integral_sq.resize(stride * (rh + 1), 0);
        for j in 0..rh {
            let (mut row_sum, mut row_sq) = (0u32, 0u64);
            for (i, &p) in self.patch[j * rw..(j + 1) * rw].iter().enumerate() {
                row_sum += u32::from(p);
                row_sq += u64::from(p) * u64::from(p);
                let at = (j + 1) * stride + i + 1;
                self.integral[at] = self.integral[at - stride] + row_sum;
                self.integral_sq[at] = self.integral_sq[at - stride] + row_sq;
            }
        }
    }
}

/// `out` = `src` (`w x h`, row-major) smoothed by the binomial kernel
/// `[1 2 1]^T [1 2 1] / 16`, rounded, edges repeated.
fn smooth(src: &[u8], w: usize, h: usize, out: &mut Vec<u8>) {
    out.clear();
    out.resize(w * h, 0);
    let at = |i: usize, j: usize| u32::from(src[j * w + i]);
    for j in 0..h {
        let (up, down) = (j.saturating_sub(1), (j + 1).min(h - 1));
        for i in 0..w {
            let (left, right) = (i.saturating_sub(1), (i + 1).min(w - 1));
            let column = |i| at(i, up) + 2 * at(i, j) + at(i, down);
            let sum = column(left) + 2 * column(i) + column(right);
            out[j * w + i] = ((sum + 8) >> 4) as u8;
        }
    }
}

/// The sum over the `size` window at `corner` of an integral image with
/// row stride `stride`: `(D - B) - (C - A)`, each difference non-negative.
fn window_sum<T: Copy + Into<u64>>(
    table: &[T],
    stride: usize,
    corner: (usize, usize),
    size: (usize, usize),
) -> f64 {
    let ((x, y), (w, h)) = (corner, size);
    let at = |x: usize, y: usize| table[y * stride + x].into();
    let (a, b, c, d) = (at(x, y), at(x + w, y), at(x, y + h), at(x + w, y + h));
    ((d - b) - (c - a)) as f64
}

/// Sub-pixel offset `(dx, dy)` of the maximum of the quadratic
/// `a + b x + c y + d x^2 + e x y + f y^2` through a 3 x 3 neighbourhood
/// (`s[row][column]`, centre at `[1][1]`), from its finite differences:
/// the solution of `[2d e; e 2f] [x y]^T = -[b c]^T`, each coordinate
/// clamped to half a pixel; `(0, 0)` where the quadratic has no maximum.
fn quadratic_peak(s: &[[f64; 3]; 3]) -> (f64, f64) {
    let b = 0.5 * (s[1][2] - s[1][0]);
    let c = 0.5 * (s[2][1] - s[0][1]);
    let dxx = s[1][2] - 2.0 * s[1][1] + s[1][0];
    let dyy = s[2][1] - 2.0 * s[1][1] + s[0][1];
    let dxy = 0.25 * (s[2][2] - s[2][0] - s[0][2] + s[0][0]);
    let det = dxx * dyy - dxy * dxy;
    if !(dxx < 0.0 && det > 0.0) {
        return (0.0, 0.0);
    }
    let x = (-b * dyy + c * dxy) / det;
    let y = (-c * dxx + b * dxy) / det;
    (x.clamp(-0.5, 0.5), y.clamp(-0.5, 0.5))
}

impl Detector for TemplateMatcher {
    fn detect(
        &mut self,
        frame: &GrayView<'_>,
        roi: &Roi,
        expected: Option<Vec2>,
        expected_area_px: Option<f64>,
    ) -> Option<Detection> {
        let Some(template) = self.template.take() else {
            let walker = self.threshold.detect(frame, roi, expected, expected_area_px)?;
            if walker.confidence >= self.params.cut_min_confidence {
                self.template = self.cut(frame, walker);
            }
            return Some(walker);
        };
        let result = self.correlate(frame, roi, &template);
        self.template = Some(template);
        result
    }

    fn reset(&mut self) {
        if !self.given {
            self.template = None;
        }
    }

    fn name(&self) -> &'static str {
        "template matching"
    }
}

impl TemplateMatcher {
    /// The NCC peak of `template` in `roi` as a detection (module doc).
    fn correlate(&mut self, frame: &GrayView<'_>, roi: &Roi, template: &Template) -> Option<Detection> {
        let roi = frame.clip(roi)?;
        let (rw, rh) = (roi.width() as usize, roi.height() as usize);
        let (tw, th) = (template.width, template.height);
        if rw < tw || rh < th {
            return None;
        }
        self.prepare(frame, &roi);
        let (nx, ny) = (rw - tw + 1, rh - th + 1);
        let n = (tw * th) as f64;
        let stride = rw + 1;
        self.scores.clear();
        let mut best = (f32::NEG_INFINITY, 0usize);
        for oy in 0..ny {
            for ox in 0..nx {
                let mut cross = 0u32;
                for (ty, t_row) in template.pixels.chunks_exact(tw).enumerate() {
                    let start = (oy + ty) * rw + ox;
                    let i_row = &self.patch[start..start + tw];
                    cross += t_row
                        .iter()
                        .zip(i_row)
                        .map(|(&t, &i)| u32::from(t) * u32::from(i))
                        .sum::<u32>();
                }
                let s_i = window_sum(&self.integral, stride, (ox, oy), (tw, th));
                let s_ii = window_sum(&self.integral_sq, stride, (ox, oy), (tw, th));
                let spread = (n * s_ii - s_i * s_i).max(0.0).sqrt() * template.spread;
                let score = if spread > 0.0 {
                    ((n * f64::from(cross) - template.sum * s_i) / spread) as f32
                } else {
                    0.0
                };
                if score > best.0 {
                    best = (score, self.scores.len());
                }
                self.scores.push(score);
            }
        }
        let (peak, at) = best;
        if f64::from(peak) < self.params.min_score {
            return None;
        }
        let (ox, oy) = (at % nx, at / nx);
        let (dx, dy) = if (1..nx - 1).contains(&ox) && (1..ny - 1).contains(&oy) {
            let mut around = [[0.0; 3]; 3];
            for (j, row) in around.iter_mut().enumerate() {
                for (i, s) in row.iter_mut().enumerate() {
                    *s = f64::from(self.scores[(oy + j - 1) * nx + ox + i - 1]);
                }
            }
            quadratic_peak(&around)
        } else {
            (0.0, 0.0)
        };
        let top_left = Vec2::new(
            f64::from(roi.u0) + ox as f64 + dx,
            f64::from(roi.v0) + oy as f64 + dy,
        );
        Some(Detection {
            position_px: top_left + template.walker_offset,
            confidence: f64::from(peak).clamp(0.0, 1.0),
            ..template.walker
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Image;

    fn scene(centre: Vec2, seed: u64) -> Image {
        let mut image = Image::flat(96, 96, 140);
        image.ellipse(centre, 8.0, 2.5, 0.3, 28.0).noise(2.0, seed);
        image
    }

    #[test]
    fn the_template_is_cut_then_followed_sub_pixel() {
        let mut m = TemplateMatcher::new(TemplateParams::default()).unwrap();
        assert!(!m.has_template());
        let first = scene(Vec2::new(40.3, 44.6), 1);
        let roi = first.view().full_roi();
        let cut = m
            .detect(&first.view(), &roi, None, None)
            .expect("threshold detection");
        assert!(m.has_template());
        for (k, shift) in [(0.0, 0.0), (2.3, -1.6), (-3.5, 4.25), (6.0, 0.5)]
            .into_iter()
            .enumerate()
        {
            let centre = Vec2::new(40.3 + shift.0, 44.6 + shift.1);
            let image = scene(centre, 10 + k as u64);
            let found = m.detect(&image.view(), &roi, None, None).expect("matched");
            assert!(
                found.position_px.distance(centre) < 0.15,
                "{centre:?}: {:?}",
                found.position_px
            );
            assert!(found.confidence > 0.9, "{}", found.confidence);
            assert_eq!(found.area_px, cut.area_px);
        }
        m.reset();
        assert!(!m.has_template());
        assert_eq!(m.name(), "template matching");
    }

    #[test]
    fn a_given_template_is_checked_and_kept() {
        let mut picture = Image::flat(25, 25, 140);
        picture.ellipse(Vec2::new(12.0, 12.0), 8.0, 2.5, 0.3, 28.0);
        let mut m = TemplateMatcher::with_template(TemplateParams::default(), &picture.view()).unwrap();
        m.reset();
        assert!(m.has_template(), "a given template survives reset");
        let centre = Vec2::new(50.7, 38.2);
        let image = scene(centre, 3);
        let found = m
            .detect(&image.view(), &image.view().full_roi(), None, None)
            .expect("matched");
        assert!(
            found.position_px.distance(centre) < 0.15,
            "{:?}",
            found.position_px
        );

        let invalid =
            |image: &Image| match TemplateMatcher::with_template(TemplateParams::default(), &image.view()) {
                Err(VisionError::InvalidTemplate { reason, .. }) => reason,
                other => panic!("{other:?}"),
            };
        assert!(invalid(&Image::flat(25, 25, 140)).contains("no dark blob"));
        assert!(invalid(&Image::flat(2, 2, 140)).contains("3 x 3"));
    }

    #[test]
    fn nothing_like_the_template_gives_none() {
        let mut m = TemplateMatcher::new(TemplateParams::default()).unwrap();
        let first = scene(Vec2::new(40.0, 40.0), 1);
        let roi = first.view().full_roi();
        m.detect(&first.view(), &roi, None, None);
        let mut bare = Image::flat(96, 96, 140);
        bare.noise(2.0, 5);
        assert!(m.detect(&bare.view(), &roi, None, None).is_none());
        // A ROI smaller than the template, or outside the image.
        let small = Roi {
            u0: 30,
            v0: 30,
            u1: 50,
            v1: 50,
        };
        assert!(m.detect(&first.view(), &small, None, None).is_none());
        let outside = Roi {
            u0: 200,
            v0: 0,
            u1: 300,
            v1: 96,
        };
        assert!(m.detect(&first.view(), &outside, None, None).is_none());
    }

    #[test]
    fn no_template_is_cut_at_the_image_border() {
        let mut m = TemplateMatcher::new(TemplateParams::default()).unwrap();
        let image = scene(Vec2::new(9.0, 48.0), 1);
        let found = m.detect(&image.view(), &image.view().full_roi(), None, None);
        assert!(found.is_some());
        assert!(!m.has_template());
    }

    #[test]
    fn quadratic_vertex() {
        // A tilted paraboloid with its maximum at (0.3, -0.2).
        let f = |x: f64, y: f64| {
            let (p, q) = (x - 0.3, y + 0.2);
            -(2.0 * p * p + 1.2 * p * q + 0.5 * q * q)
        };
        let mut s = [[0.0; 3]; 3];
        for (j, row) in s.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                *v = f(i as f64 - 1.0, j as f64 - 1.0);
            }
        }
        let (x, y) = quadratic_peak(&s);
        assert!((x - 0.3).abs() < 1e-12 && (y + 0.2).abs() < 1e-12, "{x} {y}");
        assert_eq!(quadratic_peak(&[[1.0; 3]; 3]), (0.0, 0.0));
    }

    #[test]
    fn parameters_are_checked_by_name() {
        let d = TemplateParams::default();
        let name = |p: TemplateParams| match p.validate() {
            Err(VisionError::InvalidParameter { parameter, .. }) => parameter,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(TemplateParams { half_size_px: 0, ..d }), "half_size_px");
        assert_eq!(name(TemplateParams { min_score: 2.0, ..d }), "min_score");
        assert_eq!(
            name(TemplateParams {
                cut_min_confidence: -0.1,
                ..d
            }),
            "cut_min_confidence"
        );
        let nested = TemplateParams {
            threshold: ThresholdParams {
                ring_px: 0,
                ..d.threshold
            },
            ..d
        };
        assert_eq!(name(nested), "ring_px");
        let p: TemplateParams = toml::from_str("half_size_px = 10\n[threshold]\nmin_area_px = 30").unwrap();
        assert_eq!((p.half_size_px, p.threshold.min_area_px), (10, 30));
    }
}
