//! The walker drawn from a picture (`[body] sprite = "ant.png"`): a
//! photograph of the animal, turned to its heading, scaled to its length
//! and composited over the floor.
//!
//! **What the picture says.** With an alpha channel, pixel `(i, j)` covers
//! the floor by its opacity `a` and shows its grey level `g` times
//! `sprite_gain` (clamped to 255). Without one,
//! the picture darkens the floor it lies on, as a print would (multiply):
//! `out = floor * g / 255`, which is compositing with coverage `a = 1 - g /
//! 255` and level 0. `sprite_invert` lightens instead, for an animal that
//! shines under infrared light: level `255 - g` with alpha, and without it
//! `out = floor + a (255 - floor)` (screen), level 255. (Without alpha the
//! grey level is the coverage, so `sprite_gain` must stay 1.)
//!
//! **Geometry.** The walker's reference point (the position the walker
//! models move and the truth reports) is `sprite_centre_px` when given (the
//! body's centre as measured on the picture, legs and wings left out), else
//! the coverage-weighted centroid `c = sum a (i, j) / sum a` of the picture
//! (pixel centres at integers), as the drawn body's is the centroid of its
//! silhouette. The head points at
//! `sprite_heading_deg` (counter-clockwise from the picture's +column, rows
//! running down: 90 is up). The body is `sprite_body_px` pixels long in the
//! picture (0: the extent of the pixels with `a > 1/2` along the head's
//! direction, one pixel added for the pixels' own width) and
//! `sprite_length_mm` long on the ground, so one picture pixel is `s =
//! sprite_length_mm / 1000 / sprite_body_px` metres. A body-frame point `(x,
//! y)` (x forward, y left, metres) is at picture position `c + (x e + y l) /
//! s`, with `e = (cos φ, -sin φ)` and `l = (-sin φ, -cos φ)` the head and
//! left directions in picture coordinates.
//!
//! **Drawing with sub-pixel fidelity.** A camera pixel sees the average of
//! the picture over its footprint. At construction the picture is averaged
//! over a box one camera pixel wide centred on every node of a body-frame
//! grid of spacing `h = m_per_px / 4` (by supersampling its bilinear
//! interpolation `q x q` times; a picture much finer than the camera is
//! first averaged down to about an eighth of a camera pixel), for coverage
//! `A` and premultiplied level `P = a g`. Drawing then needs, per camera
//! pixel of the walker's box, one bilinear lookup of `(A, P)` at the pixel
//! centre's body-frame position and `out = (1 - A) floor + P`: a few
//! microseconds, like the drawn body. A box filter keeps the centroid of
//! what it filters, so the centroid of the drawn coverage stays on the
//! reference point (to ~0.01 px, `tests::the_centroid_lands_on_the_truth`).

use std::path::Path;

use crate::body::{BodyParams, PixelBox};
use crate::picture::{self, Picture};
use crate::validate::{finite, non_negative, positive};
use crate::SimError;
use geometry::{CameraModel, Pose2, Vec2};

/// The largest distance from the reference point a sprite may reach, camera
/// pixels (a walker half as wide as the frame; the prefiltered grid is then
/// about 2000 x 2000 nodes).
const MAX_REACH_CAMERA_PX: f64 = 256.0;

/// A sprite ready to draw: prefiltered coverage and level on a body-frame grid.
#[derive(Debug, Clone, PartialEq)]
pub struct SpriteBody {
    /// Grid spacing, metres.
    step_m: f64,
    /// Body-frame position of node (0, 0), metres.
    origin: Vec2,
    nx: usize,
    ny: usize,
    /// Coverage `A` of each node, 0-1.
    cover: Vec<f32>,
    /// Premultiplied level `P` of each node, grey levels.
    fill: Vec<f32>,
    /// Distance from the reference point enclosing everything drawn, metres.
    reach_m: f64,
    /// Metres per picture pixel.
    sprite_m_per_px: f64,
}

/// Coverage and premultiplied level of every picture pixel.
struct Layers {
    width: usize,
    height: usize,
    cover: Vec<f32>,
    fill: Vec<f32>,
}

impl Layers {
    fn new(picture: &Picture, gain: f32, invert: bool) -> Self {
        let (cover, fill) = match &picture.alpha {
            Some(alpha) => picture
                .grey
                .iter()
                .zip(alpha)
                .map(|(&g, &a)| {
                    let g = (g * gain).min(255.0);
                    (a, a * if invert { 255.0 - g } else { g })
                })
                .unzip(),
            None => picture
                .grey
                .iter()
                .map(|&g| {
                    let a = 1.0 - g / 255.0;
                    (a, if invert { 255.0 * a } else { 0.0 })
                })
                .unzip(),
        };
        Self {
            width: picture.width,
            height: picture.height,
            cover,
            fill,
        }
    }

    /// Averages `k x k` boxes (the last partial ones dropped).
    fn shrink(&self, k: usize) -> Self {
        let (width, height) = ((self.width / k).max(1), (self.height / k).max(1));
        let mut out = Self {
            width,
            height,
            cover: Vec::with_capacity(width * height),
            fill: Vec::with_capacity(width * height),
        };
        for j in 0..height {
            for i in 0..width {
                let (mut a, mut p, mut n) = (0.0f32, 0.0f32, 0.0f32);
                for y in j * k..((j + 1) * k).min(self.height) {
                    for x in i * k..((i + 1) * k).min(self.width) {
                        a += self.cover[y * self.width + x];
                        p += self.fill[y * self.width + x];
                        n += 1.0;
                    }
                }
                out.cover.push(a / n);
                out.fill.push(p / n);
            }
        }
        out
    }

    /// Bilinear `(A, P)` at picture position `(x, y)`, transparent outside.
    fn sample(&self, x: f64, y: f64) -> (f32, f32) {
        let (x0, y0) = (x.floor(), y.floor());
        let (tx, ty) = ((x - x0) as f32, (y - y0) as f32);
        let (i0, j0) = (x0 as i64, y0 as i64);
        let (w, h) = (self.width as i64, self.height as i64);
        let mut out = (0.0f32, 0.0f32);
        for (dj, wy) in [(0, 1.0 - ty), (1, ty)] {
            for (di, wx) in [(0, 1.0 - tx), (1, tx)] {
                let (i, j) = (i0 + di, j0 + dj);
                if (0..w).contains(&i) && (0..h).contains(&j) {
                    let index = (j * w + i) as usize;
                    out.0 += wx * wy * self.cover[index];
                    out.1 += wx * wy * self.fill[index];
                }
            }
        }
        out
    }
}

impl SpriteBody {
    /// Checks the sprite keys of `params` (not the picture itself).
    pub fn validate_values(params: &BodyParams) -> Result<(), SimError> {
        positive("body.sprite_length_mm", params.sprite_length_mm)?;
        non_negative("body.sprite_body_px", params.sprite_body_px)?;
        finite("body.sprite_heading_deg", params.sprite_heading_deg)?;
        non_negative("body.sprite_gain", params.sprite_gain)?;
        match params.sprite_centre_px.as_slice() {
            [] => Ok(()),
            [u, v] if u.is_finite() && v.is_finite() => Ok(()),
            other => Err(SimError::invalid(
                "body.sprite_centre_px",
                format!("{other:?} must be [column, row] in pixels, or [] for the centroid"),
            )),
        }
    }

    /// The sprite of `params.sprite`, prefiltered for a camera of `m_per_px`.
    pub fn load(params: &BodyParams, m_per_px: f64) -> Result<Self, SimError> {
        Self::validate_values(params)?;
        let picture = picture::load("body.sprite", Path::new(&params.sprite))?;
        Self::new(&picture, params, m_per_px)
    }

    /// The sprite of `picture` with the sprite keys of `params`, for a camera
    /// of `m_per_px`. Fails on a picture with nothing opaque in it.
    pub fn new(picture: &Picture, params: &BodyParams, m_per_px: f64) -> Result<Self, SimError> {
        Self::validate_values(params)?;
        positive("camera.m_per_px", m_per_px)?;
        if picture.alpha.is_none() && params.sprite_gain != 1.0 {
            return Err(SimError::invalid(
                "body.sprite_gain",
                format!(
                    "{}: a sprite without alpha darkens by its grey levels; sprite_gain must be 1",
                    params.sprite.display()
                ),
            ));
        }
        let layers = Layers::new(picture, params.sprite_gain as f32, params.sprite_invert);
        let phi = params.sprite_heading_deg.to_radians();
        let head = Vec2::new(phi.cos(), -phi.sin());
        let left = Vec2::new(-phi.sin(), -phi.cos());
        // Centroid, opaque extent along the head and reach, picture pixels.
        let (mut sum, mut weight) = (Vec2::ZERO, 0.0f64);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for j in 0..layers.height {
            for i in 0..layers.width {
                let a = f64::from(layers.cover[j * layers.width + i]);
                let p = Vec2::new(i as f64, j as f64);
                sum += p * a;
                weight += a;
                if a > 0.5 {
                    lo = lo.min(p.dot(head));
                    hi = hi.max(p.dot(head));
                }
            }
        }
        if weight <= 0.0 || !lo.is_finite() {
            return Err(SimError::invalid(
                "body.sprite",
                format!(
                    "{}: the sprite has no opaque pixels (alpha > 1/2, or darker than mid-grey without alpha)",
                    params.sprite.display()
                ),
            ));
        }
        let centre = match params.sprite_centre_px.as_slice() {
            &[u, v] => {
                let (w, h) = (layers.width as f64, layers.height as f64);
                if !((-0.5..w - 0.5).contains(&u) && (-0.5..h - 0.5).contains(&v)) {
                    return Err(SimError::invalid(
                        "body.sprite_centre_px",
                        format!("[{u}, {v}] is outside the {w} x {h} sprite"),
                    ));
                }
                Vec2::new(u, v)
            }
            _ => sum * (1.0 / weight),
        };
        let body_px = if params.sprite_body_px > 0.0 {
            params.sprite_body_px
        } else {
            hi - lo + 1.0
        };
        let sprite_m_per_px = params.sprite_length_mm / 1000.0 / body_px;
        let mut reach_px = 0.0f64;
        for j in 0..layers.height {
            for i in 0..layers.width {
                if layers.cover[j * layers.width + i] > 0.0 {
                    reach_px = reach_px.max(Vec2::new(i as f64, j as f64).distance(centre));
                }
            }
        }
        let reach_m = (reach_px + 1.0) * sprite_m_per_px;
        if reach_m / m_per_px > MAX_REACH_CAMERA_PX {
            return Err(SimError::invalid(
                "body.sprite_length_mm",
                format!(
                    "the sprite would be {:.0} camera pixels across; at most {:.0} are drawn",
                    2.0 * reach_m / m_per_px,
                    2.0 * MAX_REACH_CAMERA_PX
                ),
            ));
        }

        // Average a picture much finer than the camera down to ~1/8 of a
        // camera pixel, then supersample each node's one-pixel box.
        let shrink = ((m_per_px / 8.0 / sprite_m_per_px).floor() as usize)
            .min(layers.width.min(layers.height))
            .max(1);
        let (layers, centre, picture_m) = if shrink >= 2 {
            // Pixel (i, j) of the shrunk picture averages pixels k i .. k i + k - 1.
            let offset = 0.5 * (shrink as f64 - 1.0);
            let centre = (centre - Vec2::new(offset, offset)) * (1.0 / shrink as f64);
            (layers.shrink(shrink), centre, sprite_m_per_px * shrink as f64)
        } else {
            (layers, centre, sprite_m_per_px)
        };
        let q = ((m_per_px / picture_m).ceil() as usize).clamp(4, 24);
        let step_m = m_per_px / 4.0;
        let half_m = reach_m + m_per_px;
        let n = (2.0 * half_m / step_m).ceil() as usize + 1;
        let origin = Vec2::new(-half_m, -half_m);
        let (mut cover, mut fill) = (Vec::with_capacity(n * n), Vec::with_capacity(n * n));
        let to_picture = |b: Vec2| centre + (head * b.x + left * b.y) * (1.0 / picture_m);
        let norm = 1.0 / (q * q) as f32;
        for gy in 0..n {
            for gx in 0..n {
                let node = origin + Vec2::new(gx as f64 * step_m, gy as f64 * step_m);
                let (mut a, mut p) = (0.0f32, 0.0f32);
                for sy in 0..q {
                    for sx in 0..q {
                        let d = Vec2::new(
                            ((sx as f64 + 0.5) / q as f64 - 0.5) * m_per_px,
                            ((sy as f64 + 0.5) / q as f64 - 0.5) * m_per_px,
                        );
                        let at = to_picture(node + d);
                        let (sa, sp) = layers.sample(at.x, at.y);
                        a += sa;
                        p += sp;
                    }
                }
                cover.push((a * norm).clamp(0.0, 1.0));
                fill.push((p * norm).clamp(0.0, 255.0));
            }
        }
        Ok(Self {
            step_m,
            origin,
            nx: n,
            ny: n,
            cover,
            fill,
            reach_m: reach_m + m_per_px,
            sprite_m_per_px,
        })
    }

    /// Distance from the reference point enclosing everything drawn, metres.
    pub fn reach_m(&self) -> f64 {
        self.reach_m
    }

    /// Metres on the ground per pixel of the picture.
    pub fn sprite_m_per_px(&self) -> f64 {
        self.sprite_m_per_px
    }

    /// Prefiltered coverage and premultiplied level at a body-frame point.
    pub fn sample(&self, p: Vec2) -> (f32, f32) {
        let gx = (p.x - self.origin.x) / self.step_m;
        let gy = (p.y - self.origin.y) / self.step_m;
        if !(gx >= 0.0 && gy >= 0.0) {
            return (0.0, 0.0);
        }
        let (x0, y0) = (gx.floor() as usize, gy.floor() as usize);
        if x0 + 1 >= self.nx || y0 + 1 >= self.ny {
            return (0.0, 0.0);
        }
        let (tx, ty) = ((gx - x0 as f64) as f32, (gy - y0 as f64) as f32);
        let i = y0 * self.nx + x0;
        let lerp = |v: &[f32]| {
            let top = v[i] + tx * (v[i + 1] - v[i]);
            let bottom = v[i + self.nx] + tx * (v[i + self.nx + 1] - v[i + self.nx]);
            top + ty * (bottom - top)
        };
        (lerp(&self.cover), lerp(&self.fill))
    }

    /// Composites the sprite onto a radiance buffer (sixteenths of a grey
    /// level, the camera's size) over the pixels of `b`, seen from `camera_pose`.
    pub fn draw(
        &self,
        camera: &CameraModel,
        camera_pose: &Pose2,
        walker: &Pose2,
        b: PixelBox,
        radiance: &mut [u16],
    ) {
        let w = camera.width_px as usize;
        let to_body = walker.inverse().compose(camera_pose);
        for v in b.v0..=b.v1 {
            for u in b.u0..=b.u1 {
                let local = camera.pixel_to_local(Vec2::new(u as f64, v as f64));
                let (a, p) = self.sample(to_body.transform_point(local));
                if a > 0.0 {
                    let idx = v * w + u;
                    let old = f32::from(radiance[idx]);
                    radiance[idx] = ((1.0 - a) * old + 16.0 * p).round().clamp(0.0, 4080.0) as u16;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w x h` picture: an opaque ellipse of level `level` (semi-axes
    /// `ra` along the columns, `rb` along the rows), centre `(cx, cy)`,
    /// anti-aliased by 4 x 4 supersampling; transparent elsewhere.
    pub(crate) fn ellipse_sprite(w: usize, h: usize, c: (f64, f64), r: (f64, f64), level: f32) -> Picture {
        let mut alpha = vec![0.0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let mut inside = 0;
                for s in 0..16 {
                    let x = i as f64 + (f64::from(s % 4) + 0.5) / 4.0 - 0.5;
                    let y = j as f64 + (f64::from(s / 4) + 0.5) / 4.0 - 0.5;
                    if ((x - c.0) / r.0).powi(2) + ((y - c.1) / r.1).powi(2) <= 1.0 {
                        inside += 1;
                    }
                }
                alpha[j * w + i] = inside as f32 / 16.0;
            }
        }
        Picture {
            width: w,
            height: h,
            grey: vec![level; w * h],
            alpha: Some(alpha),
        }
    }

    fn params(length_mm: f64, body_px: f64, heading_deg: f64) -> BodyParams {
        BodyParams {
            sprite: "test.png".into(),
            sprite_length_mm: length_mm,
            sprite_body_px: body_px,
            sprite_heading_deg: heading_deg,
            ..BodyParams::default()
        }
    }

    /// Draws `sprite` on a flat floor of 200 at `walker` and returns the
    /// centroid of the darkening and the darkened pixel count.
    fn drawn_centroid(sprite: &SpriteBody, walker: &Pose2) -> (Vec2, usize) {
        let camera = CameraModel::default();
        let floor = 200.0 * 16.0;
        let mut buf = vec![floor as u16; 512 * 512];
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let centre = camera.ground_to_pixel(&pose, walker.translation());
        let r = sprite.reach_m() / camera.m_per_px + 1.0;
        let b = PixelBox {
            u0: (centre.x - r).floor() as usize,
            v0: (centre.y - r).floor() as usize,
            u1: (centre.x + r).ceil() as usize,
            v1: (centre.y + r).ceil() as usize,
        };
        sprite.draw(&camera, &pose, walker, b, &mut buf);
        let (mut sum, mut weight, mut count) = (Vec2::ZERO, 0.0, 0);
        for (k, &value) in buf.iter().enumerate() {
            let d = floor - f64::from(value);
            if d > 0.0 {
                sum += Vec2::new((k % 512) as f64, (k / 512) as f64) * d;
                weight += d;
                if d > 0.5 * floor {
                    count += 1;
                }
            }
        }
        (sum * (1.0 / weight), count)
    }

    #[test]
    fn the_centroid_lands_on_the_truth() {
        // An off-centre ellipse in a large picture, head to the right: 10 mm
        // long (~16 camera pixels), at many sub-pixel positions and headings.
        let picture = ellipse_sprite(120, 80, (47.3, 41.6), (30.0, 11.0), 20.0);
        let sprite = SpriteBody::new(&picture, &params(10.0, 60.0, 0.0), 0.000_634).unwrap();
        let camera = CameraModel::default();
        let mut worst = 0.0f64;
        for k in 0..24 {
            let walker = Pose2::new(
                0.001 * f64::from(k) * 0.37 - 0.004,
                0.002 - 0.000_19 * f64::from(k),
                0.41 * f64::from(k),
            );
            let (centroid, _) = drawn_centroid(&sprite, &walker);
            let truth = camera.ground_to_pixel(&Pose2::IDENTITY, walker.translation());
            worst = worst.max(centroid.distance(truth));
        }
        assert!(worst < 0.05, "centroid {worst} px from the truth");
    }

    #[test]
    fn the_body_is_scaled_to_its_length_and_turned_to_its_heading() {
        // Body 60 px long in the picture, 10 mm on the ground: 15.8 camera pixels.
        let picture = ellipse_sprite(80, 80, (40.0, 40.0), (30.0, 8.0), 0.0);
        let sprite = SpriteBody::new(&picture, &params(10.0, 60.0, 0.0), 0.000_634).unwrap();
        assert!((sprite.sprite_m_per_px() - 0.01 / 60.0).abs() < 1e-12);
        let camera = CameraModel::default();
        let mut buf = vec![3200u16; 512 * 512];
        let walker = Pose2::new(0.0, 0.0, 0.0);
        let b = PixelBox {
            u0: 230,
            v0: 230,
            u1: 281,
            v1: 281,
        };
        sprite.draw(&camera, &Pose2::IDENTITY, &walker, b, &mut buf);
        let dark_cols = (0..512)
            .filter(|&u| (250..262).any(|v| buf[v * 512 + u] < 1600))
            .count();
        assert!((15..=17).contains(&dark_cols), "{dark_cols} px long");
        // Heading 90 degrees on the ground: the body runs along the rows.
        let mut buf = vec![3200u16; 512 * 512];
        sprite.draw(
            &camera,
            &Pose2::IDENTITY,
            &Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
            b,
            &mut buf,
        );
        let dark_rows = (0..512)
            .filter(|&v| (250..262).any(|u| buf[v * 512 + u] < 1600))
            .count();
        assert!((15..=17).contains(&dark_rows), "{dark_rows} px long");
        // A picture whose head points up, drawn at heading 0, runs along the columns.
        let upright = ellipse_sprite(80, 80, (40.0, 40.0), (8.0, 30.0), 0.0);
        let sprite = SpriteBody::new(&upright, &params(10.0, 0.0, 90.0), 0.000_634).unwrap();
        let mut buf = vec![3200u16; 512 * 512];
        sprite.draw(&camera, &Pose2::IDENTITY, &walker, b, &mut buf);
        let dark_cols = (0..512)
            .filter(|&u| (250..262).any(|v| buf[v * 512 + u] < 1600))
            .count();
        assert!(
            (15..=17).contains(&dark_cols),
            "{dark_cols} px long (extent from alpha)"
        );
    }

    #[test]
    fn without_alpha_it_multiplies_and_inverted_it_lightens() {
        // A grey picture: white (transparent) with a black square in the middle.
        let mut grey = vec![255.0f32; 40 * 40];
        for j in 10..30 {
            for i in 10..30 {
                grey[j * 40 + i] = 0.0;
            }
        }
        let picture = Picture {
            width: 40,
            height: 40,
            grey,
            alpha: None,
        };
        let p = params(5.0, 20.0, 0.0);
        let sprite = SpriteBody::new(&picture, &p, 0.000_634).unwrap();
        let camera = CameraModel::default();
        let b = PixelBox {
            u0: 240,
            v0: 240,
            u1: 271,
            v1: 271,
        };
        let centre = 255 * 512 + 255;
        let mut buf = vec![1600u16; 512 * 512];
        sprite.draw(&camera, &Pose2::IDENTITY, &Pose2::IDENTITY, b, &mut buf);
        assert_eq!(buf[centre], 0, "black multiplies to black");
        assert_eq!(buf[240 * 512 + 240], 1600, "white leaves the floor");
        let inverted = BodyParams {
            sprite_invert: true,
            ..p
        };
        let sprite = SpriteBody::new(&picture, &inverted, 0.000_634).unwrap();
        let mut buf = vec![1600u16; 512 * 512];
        sprite.draw(&camera, &Pose2::IDENTITY, &Pose2::IDENTITY, b, &mut buf);
        assert_eq!(buf[centre], 4080, "inverted, black lightens to white");
        assert_eq!(buf[240 * 512 + 240], 1600);
    }

    #[test]
    fn a_given_centre_is_the_reference_point() {
        // The ellipse's centre is at (47.3, 41.6); name (57.3, 41.6) the centre
        // instead: the drawn centroid sits 10 sprite px behind the walker.
        let picture = ellipse_sprite(120, 80, (47.3, 41.6), (30.0, 11.0), 20.0);
        let p = BodyParams {
            sprite_centre_px: vec![57.3, 41.6],
            ..params(10.0, 60.0, 0.0)
        };
        let sprite = SpriteBody::new(&picture, &p, 0.000_634).unwrap();
        let camera = CameraModel::default();
        let walker = Pose2::new(0.001, 0.0005, 0.0);
        let (centroid, _) = drawn_centroid(&sprite, &walker);
        let truth = camera.ground_to_pixel(&Pose2::IDENTITY, walker.translation());
        let behind_px = 10.0 * sprite.sprite_m_per_px() / camera.m_per_px;
        assert!(
            (centroid.x - (truth.x - behind_px)).abs() < 0.05,
            "{centroid:?} {truth:?}"
        );
        assert!((centroid.y - truth.y).abs() < 0.05);
        let outside = BodyParams {
            sprite_centre_px: vec![500.0, 1.0],
            ..p.clone()
        };
        assert!(SpriteBody::new(&picture, &outside, 0.000_634).is_err());
        let short = BodyParams {
            sprite_centre_px: vec![5.0],
            ..p
        };
        assert!(SpriteBody::new(&picture, &short, 0.000_634).is_err());
    }

    #[test]
    fn an_empty_sprite_and_bad_keys_are_refused() {
        let empty = Picture {
            width: 4,
            height: 4,
            grey: vec![0.0; 16],
            alpha: Some(vec![0.0; 16]),
        };
        let field = |e: SimError| match e {
            SimError::InvalidParameter { field, .. } => field,
            other => panic!("{other:?}"),
        };
        let p = params(10.0, 0.0, 0.0);
        assert_eq!(
            field(SpriteBody::new(&empty, &p, 0.000_634).unwrap_err()),
            "body.sprite"
        );
        // A sprite far smaller than a camera pixel still draws (faintly), without panicking.
        let speck = SpriteBody::new(
            &ellipse_sprite(20, 20, (10.0, 10.0), (6.0, 3.0), 0.0),
            &params(0.001, 1.0e6, 0.0),
            0.000_634,
        )
        .unwrap();
        assert!(speck.sample(Vec2::ZERO).0.is_finite());
        let picture = ellipse_sprite(20, 20, (10.0, 10.0), (6.0, 3.0), 0.0);
        for (bad, key) in [
            (params(0.0, 0.0, 0.0), "body.sprite_length_mm"),
            (params(1.0e6, 0.0, 0.0), "body.sprite_length_mm"),
            (params(10.0, -1.0, 0.0), "body.sprite_body_px"),
            (params(10.0, 0.0, f64::NAN), "body.sprite_heading_deg"),
        ] {
            assert_eq!(
                field(SpriteBody::new(&picture, &bad, 0.000_634).unwrap_err()),
                key
            );
        }
    }
}
