//! The simulated camera: turns the floor and walker under a camera pose into
//! an 8-bit grey frame, as an infrared machine-vision camera would.
//!
//! For each frame:
//! 1. radiance: the floor texture, bilinearly sampled at every pixel centre
//!    ([`crate::floor::TextureCache::add_bilinear_span`]), with the walker
//!    composited on top; with motion blur, `N` such passes at poses spread
//!    over the exposure are summed, `N = ceil(largest pixel displacement
//!    during the exposure)`, at most `max_blur_samples`;
//! 2. sensor: `out = clamp(g(u, v) * radiance + offset + n)`, with `g` the
//!    gain times the vignetting `1 - vignetting * r² / r_corner²` and `n`
//!    Gaussian noise of standard deviation `noise_sigma_level`: a 16-bit
//!    counter-based hash of (seed, frame, pixel) indexes a table of the
//!    normal distribution's 65536 quantiles (tails to ±4.3 σ), so frames are
//!    reproducible and need no sequential generator.
//!
//! A camera that has not moved since the last frame sees the same floor:
//! its sharp floor image is kept and reused, and only the walker and the
//! sensor noise are drawn anew (the pixels under the walker are saved before
//! it is drawn and put back after, so the floor image is never copied).
//!
//! `infrared = true` gives the low-contrast look of an IR camera at night:
//! contrast cut to 45 % about mid-grey, twice the noise, stronger vignetting.
//!
//! Cost at rest: one pass of ~15 integer operations per pixel and one pass
//! of float arithmetic, under 1 ms per 512 x 512 frame (see
//! `docs/performance.md`).

use serde::{Deserialize, Serialize};

use crate::body::{PixelBox, WalkerBody};
use crate::floor::TextureCache;
use crate::rng::splitmix64;
use crate::validate::{finite, non_negative};
use crate::SimError;
use geometry::{CameraModel, Pose2, Vec2};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorParams {
    pub gain: f64,
    /// Added to every pixel, grey levels.
    pub offset_level: f64,
    /// Standard deviation of the sensor noise, grey levels.
    pub noise_sigma_level: f64,
    /// Fractional brightness lost in the image corners.
    pub vignetting: f64,
    pub exposure_s: f64,
    /// From the start of the exposure until the frame reaches the loop.
    pub delay_s: f64,
    pub infrared: bool,
    pub max_blur_samples: u32,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            gain: 1.0,
            offset_level: 0.0,
            noise_sigma_level: 2.0,
            vignetting: 0.2,
            exposure_s: 0.008,
            delay_s: 0.030,
            infrared: false,
            max_blur_samples: 8,
        }
    }
}

impl SensorParams {
    pub fn validate(&self, frame_interval_s: f64) -> Result<(), SimError> {
        non_negative("sensor.gain", self.gain)?;
        non_negative("sensor.noise_sigma_level", self.noise_sigma_level)?;
        non_negative("sensor.exposure_s", self.exposure_s)?;
        finite("sensor.offset_level", self.offset_level)?;
        if !(0.0..1.0).contains(&self.vignetting) {
            return Err(SimError::invalid(
                "sensor.vignetting",
                format!("{} must be in [0, 1)", self.vignetting),
            ));
        }
        if self.exposure_s >= frame_interval_s {
            return Err(SimError::invalid(
                "sensor.exposure_s",
                format!(
                    "{} s is not shorter than the frame interval ({frame_interval_s:.4} s)",
                    self.exposure_s
                ),
            ));
        }
        if !(self.delay_s.is_finite() && self.delay_s >= self.exposure_s) {
            return Err(SimError::invalid(
                "sensor.delay_s",
                format!(
                    "{} s must be at least the exposure ({} s): a frame cannot arrive before it is exposed",
                    self.delay_s, self.exposure_s
                ),
            ));
        }
        if !(1..=16).contains(&self.max_blur_samples) {
            return Err(SimError::invalid(
                "sensor.max_blur_samples",
                format!("{} must be between 1 and 16", self.max_blur_samples),
            ));
        }
        Ok(())
    }
}

/// One exposure: the camera's ground pose when it starts and ends, and the
/// frame's index (which seeds its sensor noise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exposure {
    pub start: Pose2,
    pub end: Pose2,
    pub frame_index: u64,
}

impl Exposure {
    /// A camera standing still at `pose`.
    pub fn still(pose: Pose2, frame_index: u64) -> Self {
        Self {
            start: pose,
            end: pose,
            frame_index,
        }
    }
}

/// Renders frames into buffers it owns; allocation happens only in [`Renderer::new`].
pub struct Renderer {
    camera: CameraModel,
    max_blur_samples: u32,
    offset: f32,
    /// Quantiles of the sensor noise's distribution, grey levels.
    noise_table: Vec<f32>,
    /// Per-pixel gain (sensor gain x vignetting), per sixteenth of a grey level.
    pixel_gain: Vec<f32>,
    /// The radiance reaching the sensor, sixteenths of a grey level. Between
    /// frames it holds the sharp floor seen from `floor_key` (cache, origin
    /// and pose), if any, without the walker.
    radiance: Vec<u16>,
    floor_key: Option<(u64, (i64, i64), Pose2)>,
    /// The sum of the blur passes.
    scratch: Vec<u16>,
    /// The floor under the walker, saved while the walker is drawn over it.
    under_walker: Vec<u16>,
    noise_key: u64,
}

/// The normal distribution's quantile function, Φ⁻¹(p) for 0 < p < 1
/// (Acklam's rational approximation, relative error below 1.2e-9).
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.024_25 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.024_25 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

impl Renderer {
    pub fn new(camera: CameraModel, params: &SensorParams, seed: u64) -> Self {
        let (contrast, noise, vignetting) = if params.infrared {
            (
                0.45,
                2.0 * params.noise_sigma_level,
                (params.vignetting * 1.5).min(0.9),
            )
        } else {
            (1.0, params.noise_sigma_level, params.vignetting)
        };
        let offset = params.offset_level + 128.0 * (1.0 - contrast);
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let corner_r2 = camera.principal_u_px.powi(2) + camera.principal_v_px.powi(2);
        let mut pixel_gain = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let r2 =
                    (u as f64 - camera.principal_u_px).powi(2) + (v as f64 - camera.principal_v_px).powi(2);
                let falloff = 1.0 - vignetting * r2 / corner_r2.max(1.0);
                pixel_gain.push((params.gain * contrast * falloff / 16.0) as f32);
            }
        }
        Self {
            camera,
            max_blur_samples: params.max_blur_samples,
            offset: offset as f32,
            noise_table: (0..65_536)
                .map(|k| (noise * normal_quantile((f64::from(k) + 0.5) / 65_536.0)) as f32)
                .collect(),
            pixel_gain,
            radiance: vec![0; w * h],
            floor_key: None,
            scratch: vec![0; w * h],
            under_walker: Vec::new(),
            noise_key: crate::rng::stream_key(seed, crate::rng::Stream::SensorNoise),
        }
    }

    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Number of blur passes for an exposure from `start` to `end`.
    pub fn blur_samples(&self, start: &Pose2, end: &Pose2) -> u32 {
        let c = &self.camera;
        let delta = start.between(end);
        let corner_r_px = (c.principal_u_px.powi(2) + c.principal_v_px.powi(2)).sqrt();
        let shift_px = delta.translation().norm() / c.m_per_px + delta.theta.abs() * corner_r_px;
        (shift_px.ceil() as u32).clamp(1, self.max_blur_samples)
    }

    /// Renders one frame exposed while the camera moved from `start` to `end`,
    /// with the walker at `walker` (ground pose of its reference point).
    pub fn render(
        &mut self,
        cache: &mut TextureCache,
        body: &WalkerBody,
        walker: &Pose2,
        exposure: &Exposure,
        out: &mut [u8],
    ) -> Result<(), SimError> {
        let (start, end) = (&exposure.start, &exposure.end);
        let n = self.blur_samples(start, end);
        let origin = self.ensure_texture(cache, start, end)?;
        if n == 1 {
            let mid = start.interpolate(end, 0.5);
            let key = Some((cache.id(), origin, mid));
            if self.floor_key != key {
                sample_floor(&self.camera, cache, origin, &mid, &mut self.radiance);
                self.floor_key = key;
            }
            let walker_box = body.pixel_box(&self.camera, &mid, walker);
            if let Some(b) = walker_box {
                self.save_box(b);
            }
            body.draw(&self.camera, &mid, walker, &mut self.radiance);
            self.expose(exposure.frame_index, out);
            if let Some(b) = walker_box {
                self.restore_box(b);
            }
        } else {
            // Average n sharp renderings at poses spread over the exposure
            // (n <= 16, so the sum of samples <= 4080 fits 16 bits).
            self.floor_key = None;
            self.scratch.fill(0);
            for k in 0..n {
                let pose = start.interpolate(end, (f64::from(k) + 0.5) / f64::from(n));
                sample_floor(&self.camera, cache, origin, &pose, &mut self.radiance);
                body.draw(&self.camera, &pose, walker, &mut self.radiance);
                for (sum, r) in self.scratch.iter_mut().zip(&self.radiance) {
                    *sum += r;
                }
            }
            let reciprocal = 65_536 / n;
            for (r, sum) in self.radiance.iter_mut().zip(&self.scratch) {
                *r = ((u32::from(*sum) * reciprocal + 32_768) >> 16) as u16;
            }
            self.expose(exposure.frame_index, out);
        }
        Ok(())
    }

    fn save_box(&mut self, b: PixelBox) {
        let w = self.camera.width_px as usize;
        self.under_walker.clear();
        for v in b.v0..=b.v1 {
            self.under_walker
                .extend_from_slice(&self.radiance[v * w + b.u0..=v * w + b.u1]);
        }
    }

    fn restore_box(&mut self, b: PixelBox) {
        let w = self.camera.width_px as usize;
        let width = b.u1 - b.u0 + 1;
        for (row, v) in (b.v0..=b.v1).enumerate() {
            self.radiance[v * w + b.u0..=v * w + b.u1]
                .copy_from_slice(&self.under_walker[row * width..(row + 1) * width]);
        }
    }

    /// Makes the texture cover both end views; returns the texel at the
    /// box's lower corner, the origin of the sampler's relative coordinates.
    fn ensure_texture(
        &self,
        cache: &mut TextureCache,
        start: &Pose2,
        end: &Pose2,
    ) -> Result<(i64, i64), SimError> {
        let c = &self.camera;
        let t = cache.floor().texel_m();
        let (w, h) = (f64::from(c.width_px) - 0.5, f64::from(c.height_px) - 0.5);
        let (mut min_i, mut min_j, mut max_i, mut max_j) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for pose in [start, end] {
            for (u, v) in [(-0.5, -0.5), (w, -0.5), (-0.5, h), (w, h)] {
                let g = c.pixel_to_ground(pose, Vec2::new(u, v));
                let (i, j) = (g.x / t - 0.5, g.y / t - 0.5);
                min_i = min_i.min(i.floor() as i64);
                min_j = min_j.min(j.floor() as i64);
                max_i = max_i.max(i.ceil() as i64);
                max_j = max_j.max(j.ceil() as i64);
            }
        }
        // A pure rotation sweeps outside the two end views' box only by the
        // sagitta of the arc, at most a pixel or two for one exposure.
        let margin = 4;
        cache.ensure(min_i - margin, min_j - margin, max_i + margin, max_j + margin)?;
        Ok((min_i - margin, min_j - margin))
    }

    /// Gain, vignetting, offset and noise: radiance to 8-bit pixels. The
    /// float-to-byte rounding adds 1.5 x 2^23 and keeps the low mantissa
    /// bits (exact for values clamped to [0, 255]), which vectorises where a
    /// saturating cast does not.
    fn expose(&self, frame_index: u64, out: &mut [u8]) {
        const ROUND: f32 = 12_582_912.0;
        let frame_key = splitmix64(self.noise_key ^ frame_index) as u32;
        let offset = self.offset;
        let table = &self.noise_table[..65_536];
        let pixels = out
            .chunks_exact_mut(2)
            .zip(self.radiance.chunks_exact(2))
            .zip(self.pixel_gain.chunks_exact(2));
        for (pair, ((o, r), g)) in pixels.enumerate() {
            // One hash, two 16-bit draws: one per pixel of the pair.
            let h = lowbias32(pair as u32 ^ frame_key);
            let noise = [table[(h & 0xFFFF) as usize], table[(h >> 16) as usize]];
            for k in 0..2 {
                let value = (f32::from(r[k]) * g[k] + offset + noise[k]).clamp(0.0, 255.0);
                o[k] = ((value + ROUND).to_bits() & 0xFF) as u8;
            }
        }
    }
}

/// Samples the floor at every pixel centre of `camera` at `pose` into `out`
/// (sixteenths of a grey level), one bilinear span per row.
fn sample_floor(
    camera: &CameraModel,
    cache: &TextureCache,
    origin: (i64, i64),
    pose: &Pose2,
    out: &mut [u16],
) {
    let t = cache.floor().texel_m();
    let to_fixed = |v: f64| (v * 65_536.0).round() as i32;
    let (s, co) = pose.theta.sin_cos();
    let k = camera.m_per_px / t;
    let du = (to_fixed(co * k), to_fixed(s * k));
    let (dv_x, dv_y) = (s * k, -co * k);
    let first = camera.pixel_to_ground(pose, Vec2::ZERO);
    let (ox, oy) = (
        first.x / t - 0.5 - origin.0 as f64,
        first.y / t - 0.5 - origin.1 as f64,
    );
    for (v, row) in out.chunks_exact_mut(camera.width_px as usize).enumerate() {
        let vf = v as f64;
        let start = (to_fixed(ox + vf * dv_x), to_fixed(oy + vf * dv_y));
        cache.sample_span(origin, start, du, row);
    }
}

/// A 32-bit integer hash with low bias (Chris Wellons' "lowbias32").
#[inline]
fn lowbias32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^ (x >> 16)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyParams;
    use crate::floor::{Floor, FloorParams, LcdBackground};

    fn rig(params: &SensorParams) -> (TextureCache, Renderer, WalkerBody) {
        let mut floor = FloorParams::default();
        floor.lcd.enabled = true;
        floor.lcd.background = LcdBackground::Plain;
        floor.lcd.brightness_level = 128.0;
        let cache = TextureCache::new(Floor::new(&floor, 3).unwrap(), 1100.0).unwrap();
        let renderer = Renderer::new(CameraModel::default(), params, 3);
        (cache, renderer, WalkerBody::new(&BodyParams::default()).unwrap())
    }

    #[test]
    fn quantiles_are_the_normal_distributions() {
        assert!(normal_quantile(0.5).abs() < 1e-12);
        assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-8);
        assert!((normal_quantile(0.001) + 3.090_232_306).abs() < 1e-8);
    }

    #[test]
    fn noise_has_zero_mean_and_the_stated_spread() {
        let params = SensorParams {
            vignetting: 0.0,
            noise_sigma_level: 3.0,
            ..SensorParams::default()
        };
        let (mut cache, mut renderer, body) = rig(&params);
        let pose = Pose2::IDENTITY;
        let far_walker = Pose2::new(10.0, 10.0, 0.0);
        let mut out = vec![0u8; 512 * 512];
        renderer
            .render(
                &mut cache,
                &body,
                &far_walker,
                &Exposure::still(pose, 9),
                &mut out,
            )
            .unwrap();
        let n = out.len() as f64;
        let mean = out.iter().map(|&p| f64::from(p)).sum::<f64>() / n;
        let var = out.iter().map(|&p| (f64::from(p) - mean).powi(2)).sum::<f64>() / n;
        assert!((mean - 128.0).abs() < 0.02, "mean {mean}");
        // Rounding to whole grey levels adds 1/12 to the variance.
        assert!((var - (9.0 + 1.0 / 12.0)).abs() < 0.1, "variance {var}");
        // A new frame draws new noise; the same frame index the same noise.
        let mut again = vec![0u8; 512 * 512];
        renderer
            .render(
                &mut cache,
                &body,
                &far_walker,
                &Exposure::still(pose, 10),
                &mut again,
            )
            .unwrap();
        assert_ne!(out, again);
        renderer
            .render(
                &mut cache,
                &body,
                &far_walker,
                &Exposure::still(pose, 9),
                &mut again,
            )
            .unwrap();
        assert_eq!(out, again);
    }

    #[test]
    fn a_reused_floor_renders_exactly_as_a_fresh_one() {
        let (mut cache, mut renderer, body) = rig(&SensorParams::default());
        let (a, b) = (Pose2::new(0.3, 0.1, 0.2), Pose2::new(0.31, 0.1, 0.25));
        let walker = Pose2::new(0.3, 0.1, 1.0);
        let mut first = vec![0u8; 512 * 512];
        let mut reused = vec![0u8; 512 * 512];
        renderer
            .render(&mut cache, &body, &walker, &Exposure::still(a, 1), &mut first)
            .unwrap();
        renderer
            .render(&mut cache, &body, &walker, &Exposure::still(a, 1), &mut reused)
            .unwrap();
        assert_eq!(first, reused);
        renderer
            .render(&mut cache, &body, &walker, &Exposure::still(b, 1), &mut reused)
            .unwrap();
        assert_ne!(first, reused);
        let (mut fresh_cache, mut fresh_renderer, _) = rig(&SensorParams::default());
        fresh_renderer
            .render(
                &mut fresh_cache,
                &body,
                &walker,
                &Exposure::still(a, 1),
                &mut reused,
            )
            .unwrap();
        assert_eq!(first, reused);
    }

    #[test]
    fn blur_passes_follow_the_displacement() {
        let (_, renderer, _) = rig(&SensorParams::default());
        let still = Pose2::new(1.0, 1.0, 0.0);
        assert_eq!(renderer.blur_samples(&still, &still), 1);
        let moved = Pose2::new(1.0 + 3.5 * renderer.camera().m_per_px, 1.0, 0.0);
        assert_eq!(renderer.blur_samples(&still, &moved), 4);
        let far = Pose2::new(2.0, 1.0, 0.0);
        assert_eq!(renderer.blur_samples(&still, &far), 8);
    }

    #[test]
    fn rejects_bad_sensor_settings() {
        let interval = 1.0 / 30.0;
        let bad = SensorParams {
            exposure_s: 0.05,
            ..SensorParams::default()
        };
        assert!(bad.validate(interval).is_err());
        let bad = SensorParams {
            delay_s: 0.001,
            ..SensorParams::default()
        };
        assert!(bad.validate(interval).is_err());
        let bad = SensorParams {
            vignetting: 1.0,
            ..SensorParams::default()
        };
        assert!(bad.validate(interval).is_err());
        let bad = SensorParams {
            max_blur_samples: 17,
            ..SensorParams::default()
        };
        assert!(bad.validate(interval).is_err());
        assert!(SensorParams::default().validate(interval).is_ok());
    }
}
