//! Image pyramids for coarse-to-fine tracking: level 0 is a copy of the
//! frame, level `L` halves level `L - 1` by 2 x 2 means, and bilinear
//! sampling reads any level at sub-pixel positions.
//!
//! Coordinates: pixel `(i, j)` of level `L` is the mean of level-0 pixels
//! `2^L i .. 2^L (i + 1)`, so its centre sits at level-0 coordinate
//! `2^L (i + 0.5) - 0.5`; [`to_level`] and [`from_level`] convert. Building
//! costs one read of the frame (about 1.3 x its size in all); buffers are
//! allocated once, by [`Pyramid::new`].

use crate::GrayView;

/// One level: an owned 8-bit image.
#[derive(Debug, Clone)]
pub(crate) struct Plane {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<u8>,
}

impl Plane {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            pixels: vec![0; width * height],
        }
    }

    /// The grey level at the integer pixel `(u, v)`, in bounds by the caller.
    #[cfg(test)]
    pub fn at(&self, u: usize, v: usize) -> f32 {
        f32::from(self.pixels[v * self.width + u])
    }

    /// Whether a square of half side `half_px` around `(x, y)` lies where
    /// [`Plane::sample`] may read: `0 <= x - half`, `x + half < width - 1`.
    #[inline]
    pub fn holds(&self, x: f32, y: f32, half_px: f32) -> bool {
        x - half_px >= 0.0
            && y - half_px >= 0.0
            && x + half_px < (self.width - 1) as f32
            && y + half_px < (self.height - 1) as f32
    }

    /// Bilinear interpolation at `(x, y)`; the caller keeps
    /// `0 <= x < width - 1` and `0 <= y < height - 1` (see [`Plane::holds`]).
    #[inline]
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        let (u, v) = (x as usize, y as usize);
        let (fx, fy) = (x - u as f32, y - v as f32);
        let w = self.width;
        // One bounds check for the four neighbours.
        let p = &self.pixels[v * w + u..v * w + u + w + 2];
        let top = f32::from(p[0]) + fx * (f32::from(p[1]) - f32::from(p[0]));
        let bottom = f32::from(p[w]) + fx * (f32::from(p[w + 1]) - f32::from(p[w]));
        top + fy * (bottom - top)
    }
}

impl Plane {
    /// Bilinear samples of the `side x side` grid of unit spacing whose
    /// first point is `(x, y)`, row-major into `out`; the caller keeps the
    /// grid where [`Plane::sample`] may read. All points share one
    /// fractional offset, so the weights are computed once: about 4 times
    /// cheaper than `side²` calls of `sample`.
    pub fn sample_grid(&self, x: f32, y: f32, side: usize, out: &mut Vec<f32>) {
        out.clear();
        let (u, v) = (x as usize, y as usize);
        let (fx, fy) = (x - u as f32, y - v as f32);
        let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
        for j in 0..side {
            let top = &self.pixels[(v + j) * self.width + u..][..side + 1];
            let bottom = &self.pixels[(v + j + 1) * self.width + u..][..side + 1];
            for i in 0..side {
                out.push(
                    weights[0] * f32::from(top[i])
                        + weights[1] * f32::from(top[i + 1])
                        + weights[2] * f32::from(bottom[i])
                        + weights[3] * f32::from(bottom[i + 1]),
                );
            }
        }
    }
}

/// A level-0 coordinate on level `level`.
#[inline]
pub(crate) fn to_level(x: f32, level: usize) -> f32 {
    let f = (1u32 << level) as f32;
    (x + 0.5) / f - 0.5
}

/// A level-`level` coordinate on level 0.
#[inline]
pub(crate) fn from_level(x: f32, level: usize) -> f32 {
    let f = (1u32 << level) as f32;
    (x + 0.5) * f - 0.5
}

/// The levels of one frame, finest first.
#[derive(Debug, Clone)]
pub(crate) struct Pyramid {
    pub levels: Vec<Plane>,
}

impl Pyramid {
    /// Buffers for a `width x height` frame and `levels` levels (at least 1);
    /// a level is kept only while both its sides are at least 8 pixels.
    pub fn new(width: usize, height: usize, levels: usize) -> Self {
        let mut planes = vec![Plane::new(width, height)];
        while planes.len() < levels.max(1) {
            let last = &planes[planes.len() - 1];
            let (w, h) = (last.width / 2, last.height / 2);
            if w < 8 || h < 8 {
                break;
            }
            planes.push(Plane::new(w, h));
        }
        Self { levels: planes }
    }

    /// Copies `frame` into level 0 and rebuilds the coarser levels. The
    /// caller checks that the frame has level 0's size.
    pub fn build(&mut self, frame: &GrayView<'_>) {
        self.levels[0].pixels.copy_from_slice(frame.pixels);
        for level in 1..self.levels.len() {
            let (fine, coarse) = self.levels.split_at_mut(level);
            halve(&fine[level - 1], &mut coarse[0]);
        }
    }
}

/// `coarse(i, j)` = the rounded mean of the 2 x 2 block of `fine` at `(2i, 2j)`.
fn halve(fine: &Plane, coarse: &mut Plane) {
    let w = coarse.width;
    for (v, out) in coarse.pixels.chunks_exact_mut(w).enumerate() {
        let top = &fine.pixels[2 * v * fine.width..][..2 * w];
        let bottom = &fine.pixels[(2 * v + 1) * fine.width..][..2 * w];
        for ((o, t), b) in out
            .iter_mut()
            .zip(top.chunks_exact(2))
            .zip(bottom.chunks_exact(2))
        {
            let sum = u16::from(t[0]) + u16::from(t[1]) + u16::from(b[0]) + u16::from(b[1]);
            *o = ((sum + 2) >> 2) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_and_average() {
        let pixels: Vec<u8> = (0..64 * 32).map(|k| (k % 64) as u8 * 2).collect();
        let view = GrayView::new(64, 32, &pixels).unwrap();
        let mut p = Pyramid::new(64, 32, 5);
        assert_eq!(p.levels.len(), 3, "16 x 8 is the last level of at least 8 px");
        p.build(&view);
        assert_eq!((p.levels[1].width, p.levels[1].height), (32, 16));
        // Columns 2i and 2i+1 hold 4i and 4i+2: mean 4i+1.
        assert_eq!(p.levels[1].at(3, 5), 13.0);
        assert_eq!(p.levels[2].at(1, 1), 4.0 * 2.0 + 3.0);
    }

    #[test]
    fn sampling_is_bilinear_and_coordinates_round_trip() {
        let pixels: Vec<u8> = (0..16 * 16)
            .map(|k| ((k % 16) * 3 + (k / 16) * 5) as u8)
            .collect();
        let mut p = Pyramid::new(16, 16, 1);
        p.build(&GrayView::new(16, 16, &pixels).unwrap());
        let plane = &p.levels[0];
        // A linear image is reproduced exactly.
        assert!((plane.sample(2.25, 3.5) - (2.25 * 3.0 + 3.5 * 5.0)).abs() < 1e-4);
        assert!(plane.holds(1.0, 1.0, 1.0) && !plane.holds(15.0, 3.0, 0.0));
        for level in 0..4 {
            assert!((from_level(to_level(7.3, level), level) - 7.3).abs() < 1e-5);
        }
        let mut grid = Vec::new();
        plane.sample_grid(2.25, 3.5, 3, &mut grid);
        for (k, g) in grid.iter().enumerate() {
            let (x, y) = (2.25 + (k % 3) as f32, 3.5 + (k / 3) as f32);
            assert!((g - plane.sample(x, y)).abs() < 1e-4);
        }
        assert_eq!(
            to_level(1.5, 1),
            0.5,
            "level-0 1.5 lies between the centres of level-1 pixels 0 (0.5) and 1 (2.5)"
        );
    }
}
