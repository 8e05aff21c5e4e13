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
//!    zero-mean noise of standard deviation `noise_sigma_level`. The noise is
//!    a counter-based hash of (seed, frame, pixel) summed over four bytes
//!    (Irwin-Hall, close to Gaussian), so frames are reproducible and the
//!    loop vectorises.
//!
//! `infrared = true` gives the low-contrast look of an IR camera at night:
//! contrast cut to 45 % about mid-grey, twice the noise, stronger vignetting.
//!
//! Cost at rest: one pass of ~15 integer operations per pixel and one pass
//! of float arithmetic, under 1 ms per 512 x 512 frame (see
//! `docs/performance.md`).

use serde::{Deserialize, Serialize};

use crate::body::WalkerBody;
use crate::floor::TextureCache;
use crate::rng::splitmix64;
use crate::SimError;
use geometry::{CameraModel, Pose2};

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
        let nonneg = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(SimError::invalid(field, format!("{v} must be zero or positive")))
            }
        };
        nonneg("sensor.gain", self.gain)?;
        nonneg("sensor.noise_sigma_level", self.noise_sigma_level)?;
        nonneg("sensor.exposure_s", self.exposure_s)?;
        if !self.offset_level.is_finite() {
            return Err(SimError::invalid("sensor.offset_level", "must be finite"));
        }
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
        if !(1..=64).contains(&self.max_blur_samples) {
            return Err(SimError::invalid(
                "sensor.max_blur_samples",
                format!("{} must be between 1 and 64", self.max_blur_samples),
            ));
        }
        Ok(())
    }
}

/// Renders frames into buffers it owns; allocation happens only in [`Renderer::new`].
pub struct Renderer {
    camera: CameraModel,
    max_blur_samples: u32,
    offset: f32,
    noise_scale: f32,
    /// Per-pixel gain (sensor gain x vignetting), per sixteenth of a grey level.
    pixel_gain: Vec<f32>,
    radiance: Vec<u16>,
    scratch: Vec<u16>,
    noise_key: u64,
}

/// Standard deviation of the sum of four uniform bytes.
const IRWIN_HALL_4_SD: f32 = 147.801_86;

impl Renderer {
    pub fn new(camera: CameraModel, params: &SensorParams, seed: u64) -> Self {
        let (contrast, noise, vignetting) = if params.infrared {
            (0.45, 2.0 * params.noise_sigma_level, (params.vignetting * 1.5).min(0.9))
        } else {
            (1.0, params.noise_sigma_level, params.vignetting)
        };
        let offset = params.offset_level + 128.0 * (1.0 - contrast);
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let corner_r2 = camera.principal_u_px.powi(2) + camera.principal_v_px.powi(2);
        let mut pixel_gain = Vec::with_capacity(w * h);
        for v in 0..h {
            for u in 0..w {
                let r2 = (u as f64 - camera.principal_u_px).powi(2) + (v as f64 - camera.principal_v_px).powi(2);
                let falloff = 1.0 - vignetting * r2 / corner_r2.max(1.0);
                pixel_gain.push((params.gain * contrast * falloff / 16.0) as f32);
            }
        }
        Self {
            camera,
            max_blur_samples: params.max_blur_samples,
            offset: offset as f32,
            noise_scale: (noise as f32) / IRWIN_HALL_4_SD,
            pixel_gain,
            radiance: vec![0; w * h],
            scratch: vec![0; w * h],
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
        start: &Pose2,
        end: &Pose2,
        frame_index: u64,
        out: &mut [u8],
    ) -> Result<(), SimError> {
        let n = self.blur_samples(start, end);
        self.ensure_texture(cache, start, end)?;
        self.radiance.fill(0);
        for k in 0..n {
            let pose = start.interpolate(end, (f64::from(k) + 0.5) / f64::from(n));
            if n == 1 {
                self.sample_floor(cache, &pose, true);
                body.draw(&self.camera, &pose, walker, &mut self.radiance);
            } else {
                self.scratch.fill(0);
                self.sample_floor(cache, &pose, false);
                body.draw(&self.camera, &pose, walker, &mut self.scratch);
                for (acc, s) in self.radiance.iter_mut().zip(&self.scratch) {
                    *acc += s;
                }
            }
        }
        self.expose(n, frame_index, out);
        Ok(())
    }

    fn ensure_texture(&self, cache: &mut TextureCache, start: &Pose2, end: &Pose2) -> Result<(), SimError> {
        let c = &self.camera;
        let t = cache.floor().texel_m();
        let (mut min_i, mut min_j, mut max_i, mut max_j) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for pose in [start, end] {
            for (u, v) in [(-0.5, -0.5), (f64::from(c.width_px) - 0.5, -0.5), (-0.5, f64::from(c.height_px) - 0.5), (f64::from(c.width_px) - 0.5, f64::from(c.height_px) - 0.5)] {
                let g = c.pixel_to_ground(pose, geometry::Vec2::new(u, v));
                let (i, j) = (g.x / t - 0.5, g.y / t - 0.5);
                min_i = min_i.min(i.floor() as i64 - 1);
                min_j = min_j.min(j.floor() as i64 - 1);
                max_i = max_i.max(i.ceil() as i64 + 1);
                max_j = max_j.max(j.ceil() as i64 + 1);
            }
        }
        // A pure rotation sweeps outside the two end views' box only by the
        // sagitta of the arc, at most a pixel or two for an 8 ms exposure.
        let margin = 4;
        cache.ensure(min_i - margin, min_j - margin, max_i + margin, max_j + margin)
    }

    fn sample_floor(&mut self, cache: &TextureCache, pose: &Pose2, into_radiance: bool) {
        let c = self.camera;
        let t = cache.floor().texel_m();
        let to_fixed = |v: f64| (v * 4_294_967_296.0).round() as i64;
        let (s, co) = pose.theta.sin_cos();
        let k = c.m_per_px / t;
        let (du_x, du_y) = (co * k, s * k);
        let (dv_x, dv_y) = (s * k, -co * k);
        let origin = c.pixel_to_ground(pose, geometry::Vec2::ZERO);
        let (ox, oy) = (origin.x / t - 0.5, origin.y / t - 0.5);
        let w = c.width_px as usize;
        let buf = if into_radiance { &mut self.radiance } else { &mut self.scratch };
        for (v, row) in buf.chunks_exact_mut(w).enumerate() {
            let vf = v as f64;
            cache.add_bilinear_span(
                to_fixed(ox + vf * dv_x),
                to_fixed(oy + vf * dv_y),
                to_fixed(du_x),
                to_fixed(du_y),
                row,
            );
        }
    }

    fn expose(&self, samples: u32, frame_index: u64, out: &mut [u8]) {
        let frame_key = splitmix64(self.noise_key ^ frame_index) as u32;
        let inv_samples = 1.0 / samples as f32;
        let (offset, noise_scale) = (self.offset, self.noise_scale);
        for (p, ((o, &r), &g)) in out.iter_mut().zip(&self.radiance).zip(&self.pixel_gain).enumerate() {
            let h = lowbias32(p as u32 ^ frame_key);
            let bytes = (h & 0xFF) + ((h >> 8) & 0xFF) + ((h >> 16) & 0xFF) + (h >> 24);
            let noise = (bytes as f32 - 510.0) * noise_scale;
            let value = f32::from(r) * inv_samples * g + offset + noise;
            *o = (value + 0.5).clamp(0.0, 255.0) as u8;
        }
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
