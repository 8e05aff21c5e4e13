//! The walker measured against the floor itself: a background for frame k
//! made from neighbouring frames, aligned by the camera's motion, in which
//! the walker is elsewhere. What real time could not afford: it needs frames
//! from the future and the whole run's camera trajectory.
//!
//! For a pixel q of the ROI around the first detection, the floor point
//! under it is seen in frame j at `S_jk(q)`, where `S_jk` is the pixel motion
//! of the camera from k to j (`vision::pose_to_pixel_motion` of
//! `P_j⁻¹ ∘ P_k`). The background is the mean of the neighbours sampled
//! bilinearly there, `B(q)`; the walker is what is darker than it,
//! `D(q) = B(q) - I_k(q)`, less the median of `D` on the ROI's border (the
//! vignetting and exposure differ a little between frames). With `L` the
//! walker's own grey level (the median over its fully covered pixels, or a
//! level the caller knows from the rest of the run: `known_level`), a
//! pixel's coverage by the walker is `c = D / (B - L)` (both signed), clamped
//! to [0, 1], free of the floor's texture under and around the walker.
//! The centre is the centroid of the walker's opaque part: the pixels at
//! least half covered and their neighbours weigh their coverage (the
//! body's own edge, a leg a pixel wide), and a pixel away from all of them
//! weighs `(c - c₀) / (1 - c₀)`, clamped to [0, 1] (`core_coverage` c₀,
//! 0.25), so a translucent wing, which is not the body a biologist means by
//! the walker's position, pulls it less than the body does (on a
//! photographed fly with its wings at 0.3 of their opacity the
//! silhouette's centroid lies 0.6 mm behind the body's centre, turning with
//! it; `docs/footage.md`). Where the floor under part of the walker is
//! darker than the walker itself (a grey ant over a dark stone), `D` and `B - L` are both negative
//! there and `c` is still its coverage: that part counts instead of pulling
//! the centroid away. Pixels whose floor is beyond `L` by less than
//! `max(3 σ_D, peak / 4)` show nothing reliable of the walker and carry no
//! weight.
//! The region: the pixels above `max(k_noise σ_D, peak_fraction * peak)`
//! connected to the pixel nearest the first detection (the core, which
//! gives `L`), grown through the pixels at least half covered over floor
//! beyond the walker's grey, then by one
//! pixel ring, where σ_D is estimated robustly (1.4826 × the median absolute
//! deviation on the border). The area is the sum of the coverages.
//!
//! Fails (returns `None`) when no neighbour shows the floor clear of the
//! walker (it paused for longer than the search reaches), when the ROI
//! leaves either frame, when nothing stands out, or when the region found
//! lies further than `max_shift_px` from the first detection (its nearest
//! pixel: a first detection on the walker's edge, as a motion-based one is
//! while the walker stands still, still names it). O(ROI) per frame.

use geometry::{CameraModel, Pose2, Vec2};
use serde::{Deserialize, Serialize};
use vision::{pose_to_pixel_motion, Moments};

use crate::flood;
use crate::motion::Polarity;
use crate::template::{CoverageMap, Shape};

/// How the walker's pixel is refined against the aligned background of neighbouring frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RefineParams {
    /// Use the aligned background at all.
    pub enabled: bool,
    /// Half side of the measured square, pixels.
    pub roi_half_px: u32,
    /// Frames searched on each side for a clear view of the floor.
    pub max_offset_frames: usize,
    /// The background is the mean of up to this many clear frames on each
    /// side: more views, less of their noise (JPEG, sensor) in the
    /// difference, which matters for a walker of low contrast.
    pub views_per_side: usize,
    /// How far (in body lengths) the walker must have moved for a neighbour
    /// to show the floor under it.
    pub clearance_body_lengths: f64,
    /// Threshold: this many noise sigmas...
    pub k_noise: f64,
    /// ...or this fraction of the walker's peak contrast, whichever is higher.
    pub peak_fraction: f64,
    /// A walker whose measured region lies further than this from the
    /// first detection (its nearest pixel, not its centre: a first
    /// detection on the walker's edge still names the walker) is not
    /// trusted (the first detection stays), pixels.
    pub max_shift_px: f64,
    /// The centre is the centroid of the walker's opaque part: a pixel
    /// that neither is at least half covered nor touches one that is
    /// weighs `(c - core_coverage) / (1 - core_coverage)` (clamped to
    /// [0, 1]) for its coverage `c`, so a translucent wing pulls it less
    /// than the body. 0: every covered pixel by its coverage (the
    /// silhouette's centroid).
    pub core_coverage: f64,
    /// The walker's usual length, pixels, for the body-frame shape of what
    /// was measured (`template`); 0: no shape. Set by the pass from the
    /// run's size model, not a setting.
    #[serde(skip)]
    pub shape_length_px: f64,
}

impl Default for RefineParams {
    fn default() -> Self {
        Self {
            enabled: true,
            roi_half_px: 24,
            max_offset_frames: 90,
            views_per_side: 3,
            clearance_body_lengths: 1.5,
            k_noise: 4.0,
            peak_fraction: 0.2,
            max_shift_px: 3.0,
            core_coverage: 0.25,
            shape_length_px: 0.0,
        }
    }
}

/// One refined measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refined {
    /// The walker's refined position, pixels.
    pub position_px: Vec2,
    /// The walker's area: the sum of its pixels' coverage.
    pub area_px: f64,
    /// Peak contrast over the noise.
    pub contrast_to_noise: f64,
    /// The walker's own grey level `L` as this frame alone shows it (the
    /// median of its fully covered pixels), 0-255.
    pub walker_level: f32,
    /// How many fully covered pixels gave it.
    pub strong_px: usize,
    /// The walker's peak difference from the floor, grey levels.
    pub peak: f32,
    /// The measured part's length along its long axis, pixels: `sqrt(12
    /// λ₁)` for `λ₁` the larger eigenvalue of the centre's weighted
    /// covariance (a uniform bar's length exactly). A walker seen only in
    /// part is shorter than usual even where the part seen has most of its
    /// area.
    pub length_px: f64,
    /// What was measured, in the walker's body frame (`template`), where
    /// `RefineParams::shape_length_px` asked for it.
    pub shape: Option<Shape>,
}

/// Reusable buffers for one thread.
#[derive(Default)]
pub struct Refiner {
    difference: Vec<f32>,
    background: Vec<f32>,
    levels: Vec<f32>,
    valid: Vec<bool>,
    border: Vec<f32>,
    core: Vec<bool>,
    region: Vec<bool>,
    coverage: Vec<Option<f64>>,
    stack: Vec<usize>,
    motions: Vec<geometry::Similarity2>,
    affine: Vec<[f64; 6]>,
}

/// A frame's pixels and its camera pose (relative to the first frame's).
#[derive(Clone, Copy)]
pub struct View<'a> {
    /// Row-major grey levels of the frame.
    pub pixels: &'a [u8],
    /// The camera's pose, relative to the first frame's.
    pub pose: Pose2,
}

impl Refiner {
    /// Measures the walker near `estimate` in `current`, against the
    /// background of `neighbours`; its grey is `known_level` where the
    /// caller knows it from the rest of the run, else this frame's own.
    #[allow(clippy::too_many_arguments)]
    pub fn refine(
        &mut self,
        camera: &CameraModel,
        current: View<'_>,
        neighbours: &[View<'_>],
        estimate: Vec2,
        polarity: Polarity,
        known_level: Option<f32>,
        params: &RefineParams,
    ) -> Option<Refined> {
        let sign = f64::from(polarity.sign());
        let (width, height) = (camera.width_px as usize, camera.height_px as usize);
        let half = params.roi_half_px as i64;
        let (cu, cv) = (estimate.x.round() as i64, estimate.y.round() as i64);
        if cu - half < 0 || cv - half < 0 || cu + half >= width as i64 || cv + half >= height as i64 {
            return None;
        }
        let side = (2 * half + 1) as usize;
        let (u0, v0) = ((cu - half) as usize, (cv - half) as usize);
        self.difference.clear();
        self.difference.resize(side * side, 0.0);
        self.background.clear();
        self.background.resize(side * side, 0.0);
        self.valid.clear();
        self.valid.resize(side * side, true);
        self.motions.clear();
        self.motions.extend(
            neighbours
                .iter()
                .map(|n| pose_to_pixel_motion(camera, &n.pose.between(&current.pose))),
        );
        // As affine maps, so a pixel costs multiply-adds, not trigonometry.
        self.affine.clear();
        self.affine.extend(self.motions.iter().map(|m| {
            let (sin, cos) = m.angle_rad.sin_cos();
            [
                m.scale * cos,
                -m.scale * sin,
                m.scale * sin,
                m.scale * cos,
                m.tx,
                m.ty,
            ]
        }));
        for j in 0..side {
            for i in 0..side {
                let (u, v) = (u0 + i, v0 + j);
                let (x, y) = (u as f64, v as f64);
                let mut sum = 0.0;
                for (n, a) in neighbours.iter().zip(&self.affine) {
                    let p = Vec2::new(a[0] * x + a[1] * y + a[4], a[2] * x + a[3] * y + a[5]);
                    match bilinear(n.pixels, width, height, p) {
                        Some(value) => sum += value,
                        None => {
                            self.valid[j * side + i] = false;
                            break;
                        }
                    }
                }
                let background = sum / neighbours.len() as f64;
                self.background[j * side + i] = background as f32;
                self.difference[j * side + i] =
                    (sign * (background - f64::from(current.pixels[v * width + u]))) as f32;
            }
        }
        if self.valid.iter().any(|v| !v) || neighbours.is_empty() {
            return None;
        }
        // Offset and noise from the border, where the walker is not.
        self.border.clear();
        for j in 0..side {
            for i in 0..side {
                if i < 2 || j < 2 || i >= side - 2 || j >= side - 2 {
                    self.border.push(self.difference[j * side + i]);
                }
            }
        }
        let offset = median(&mut self.border);
        for value in &mut self.border {
            *value = (*value - offset).abs();
        }
        let sigma = (1.4826 * median(&mut self.border)).max(0.5);
        for d in &mut self.difference {
            *d -= offset;
        }
        let peak = self.difference.iter().copied().fold(0.0f32, f32::max);
        let threshold = (params.k_noise as f32 * sigma).max(params.peak_fraction as f32 * peak);
        if peak < threshold || peak < params.k_noise as f32 * sigma {
            return None;
        }
        // The above-threshold pixel nearest the estimate seeds the region.
        let centre = (half as usize, half as usize);
        let seed = (0..side * side)
            .filter(|&k| self.difference[k] >= threshold)
            .min_by_key(|&k| {
                let (i, j) = (k % side, k / side);
                (i as i64 - centre.0 as i64).pow(2) + (j as i64 - centre.1 as i64).pow(2)
            })?;
        self.core.clear();
        self.core.resize(side * side, false);
        self.stack.clear();
        self.stack.push(seed);
        self.core[seed] = true;
        let difference = &self.difference;
        flood::grow(
            side,
            side,
            &mut self.core,
            &mut self.stack,
            |n| difference[n] >= threshold,
            |_| {},
        );
        // The walker's own grey level: the median of its most contrasted
        // part (the pixels it covers fully). Levels are kept as `s I`, so
        // one formula serves both polarities.
        let sign = sign as f32;
        self.levels.clear();
        for k in 0..side * side {
            if self.core[k] && self.difference[k] >= 0.6 * peak {
                self.levels
                    .push(sign * self.background[k] - self.difference[k] - offset);
            }
        }
        let strong_px = self.levels.len();
        let own_level = median(&mut self.levels);
        let walker_level = known_level.map_or(own_level, |level| sign * level);
        // A pixel's coverage by the walker, `c = s (B - I) / s (B - L)`,
        // whatever the floor's brightness under it: where the floor is
        // darker than a dark walker (or brighter than a bright one) both
        // differences change sign and `c` is still the coverage, so the
        // part of the walker over such floor counts too, instead of
        // pulling the centroid away from it. Where `B - L` is under a
        // quarter of the walker's own contrast (or 3 σ), `c` would be the
        // noise of `D`: such pixels have no coverage (`None`).
        let visible = (3.0 * sigma).max(0.25 * peak).max(4.0);
        let contrast = |k: usize, background: &[f32]| sign * background[k] - offset - walker_level;
        let coverage = |k: usize, background: &[f32], difference: &[f32]| -> Option<f32> {
            let contrast = contrast(k, background);
            (contrast.abs() >= visible).then(|| difference[k] / contrast)
        };
        // The region: the core, grown through the pixels at least half
        // covered where the floor is beyond the walker's grey (the core
        // already holds those where it is not)...
        self.region.clear();
        self.region.extend_from_slice(&self.core);
        self.stack.clear();
        self.stack.extend((0..side * side).filter(|&k| self.core[k]));
        let (background, difference) = (&self.background, &self.difference);
        flood::grow(
            side,
            side,
            &mut self.region,
            &mut self.stack,
            |n| {
                contrast(n, background) < 0.0 && coverage(n, background, difference).is_some_and(|c| c >= 0.5)
            },
            |_| {},
        );
        // ...and one ring more: the faint, partly covered edge pixels carry
        // weight too.
        self.core.copy_from_slice(&self.region);
        for k in 0..side * side {
            if self.core[k] {
                let (i, j) = (k % side, k / side);
                for nj in j.saturating_sub(1)..=(j + 1).min(side - 1) {
                    for ni in i.saturating_sub(1)..=(i + 1).min(side - 1) {
                        self.region[nj * side + ni] = true;
                    }
                }
            }
        }
        // Each pixel's coverage (`None`: no reliable view of it).
        self.coverage.clear();
        self.coverage.extend((0..side * side).map(|k| {
            if !self.region[k] {
                return None;
            }
            let contrast = contrast(k, &self.background);
            let c = if contrast >= 0.0 {
                // Floor on the usual side of the walker's grey: a small
                // contrast only bounds the weight.
                self.difference[k] / contrast.max(1.0)
            } else if contrast <= -visible {
                self.difference[k] / contrast
            } else {
                return None;
            };
            Some(f64::from(c.clamp(0.0, 1.0)))
        }));
        // The opaque part: the pixels at least half covered and their
        // neighbours (so the body's own edge, and a leg one pixel wide,
        // keep their coverage as weight).
        self.core.iter_mut().for_each(|o| *o = false);
        for k in 0..side * side {
            if self.coverage[k].is_some_and(|c| c >= 0.5) {
                let (i, j) = (k % side, k / side);
                for nj in j.saturating_sub(1)..=(j + 1).min(side - 1) {
                    for ni in i.saturating_sub(1)..=(i + 1).min(side - 1) {
                        self.core[nj * side + ni] = true;
                    }
                }
            }
        }
        let faint = params.core_coverage.clamp(0.0, 0.95);
        let mut moments = Moments::default();
        let mut area = 0.0f64;
        let mut nearest_sq = f64::INFINITY;
        for k in 0..side * side {
            let Some(c) = self.coverage[k] else { continue };
            let w = if self.core[k] {
                c
            } else {
                ((c - faint) / (1.0 - faint)).clamp(0.0, 1.0)
            };
            let (i, j) = (k % side, k / side);
            if c > 0.0 {
                let (du, dv) = ((u0 + i) as f64 - estimate.x, (v0 + j) as f64 - estimate.y);
                nearest_sq = nearest_sq.min(du * du + dv * dv);
            }
            moments.add((u0 + i) as f64, (v0 + j) as f64, w);
            area += c;
        }
        let (position_px, covariance) = moments.centroid().zip(moments.covariance())?;
        let length_px = covariance.bar_length_px();
        let shape = (params.shape_length_px > 0.0).then(|| {
            let map = CoverageMap {
                values: &self.coverage,
                side,
                origin: (u0, v0),
            };
            Shape::sample(
                &map,
                position_px,
                covariance.orientation_rad(),
                params.shape_length_px,
            )
        });
        (nearest_sq.sqrt() <= params.max_shift_px).then_some(Refined {
            position_px,
            area_px: area,
            contrast_to_noise: f64::from(peak / sigma),
            walker_level: sign * own_level,
            strong_px,
            peak,
            length_px,
            shape,
        })
    }
}

fn median(values: &mut [f32]) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    values.select_nth_unstable_by(mid, f32::total_cmp);
    values[mid]
}

/// The image at `p` by bilinear interpolation, `None` outside.
fn bilinear(pixels: &[u8], width: usize, height: usize, p: Vec2) -> Option<f64> {
    if !(p.x >= 0.0 && p.y >= 0.0 && p.x <= (width - 1) as f64 && p.y <= (height - 1) as f64) {
        return None;
    }
    // Non-negative here, so truncation is the floor.
    let (x0, y0) = (p.x as usize, p.y as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (fx, fy) = (p.x - x0 as f64, p.y - y0 as f64);
    let at = |x: usize, y: usize| f64::from(pixels[y * width + x]);
    let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
    let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
    Some(top * (1.0 - fy) + bottom * fy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured floor, shifted by the camera, with a dark disc (the walker)
    /// of known centre drawn with anti-aliasing.
    fn frame(camera: &CameraModel, pose: Pose2, walker: Option<Vec2>) -> Vec<u8> {
        let texture = |g: Vec2| {
            128.0
                + 40.0 * (g.x * 900.0).sin() * (g.y * 700.0).cos()
                + 20.0 * (g.x * 2300.0 + g.y * 1700.0).sin()
        };
        frame_on(camera, pose, walker, texture, 30.0)
    }

    /// A floor (`floor`: grey at a ground point) seen from `pose`, with a disc
    /// of radius 4 px and grey `walker_grey` centred at the pixel `walker`.
    fn frame_on(
        camera: &CameraModel,
        pose: Pose2,
        walker: Option<Vec2>,
        floor: impl Fn(Vec2) -> f64,
        walker_grey: f64,
    ) -> Vec<u8> {
        let discs: Vec<Disc> = walker
            .map(|centre| Disc {
                centre,
                radius_px: 4.0,
                grey: walker_grey,
                opacity: 1.0,
            })
            .into_iter()
            .collect();
        draw(camera, pose, floor, &discs)
    }

    /// A disc drawn over the floor: its pixels are `(1 - a c) floor + a c
    /// grey` for opacity `a` and coverage `c`.
    struct Disc {
        centre: Vec2,
        radius_px: f64,
        grey: f64,
        opacity: f64,
    }

    /// A floor seen from `pose` with discs drawn over it in order, each
    /// anti-aliased by 4 x 4 supersampling.
    fn draw(camera: &CameraModel, pose: Pose2, floor: impl Fn(Vec2) -> f64, discs: &[Disc]) -> Vec<u8> {
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let mut pixels = vec![0u8; w * h];
        for v in 0..h {
            for u in 0..w {
                let mut value = floor(camera.pixel_to_ground(&pose, Vec2::new(u as f64, v as f64)));
                for disc in discs {
                    let mut cover = 0.0;
                    for sj in 0..4 {
                        for si in 0..4 {
                            let s = Vec2::new(
                                u as f64 - 0.375 + 0.25 * si as f64,
                                v as f64 - 0.375 + 0.25 * sj as f64,
                            );
                            if s.distance(disc.centre) <= disc.radius_px {
                                cover += 1.0 / 16.0;
                            }
                        }
                    }
                    let a = disc.opacity * cover;
                    value = value * (1.0 - a) + disc.grey * a;
                }
                pixels[v * w + u] = value.round().clamp(0.0, 255.0) as u8;
            }
        }
        pixels
    }

    /// `current` (seen from `here`) refined from `estimate` against
    /// `neighbours`, a dark walker of unknown grey.
    fn measure(
        camera: &CameraModel,
        current: &[u8],
        here: Pose2,
        neighbours: &[(Vec<u8>, Pose2)],
        estimate: Vec2,
        params: &RefineParams,
    ) -> Option<Refined> {
        let views: Vec<View<'_>> = neighbours
            .iter()
            .map(|(pixels, pose)| View { pixels, pose: *pose })
            .collect();
        Refiner::default().refine(
            camera,
            View {
                pixels: current,
                pose: here,
            },
            &views,
            estimate,
            Polarity::Dark,
            None,
            params,
        )
    }

    #[test]
    fn a_walker_half_over_floor_darker_than_itself_is_measured_whole() {
        // A walker of grey 90 straddling the edge between floor of 150 and a
        // patch of 45: darker than the floor on its left, brighter on its
        // right. Only the left half differs in the walker's direction; its
        // centre is found by the coverage of both.
        let m_per_px = 0.000634;
        let camera = CameraModel::centred(96, 96, m_per_px).unwrap();
        let here = Pose2::new(0.0, 0.0, 0.0);
        let walker = Vec2::new(47.5, 48.2);
        let edge_x_m = camera.pixel_to_ground(&here, walker).x;
        let floor = |g: Vec2| if g.x > edge_x_m { 45.0 } else { 150.0 };
        // Whole-pixel camera shifts, so the aligned floor is exact.
        let before = Pose2::new(-11.0 * m_per_px, 3.0 * m_per_px, 0.0);
        let after = Pose2::new(13.0 * m_per_px, -2.0 * m_per_px, 0.0);
        let current = frame_on(&camera, here, Some(walker), floor, 90.0);
        let a = frame_on(&camera, before, None, floor, 90.0);
        let b = frame_on(&camera, after, None, floor, 90.0);
        let views = [
            View {
                pixels: &a,
                pose: before,
            },
            View {
                pixels: &b,
                pose: after,
            },
        ];
        let refined = Refiner::default()
            .refine(
                &camera,
                View {
                    pixels: &current,
                    pose: here,
                },
                &views,
                Vec2::new(46.5, 48.0),
                Polarity::Dark,
                None,
                &RefineParams::default(),
            )
            .expect("refined");
        assert!(
            refined.position_px.distance(walker) < 0.25,
            "{:?} vs {walker:?}",
            refined.position_px
        );
        // The disc's area, both halves: pi 4^2.
        assert!((refined.area_px - 50.3).abs() < 5.0, "area {}", refined.area_px);
    }

    #[test]
    fn the_centre_of_a_walker_on_texture_is_found_against_an_aligned_background() {
        let camera = CameraModel::centred(96, 96, 0.000634).unwrap();
        let here = Pose2::new(0.0, 0.0, 0.0);
        let before = Pose2::new(-0.004, 0.001, 0.02);
        let after = Pose2::new(0.003, -0.002, -0.03);
        let walker = Vec2::new(47.3, 50.6);
        let current = frame(&camera, here, Some(walker));
        // In the neighbours the walker is elsewhere (out of the ROI).
        let a = frame(&camera, before, Some(Vec2::new(10.0, 10.0)));
        let b = frame(&camera, after, None);
        let views = [
            View {
                pixels: &a,
                pose: before,
            },
            View {
                pixels: &b,
                pose: after,
            },
        ];
        let mut refiner = Refiner::default();
        let refined = refiner
            .refine(
                &camera,
                View {
                    pixels: &current,
                    pose: here,
                },
                &views,
                Vec2::new(46.0, 51.0),
                Polarity::Dark,
                None,
                &RefineParams::default(),
            )
            .expect("refined");
        assert!(
            refined.position_px.distance(walker) < 0.1,
            "{:?} vs {walker:?}",
            refined.position_px
        );
        assert!(refined.contrast_to_noise > 10.0);
    }

    #[test]
    fn nothing_standing_out_or_a_roi_off_the_frame_gives_none() {
        let camera = CameraModel::centred(96, 96, 0.000634).unwrap();
        let here = Pose2::new(0.0, 0.0, 0.0);
        let floor = frame(&camera, here, None);
        let views = [View {
            pixels: &floor,
            pose: here,
        }];
        let mut refiner = Refiner::default();
        let params = RefineParams::default();
        assert!(refiner
            .refine(
                &camera,
                View {
                    pixels: &floor,
                    pose: here
                },
                &views,
                Vec2::new(48.0, 48.0),
                Polarity::Dark,
                None,
                &params
            )
            .is_none());
        assert!(refiner
            .refine(
                &camera,
                View {
                    pixels: &floor,
                    pose: here
                },
                &views,
                Vec2::new(5.0, 48.0),
                Polarity::Dark,
                None,
                &params
            )
            .is_none());
    }

    /// A flat floor seen from three poses (whole-pixel shifts, so the
    /// aligned floor is exact) with `discs` drawn in the current view only:
    /// the current frame and its two neighbours.
    fn flat_views(camera: &CameraModel, discs: &[Disc]) -> (Vec<u8>, Vec<(Vec<u8>, Pose2)>) {
        let m = camera.m_per_px;
        let floor = |_: Vec2| 160.0;
        let current = draw(camera, Pose2::new(0.0, 0.0, 0.0), floor, discs);
        let neighbours = [
            Pose2::new(-9.0 * m, 4.0 * m, 0.0),
            Pose2::new(12.0 * m, -3.0 * m, 0.0),
        ]
        .into_iter()
        .map(|pose| (draw(camera, pose, floor, &[]), pose))
        .collect();
        (current, neighbours)
    }

    #[test]
    fn a_translucent_wing_pulls_the_centre_less_than_the_body() {
        // An opaque body (radius 4 px, centre 47.5, 48.0) with a wing of a
        // quarter of its opacity beside it (radius 4, 6 px to the right).
        // Its silhouette's centroid lies (0.25 x 50.3 x 6) / (50.3 + 0.25 x
        // 50.3 x 0.62) = 1.3 px towards the wing (the wing's part outside
        // the body is 0.62 of it); the opaque part's is the body's centre
        // but for the wing's pixels that touch the body (they keep their
        // weight, as the body's own edge does): 0.2 px.
        let camera = CameraModel::centred(96, 96, 0.000634).unwrap();
        let body = Vec2::new(47.5, 48.0);
        let discs = [
            Disc {
                centre: Vec2::new(53.5, 48.0),
                radius_px: 4.0,
                grey: 40.0,
                opacity: 0.25,
            },
            Disc {
                centre: body,
                radius_px: 4.0,
                grey: 40.0,
                opacity: 1.0,
            },
        ];
        let (current, neighbours) = flat_views(&camera, &discs);
        let here = Pose2::new(0.0, 0.0, 0.0);
        let silhouette = RefineParams {
            core_coverage: 0.0,
            ..RefineParams::default()
        };
        let whole = measure(&camera, &current, here, &neighbours, body, &silhouette).expect("silhouette");
        let opaque = measure(
            &camera,
            &current,
            here,
            &neighbours,
            body,
            &RefineParams::default(),
        )
        .expect("opaque");
        assert!(
            whole.position_px.x - body.x > 0.8,
            "silhouette {:?}",
            whole.position_px
        );
        assert!(
            opaque.position_px.distance(body) < 0.25,
            "opaque part {:?}",
            opaque.position_px
        );
        // The area is the silhouette's whatever the centre's weights.
        assert!((opaque.area_px - whole.area_px).abs() < 1e-9);
    }

    #[test]
    fn a_first_detection_on_the_walkers_edge_still_names_it() {
        // A walker of radius 6 px; the first detection 5.5 px from its
        // centre (inside its edge), beyond max_shift_px of the centre but on
        // the walker: measured. A first detection 10 px from its edge: not.
        let camera = CameraModel::centred(96, 96, 0.000634).unwrap();
        let body = Vec2::new(48.0, 47.0);
        let discs = [Disc {
            centre: body,
            radius_px: 6.0,
            grey: 40.0,
            opacity: 1.0,
        }];
        let (current, neighbours) = flat_views(&camera, &discs);
        let here = Pose2::new(0.0, 0.0, 0.0);
        let params = RefineParams::default();
        let on_edge = Vec2::new(body.x + 5.5, body.y);
        let refined = measure(&camera, &current, here, &neighbours, on_edge, &params).expect("refined");
        assert!(
            refined.position_px.distance(body) < 0.1,
            "{:?}",
            refined.position_px
        );
        let away = Vec2::new(body.x + 16.0, body.y);
        assert!(measure(&camera, &current, here, &neighbours, away, &params).is_none());
    }
}
