//! Procedural noise on an infinite lattice: gradient noise, fractal sums of it
//! and cellular (Worley) noise. Everything is a pure function of the position
//! and a 64-bit key, so any patch of the arena can be generated alone, in any
//! order, and always comes out the same: the floor never repeats and never
//! has to be held in memory whole.
//!
//! Coordinates are in lattice units (the caller divides metres by the
//! feature size). Cost: one gradient-noise sample is four hashes and a
//! quintic blend (~10 ns); a Worley sample is nine hashes.

use std::f64::consts::FRAC_1_SQRT_2;

use crate::rng::splitmix64;

/// Hash of an integer lattice point under `key`.
#[inline]
pub fn hash2(ix: i64, iy: i64, key: u64) -> u64 {
    splitmix64(
        key ^ (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    )
}

/// The top 53 bits of a hash as a uniform number in `[0, 1)`.
#[inline]
pub fn unit_f64(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Sixteen unit gradients, evenly spread.
const GRADIENTS: [(f64, f64); 16] = {
    let mut g = [(0.0, 0.0); 16];
    // cos/sin of k * 22.5 degrees, written out because const fn has no trig.
    let c = [
        1.0,
        0.923_879_532_511_286_7,
        FRAC_1_SQRT_2,
        0.382_683_432_365_089_8,
        0.0,
        -0.382_683_432_365_089_8,
        -FRAC_1_SQRT_2,
        -0.923_879_532_511_286_7,
        -1.0,
        -0.923_879_532_511_286_7,
        -FRAC_1_SQRT_2,
        -0.382_683_432_365_089_8,
        0.0,
        0.382_683_432_365_089_8,
        FRAC_1_SQRT_2,
        0.923_879_532_511_286_7,
    ];
    let mut k = 0;
    while k < 16 {
        g[k] = (c[k], c[(k + 12) % 16]);
        k += 1;
    }
    g
};

#[inline]
fn quintic(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

#[inline]
fn corner(ix: i64, iy: i64, dx: f64, dy: f64, key: u64) -> f64 {
    let (gx, gy) = GRADIENTS[(hash2(ix, iy, key) >> 60) as usize];
    gx * dx + gy * dy
}

/// Gradient (Perlin-style) noise at `(x, y)` lattice units, roughly in
/// `[-0.7, 0.7]`, zero at lattice points, smooth (C2) everywhere.
pub fn gradient_noise(x: f64, y: f64, key: u64) -> f64 {
    let x0 = x.floor();
    let y0 = y.floor();
    let (ix, iy) = (x0 as i64, y0 as i64);
    let (fx, fy) = (x - x0, y - y0);
    let n00 = corner(ix, iy, fx, fy, key);
    let n10 = corner(ix + 1, iy, fx - 1.0, fy, key);
    let n01 = corner(ix, iy + 1, fx, fy - 1.0, key);
    let n11 = corner(ix + 1, iy + 1, fx - 1.0, fy - 1.0, key);
    let (sx, sy) = (quintic(fx), quintic(fy));
    let a = n00 + sx * (n10 - n00);
    let b = n01 + sx * (n11 - n01);
    a + sy * (b - a)
}

/// Fractal sum of `octaves` gradient-noise layers, each twice the frequency
/// and half the amplitude of the last, normalised to a standard deviation
/// of about 0.25 whatever the number of octaves.
pub fn fbm(x: f64, y: f64, octaves: u32, key: u64) -> f64 {
    let mut sum = 0.0;
    let mut amplitude = 1.0;
    let mut norm = 0.0;
    let (mut fx, mut fy) = (x, y);
    for octave in 0..octaves {
        let layer_key = key.wrapping_add(u64::from(octave).wrapping_mul(0x5851_F42D_4C95_7F2D));
        sum += amplitude * gradient_noise(fx, fy, layer_key);
        norm += amplitude * amplitude;
        amplitude *= 0.5;
        // Rotate a little between octaves so lattice axes do not line up.
        let (rx, ry) = (0.8 * fx - 0.6 * fy, 0.6 * fx + 0.8 * fy);
        fx = 2.0 * rx + 17.3;
        fy = 2.0 * ry - 5.1;
    }
    if norm > 0.0 {
        sum / norm.sqrt()
    } else {
        0.0
    }
}

/// The nearest and second-nearest feature points of a jittered-grid cellular
/// pattern (one feature point per unit cell).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Distance to the nearest feature point, lattice units.
    pub nearest: f64,
    /// Distance to the second nearest.
    pub second: f64,
    /// A hash identifying the nearest point's cell (for its colour, size...).
    pub id: u64,
}

/// Worley noise at `(x, y)`: searches the 3 x 3 cells around the point.
pub fn worley(x: f64, y: f64, key: u64) -> Cell {
    let (cx, cy) = (x.floor() as i64, y.floor() as i64);
    let mut best = (f64::INFINITY, f64::INFINITY, 0u64);
    for oy in -1..=1 {
        for ox in -1..=1 {
            let (ix, iy) = (cx + ox, cy + oy);
            let h = hash2(ix, iy, key);
            // The feature point's offsets come from the two halves of one hash.
            let px = ix as f64 + (h & 0xFFFF_FFFF) as f64 * (1.0 / 4_294_967_296.0);
            let py = iy as f64 + (h >> 32) as f64 * (1.0 / 4_294_967_296.0);
            let d2 = (px - x) * (px - x) + (py - y) * (py - y);
            if d2 < best.0 {
                best = (d2, best.0, h);
            } else if d2 < best.1 {
                best.1 = d2;
            }
        }
    }
    Cell {
        nearest: best.0.sqrt(),
        second: best.1.sqrt(),
        id: best.2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_noise_is_zero_on_the_lattice_and_bounded() {
        for i in -5..5 {
            assert_eq!(gradient_noise(i as f64, (2 * i) as f64, 42), 0.0);
        }
        let mut max = 0.0f64;
        for k in 0..10_000 {
            let v = gradient_noise(k as f64 * 0.137, k as f64 * 0.071, 7);
            max = max.max(v.abs());
        }
        assert!(max < 1.0 && max > 0.2, "max {max}");
    }

    #[test]
    fn noise_depends_on_key_and_is_repeatable() {
        assert_eq!(fbm(3.3, -1.2, 4, 1), fbm(3.3, -1.2, 4, 1));
        assert_ne!(fbm(3.3, -1.2, 4, 1), fbm(3.3, -1.2, 4, 2));
    }

    #[test]
    fn fbm_has_the_stated_spread() {
        let n = 20_000;
        let vals: Vec<f64> = (0..n)
            .map(|k| fbm(k as f64 * 0.731 + 0.1, (k % 97) as f64 * 1.37 + 0.2, 5, 9))
            .collect();
        let mean = vals.iter().sum::<f64>() / n as f64;
        let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((0.15..0.35).contains(&sd), "sd {sd}");
    }

    #[test]
    fn worley_distances_are_ordered() {
        for k in 0..1000 {
            let c = worley(k as f64 * 0.37, k as f64 * -0.21, 3);
            assert!(c.nearest <= c.second);
            assert!(c.nearest < 1.5);
        }
    }
}
