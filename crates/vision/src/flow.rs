//! Patch tracking: where each reference feature lies in the current frame,
//! by inverse-compositional Lucas-Kanade on small square patches, coarse to
//! fine over the pyramid, with the patch warped by a known rotation and
//! scale (the prediction of the whole frame's motion) so that only each
//! feature's translation is solved for.
//!
//! For a feature with template `T` (the reference patch, level `L`), offsets
//! `x` on the patch grid, the current level `I`, the fixed linear part
//! `A = s R(φ)` and the current estimate `y` of the feature's position:
//!
//! ```text
//! e(x)  = I(y + A x) - T(x)
//! δ     = H⁻¹ Σ g(x) e(x),   H = Σ g gᵀ,   g = ∇T - mean(∇T)
//! y    <- y - A δ                       (until |δ| < converged_px)
//! ```
//!
//! `g` and `H` come from the template only, so they are computed once per
//! keyframe (inverse compositional) and one iteration costs one bilinear
//! read per patch pixel. Using zero-mean gradients makes the step blind to a
//! brightness offset between the patches (vignetting moves with the view);
//! the match is then judged by the zero-mean normalised cross-correlation
//! of the last iteration. Failure cases: a patch leaving the frame (the
//! feature is lost), a template without texture in two directions at a
//! level (that level is skipped), a wrong prediction beyond the capture
//! range of about the patch radius at the coarsest level (a wrong match,
//! left for the robust fit to reject).

use geometry::Vec2;

use crate::pyramid::{from_level, to_level, Pyramid};

/// Per feature and level: `H⁻¹` as `(h_xx, h_xy, h_yy)`, or `None` where the
/// template has too little texture; and `Σ T'²` for the correlation.
#[derive(Debug, Clone, Copy)]
struct LevelInfo {
    h_inverse: Option<[f32; 3]>,
    template_energy: f32,
}

/// Templates of the reference features and the tracker that finds them.
#[derive(Debug, Clone)]
pub(crate) struct PatchTracker {
    radius: usize,
    levels: usize,
    /// Per feature, per level, per patch pixel: `(T - mean T, g_x, g_y)`.
    templates: Vec<[f32; 3]>,
    info: Vec<LevelInfo>,
    /// Scratch: one template's samples, grown by a pixel.
    block: Vec<f32>,
}

/// Where one feature was found.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Track {
    pub position_px: Vec2,
    /// Zero-mean normalised cross-correlation of the matched patches, -1..1.
    pub correlation: f32,
}

/// Smallest `det H / n²` (mean curvature squared) for a level to be used, (grey/px)⁴.
const MIN_MEAN_DETERMINANT: f32 = 1e-2;

impl PatchTracker {
    /// A tracker of square patches of side `2 radius + 1` over `levels` levels.
    pub fn new(radius: usize, levels: usize) -> Self {
        Self {
            radius,
            levels,
            templates: Vec::new(),
            info: Vec::new(),
            block: Vec::new(),
        }
    }

    fn patch_len(&self) -> usize {
        (2 * self.radius + 1) * (2 * self.radius + 1)
    }

    /// The margin a feature needs from the frame's edge (level-0 pixels) so
    /// that its template exists on levels 0 and 1. Coarser levels are
    /// skipped for features nearer the edge than their own margin: requiring
    /// them everywhere would give up the frame's rim (48 px at level 3),
    /// where features enter the view.
    pub fn border_px(&self) -> f64 {
        ((self.radius + 2) << (self.levels.min(2) - 1)) as f64
    }

    /// Cuts the templates of `features` out of `reference`. A feature too
    /// near the edge for a level gets no template there.
    pub fn set_templates(&mut self, reference: &Pyramid, features: &[Vec2]) {
        let n = self.patch_len();
        let levels = self.levels.min(reference.levels.len());
        self.levels = levels;
        self.templates.clear();
        self.templates.resize(features.len() * levels * n, [0.0; 3]);
        self.info.clear();
        let r = self.radius as isize;
        for (f, p) in features.iter().enumerate() {
            for level in 0..levels {
                let plane = &reference.levels[level];
                let (cx, cy) = (to_level(p.x as f32, level), to_level(p.y as f32, level));
                let patch = &mut self.templates[(f * levels + level) * n..][..n];
                if !plane.holds(cx, cy, (r + 1) as f32) {
                    self.info.push(LevelInfo {
                        h_inverse: None,
                        template_energy: 0.0,
                    });
                    continue;
                }
                // The patch grown by a pixel, sampled once; values and
                // central differences are read from it.
                let side = 2 * self.radius + 3;
                plane.sample_grid(cx - (r + 1) as f32, cy - (r + 1) as f32, side, &mut self.block);
                let mut k = 0;
                for j in 1..side - 1 {
                    for i in 1..side - 1 {
                        let at = |di: usize, dj: usize| self.block[(j + dj - 1) * side + i + di - 1];
                        patch[k] = [at(1, 1), 0.5 * (at(2, 1) - at(0, 1)), 0.5 * (at(1, 2) - at(1, 0))];
                        k += 1;
                    }
                }
                self.info.push(centre_template(patch));
            }
        }
    }

    /// Tracks feature `feature` from `predicted_px` (level 0) with the patch
    /// warped by `linear = (s cos φ, s sin φ)`, over levels `levels` (the
    /// coarsest first; levels beyond the pyramids are skipped); at most
    /// `max_iterations` steps a level, stopping when a step is under
    /// `converged_px` (level pixels). The result is in level-0 pixels;
    /// `None` when the patch leaves the frame at the finest level.
    #[allow(clippy::too_many_arguments)]
    pub fn track_from(
        &self,
        current: &Pyramid,
        feature: usize,
        predicted_px: Vec2,
        linear: (f32, f32),
        levels: std::ops::RangeInclusive<usize>,
        max_iterations: usize,
        converged_px: f32,
    ) -> Option<Track> {
        let n = self.patch_len();
        let r = self.radius as f32;
        let (a, b) = linear;
        // The warped patch's half extent, plus the bilinear neighbour.
        let half = r * (a.abs() + b.abs()) + 1.0;
        let (mut x0, mut y0) = (predicted_px.x as f32, predicted_px.y as f32);
        let mut correlation = -1.0;
        let finest = *levels.start();
        let coarsest = (*levels.end()).min(self.levels.min(current.levels.len()) - 1);
        for level in (finest..=coarsest).rev() {
            let info = self.info[feature * self.levels + level];
            let Some([hxx, hxy, hyy]) = info.h_inverse else {
                continue;
            };
            let plane = &current.levels[level];
            let patch = &self.templates[(feature * self.levels + level) * n..][..n];
            let (mut x, mut y) = (to_level(x0, level), to_level(y0, level));
            let mut tracked = false;
            for _ in 0..max_iterations {
                if !plane.holds(x, y, half) {
                    break;
                }
                let (mut bx, mut by) = (0.0f32, 0.0f32);
                let (mut sum_i, mut sum_ii, mut sum_it) = (0.0f32, 0.0f32, 0.0f32);
                let mut k = 0;
                let mut dy = -r;
                while dy <= r {
                    // Row start: y + A (-r, dy); a step along the row adds A (1, 0).
                    let mut sx = x - a * r - b * dy;
                    let mut sy = y - b * r + a * dy;
                    for t in &patch[k..k + 2 * self.radius + 1] {
                        let i = plane.sample(sx, sy);
                        let e = i - t[0];
                        bx += t[1] * e;
                        by += t[2] * e;
                        sum_i += i;
                        sum_ii += i * i;
                        sum_it += i * t[0];
                        sx += a;
                        sy += b;
                    }
                    k += 2 * self.radius + 1;
                    dy += 1.0;
                }
                let variance_i = sum_ii - sum_i * sum_i / n as f32;
                correlation = sum_it / (variance_i * info.template_energy).sqrt().max(f32::MIN_POSITIVE);
                let (dx, dy) = (hxx * bx + hxy * by, hxy * bx + hyy * by);
                x -= a * dx - b * dy;
                y -= b * dx + a * dy;
                tracked = true;
                if dx * dx + dy * dy < converged_px * converged_px {
                    break;
                }
            }
            if !tracked && level == finest {
                return None;
            }
            (x0, y0) = (from_level(x, level), from_level(y, level));
        }
        (x0.is_finite() && y0.is_finite()).then_some(Track {
            position_px: Vec2::new(f64::from(x0), f64::from(y0)),
            correlation,
        })
    }
}

/// Makes a patch's values and gradients zero-mean and returns its `H⁻¹`
/// (`None` when `det H` is too small to invert safely) and energy.
fn centre_template(patch: &mut [[f32; 3]]) -> LevelInfo {
    let n = patch.len() as f32;
    let mut mean = [0.0f32; 3];
    for p in patch.iter() {
        for k in 0..3 {
            mean[k] += p[k] / n;
        }
    }
    let (mut hxx, mut hxy, mut hyy, mut energy) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for p in patch.iter_mut() {
        for k in 0..3 {
            p[k] -= mean[k];
        }
        hxx += p[1] * p[1];
        hxy += p[1] * p[2];
        hyy += p[2] * p[2];
        energy += p[0] * p[0];
    }
    let det = hxx * hyy - hxy * hxy;
    let h_inverse = (det > MIN_MEAN_DETERMINANT * n * n).then(|| [hyy / det, -hxy / det, hxx / det]);
    LevelInfo {
        h_inverse,
        template_energy: energy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::GrayView;

    /// A smooth random-looking texture: a sum of sines, 0..255.
    fn texture(x: f64, y: f64) -> f64 {
        128.0
            + 40.0 * (0.31 * x + 0.17 * y).sin()
            + 30.0 * (0.23 * x - 0.41 * y + 1.0).sin()
            + 20.0 * (0.53 * x + 0.11 * y + 2.0).cos()
            + 15.0 * (0.07 * x + 0.61 * y).sin()
    }

    fn pyramid_of(f: impl Fn(f64, f64) -> f64) -> Pyramid {
        let side = 128usize;
        let pixels: Vec<u8> = (0..side * side)
            .map(|k| f((k % side) as f64, (k / side) as f64).round().clamp(0.0, 255.0) as u8)
            .collect();
        let mut p = Pyramid::new(side, side, 3);
        p.build(&GrayView::new(side as u32, side as u32, &pixels).unwrap());
        p
    }

    #[test]
    fn finds_a_shifted_and_rotated_patch_to_a_fraction_of_a_pixel() {
        let reference = pyramid_of(texture);
        // current(q) = reference(M q): a point p of the reference is at M⁻¹ p.
        let (phi, t) = (0.05f64, Vec2::new(3.7, -2.4));
        let (s, c) = phi.sin_cos();
        let current = pyramid_of(|x, y| {
            let q = Vec2::new(c * x - s * y, s * x + c * y) + t;
            texture(q.x, q.y)
        });
        let features = [Vec2::new(60.0, 64.0), Vec2::new(40.0, 80.0)];
        let mut tracker = PatchTracker::new(4, 3);
        tracker.set_templates(&reference, &features);
        for (f, p) in features.iter().enumerate() {
            let truth = (*p - t).rotated(-phi);
            // Predicted 3 px off, with the right rotation (current -> reference is R(phi), so
            // reference -> current is R(-phi)).
            let linear = ((-phi).cos() as f32, (-phi).sin() as f32);
            let found = tracker
                .track_from(&current, f, truth + Vec2::new(2.0, -2.0), linear, 0..=2, 10, 0.01)
                .expect("tracked");
            assert!(
                (found.position_px - truth).norm() < 0.1,
                "{:?} vs {truth:?}",
                found.position_px
            );
            assert!(found.correlation > 0.99);
        }
    }

    #[test]
    fn a_patch_outside_the_frame_is_lost_and_a_flat_template_is_skipped() {
        let reference = pyramid_of(texture);
        let mut tracker = PatchTracker::new(4, 2);
        tracker.set_templates(&reference, &[Vec2::new(64.0, 64.0)]);
        assert!(tracker
            .track_from(&reference, 0, Vec2::new(2.0, 64.0), (1.0, 0.0), 0..=1, 5, 0.01)
            .is_none());
        let flat = pyramid_of(|_, _| 100.0);
        tracker.set_templates(&flat, &[Vec2::new(64.0, 64.0)]);
        // No level has a template, so the prediction comes back unchanged.
        let t = tracker
            .track_from(&reference, 0, Vec2::new(64.0, 64.0), (1.0, 0.0), 0..=1, 5, 0.01)
            .unwrap();
        assert_eq!(t.position_px, Vec2::new(64.0, 64.0));
    }
}
