//! Hand-made test images: flat floors, anti-aliased ellipses, noise.

use crate::GrayView;
use geometry::Vec2;

/// An owned grey image for tests.
#[derive(Debug, Clone)]
pub(crate) struct Image {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

impl Image {
    pub fn flat(width: u32, height: u32, level: u8) -> Self {
        Self {
            width,
            height,
            pixels: vec![level; (width * height) as usize],
        }
    }

    pub fn view(&self) -> GrayView<'_> {
        GrayView::new(self.width, self.height, &self.pixels).expect("consistent test image")
    }

    /// Paints a segment of half-width `half_width` (a leg), blended by coverage.
    pub fn segment(&mut self, from: Vec2, to: Vec2, half_width: f64, level: f64) -> &mut Self {
        let margin = Vec2::new(half_width, half_width);
        let (lo, hi) = (
            Vec2::new(from.x.min(to.x), from.y.min(to.y)) - margin,
            Vec2::new(from.x.max(to.x), from.y.max(to.y)) + margin,
        );
        self.paint(lo, hi, level, |p| {
            let d = to - from;
            let t = ((p - from).dot(d) / d.norm_squared()).clamp(0.0, 1.0);
            (p - (from + d * t)).norm() <= half_width
        })
    }

    /// Paints an ellipse of semi-axes `a` (along `angle_rad`, image axes)
    /// and `b`, blended by coverage.
    pub fn ellipse(&mut self, centre: Vec2, a: f64, b: f64, angle_rad: f64, level: f64) -> &mut Self {
        let (s, c) = angle_rad.sin_cos();
        let r = Vec2::new(a.max(b), a.max(b));
        self.paint(centre - r, centre + r, level, |p| {
            let (x, y) = (p.x - centre.x, p.y - centre.y);
            let (along, across) = (c * x + s * y, -s * x + c * y);
            (along / a).powi(2) + (across / b).powi(2) <= 1.0
        })
    }

    /// Blends `level` into every pixel of the box `lo`-`hi` (grown by a
    /// pixel) by the fraction of its 16 x 16 samples `inside`, as the
    /// simulator's anti-aliasing does.
    fn paint(&mut self, lo: Vec2, hi: Vec2, level: f64, inside: impl Fn(Vec2) -> bool) -> &mut Self {
        const N: u32 = 16;
        let first = |x: f64| (x - 1.0).floor().max(0.0) as u32;
        let last = |x: f64, size: u32| ((x + 1.0).ceil().max(0.0) as u32).min(size - 1);
        for v in first(lo.y)..=last(hi.y, self.height) {
            for u in first(lo.x)..=last(hi.x, self.width) {
                let hits = (0..N * N)
                    .filter(|k| {
                        let x = f64::from(u) - 0.5 + (f64::from(k % N) + 0.5) / f64::from(N);
                        let y = f64::from(v) - 0.5 + (f64::from(k / N) + 0.5) / f64::from(N);
                        inside(Vec2::new(x, y))
                    })
                    .count();
                let coverage = hits as f64 / f64::from(N * N);
                let at = (v * self.width + u) as usize;
                let old = f64::from(self.pixels[at]);
                self.pixels[at] = (old + coverage * (level - old)).round() as u8;
            }
        }
        self
    }

    /// The centroid of `floor - I` over the whole image: what a perfect
    /// coverage-weighted estimate gives.
    pub fn darkness_centroid(&self, floor: f64) -> Vec2 {
        let (mut sum, mut weight) = (Vec2::ZERO, 0.0);
        for (k, &p) in self.pixels.iter().enumerate() {
            let w = floor - f64::from(p);
            let (u, v) = ((k as u32 % self.width) as f64, (k as u32 / self.width) as f64);
            sum += Vec2::new(u, v) * w;
            weight += w;
        }
        sum * (1.0 / weight)
    }

    /// Adds approximately Gaussian noise of `sigma` grey levels (sum of 12
    /// uniforms from a seeded hash), clamped to 0..=255.
    pub fn noise(&mut self, sigma: f64, seed: u64) -> &mut Self {
        let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
        let mut uniform = move || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        for p in &mut self.pixels {
            let n: f64 = (0..12).map(|_| uniform()).sum::<f64>() - 6.0;
            *p = (f64::from(*p) + sigma * n).round().clamp(0.0, 255.0) as u8;
        }
        self
    }
}
