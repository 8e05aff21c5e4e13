//! A floor made from a photograph (`[floor] image = "floor.png"`), laid on
//! the ground and mirror-tiled so that it covers an arena of any size.
//!
//! The picture ([`crate::picture`]: PNG or JPEG, colour made grey with the
//! BT.601 weights) lies face up with its columns along ground +x and its
//! rows along -y (as the camera's image runs at heading 0, so a camera at
//! heading 0 sees it upright). Pixel `(i, j)` of a picture of `s` metres per
//! pixel (`image_m_per_px`) is centred at ground `x = (i + ½) s`, `y = -(j +
//! ½) s`. Outside the picture it is mirrored: index `k` of a side of `n`
//! pixels reads pixel `m = k mod 2n` when `m < n`, else `2n - 1 - m`, so the
//! floor is continuous across tile edges, with no seams for visual odometry
//! to lock on to (but a repeat every `2 n s` metres).
//!
//! Levels: `L = mean_level + contrast * (g - ḡ)` for the picture's grey
//! level `g` and its mean `ḡ`: the floor's mean is `mean_level`, as for the
//! procedural patterns, and `contrast` scales the photograph's own.
//!
//! Between pixel centres the floor is bilinear: `L(x) = (1 - f) L[i] + f
//! L[i + 1]` along each axis. A picture much finer than the texture's texel
//! (`s < texel_m / 2`) is first averaged over boxes of `k = floor(texel_m /
//! s)` pixels (`s' = k s`), so the texture cache's point samples do not
//! alias its fine detail.

use std::path::Path;

use super::FloorParams;
use crate::picture::{self, Picture};
use crate::validate::positive;
use crate::SimError;

/// A photograph laid on the floor, ready to sample.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotoFloor {
    width: usize,
    height: usize,
    /// Floor level of each (box-averaged) pixel, grey levels.
    levels: Vec<f32>,
    /// Metres per (box-averaged) pixel.
    m_per_px: f64,
}

/// The pixel that index `k` of a side of `n` mirrored pixels reads.
#[inline]
fn mirror(k: i64, n: i64) -> usize {
    let m = k.rem_euclid(2 * n);
    (if m < n { m } else { 2 * n - 1 - m }) as usize
}

impl PhotoFloor {
    /// The photograph of `params.image` with `params`' scale and levels.
    pub fn load(params: &FloorParams) -> Result<Self, SimError> {
        positive("floor.image_m_per_px", params.image_m_per_px)?;
        let picture = picture::load("floor.image", Path::new(&params.image))?;
        Ok(Self::new(
            &picture,
            params.image_m_per_px,
            params.mean_level,
            params.contrast,
            params.texel_m,
        ))
    }

    /// `picture` at `m_per_px`, its levels mapped to `mean_level` and
    /// `contrast`, box-averaged where it is finer than half of `texel_m`.
    pub fn new(picture: &Picture, m_per_px: f64, mean_level: f64, contrast: f64, texel_m: f64) -> Self {
        let k = ((texel_m / m_per_px).floor() as usize).clamp(1, picture.width.min(picture.height));
        let k = if k >= 2 { k } else { 1 };
        let (width, height) = (picture.width / k, picture.height / k);
        let mean = picture.mean();
        let norm = 1.0 / (k * k) as f64;
        let mut levels = Vec::with_capacity(width * height);
        for j in 0..height {
            for i in 0..width {
                let mut sum = 0.0f64;
                for dj in 0..k {
                    for di in 0..k {
                        sum += f64::from(picture.grey_at(i * k + di, j * k + dj));
                    }
                }
                levels.push((mean_level + contrast * (sum * norm - mean)) as f32);
            }
        }
        Self {
            width,
            height,
            levels,
            m_per_px: m_per_px * k as f64,
        }
    }

    /// Metres per pixel of the photograph as sampled (after any averaging).
    pub fn m_per_px(&self) -> f64 {
        self.m_per_px
    }

    /// Width and height of the photograph as sampled, pixels.
    pub fn size_px(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The floor level at a ground point, grey levels (bilinear, mirrored).
    pub fn radiance(&self, x_m: f64, y_m: f64) -> f64 {
        let fx = x_m / self.m_per_px - 0.5;
        let fy = -y_m / self.m_per_px - 0.5;
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let (w, h) = (self.width as i64, self.height as i64);
        let (i0, j0) = (x0 as i64, y0 as i64);
        let (ia, ib) = (mirror(i0, w), mirror(i0 + 1, w));
        let (ja, jb) = (mirror(j0, h) * self.width, mirror(j0 + 1, h) * self.width);
        let at = |index: usize| f64::from(self.levels[index]);
        let top = at(ja + ia) + tx * (at(ja + ib) - at(ja + ia));
        let bottom = at(jb + ia) + tx * (at(jb + ib) - at(jb + ia));
        top + ty * (bottom - top)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 4 x 4 picture with levels 10 (i + 4 j): 0 to 150.
    fn four_by_four() -> Picture {
        Picture {
            width: 4,
            height: 4,
            grey: (0..16).map(|k| 10.0 * k as f32).collect(),
            alpha: None,
        }
    }

    fn identity_floor() -> PhotoFloor {
        // Mean level = the picture's mean (75) and contrast 1: levels kept.
        PhotoFloor::new(&four_by_four(), 0.001, 75.0, 1.0, 0.0005)
    }

    fn at_pixel(floor: &PhotoFloor, i: f64, j: f64) -> f64 {
        floor.radiance((i + 0.5) * 0.001, -(j + 0.5) * 0.001)
    }

    #[test]
    fn pixel_centres_read_their_pixels() {
        let f = identity_floor();
        for j in 0..4 {
            for i in 0..4 {
                let want = 10.0 * (i + 4 * j) as f64;
                assert!(
                    (at_pixel(&f, i as f64, j as f64) - want).abs() < 1e-9,
                    "({i}, {j})"
                );
            }
        }
    }

    #[test]
    fn between_centres_it_is_bilinear() {
        let f = identity_floor();
        // Half way between (1, 2) = 90 and (2, 2) = 100; a quarter down to row 3.
        assert!((at_pixel(&f, 1.5, 2.0) - 95.0).abs() < 1e-9);
        assert!((at_pixel(&f, 1.0, 2.25) - (90.0 + 0.25 * 40.0)).abs() < 1e-9);
        assert!((at_pixel(&f, 0.5, 0.5) - 25.0).abs() < 1e-9);
    }

    #[test]
    fn it_is_mirror_tiled_in_every_direction() {
        let f = identity_floor();
        // Column 4 is column 3 mirrored, column 5 column 2, ..., column 8 column 0 again.
        for (i, src) in [(4, 3), (5, 2), (7, 0), (8, 0), (9, 1), (-1, 0), (-2, 1), (-5, 3)] {
            for j in 0..4 {
                let want = 10.0 * (src + 4 * j) as f64;
                assert!((at_pixel(&f, i as f64, j as f64) - want).abs() < 1e-9, "{i} {j}");
            }
        }
        // Rows too, and far away (1000 tiles over).
        assert!((at_pixel(&f, 2.0, -1.0) - 20.0).abs() < 1e-9);
        assert!((at_pixel(&f, 2.0 + 8000.0, 5.0 + 8000.0) - 100.0).abs() < 1e-9);
        // At a tile's edge the floor is flat (pixel 3 and its mirror 4 agree).
        assert!((at_pixel(&f, 3.5, 1.0) - 70.0).abs() < 1e-9);
    }

    #[test]
    fn levels_follow_mean_and_contrast() {
        let f = PhotoFloor::new(&four_by_four(), 0.001, 100.0, 0.5, 0.0005);
        assert!((at_pixel(&f, 0.0, 0.0) - (100.0 - 37.5)).abs() < 1e-6);
        assert!((at_pixel(&f, 3.0, 3.0) - (100.0 + 37.5)).abs() < 1e-6);
    }

    #[test]
    fn a_fine_picture_is_box_averaged_to_the_texel() {
        // 0.2 mm pixels, 0.5 mm texels: 2 x 2 boxes, 0.4 mm pixels.
        let f = PhotoFloor::new(&four_by_four(), 0.0002, 75.0, 1.0, 0.0005);
        assert_eq!(f.size_px(), (2, 2));
        assert!((f.m_per_px() - 0.0004).abs() < 1e-12);
        // Box (0, 0) holds 0, 10, 40, 50.
        assert!((f.radiance(0.0002, -0.0002) - 25.0).abs() < 1e-6);
    }
}
