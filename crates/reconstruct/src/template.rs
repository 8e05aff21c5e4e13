//! The walker's look, learned from the run: a template of its coverage in
//! its own body frame, averaged over the confident frames, against which
//! every refined frame is scored (issue 13, item 4).
//!
//! **Shape.** The refinement's coverage map (`refine`: each pixel's
//! coverage by the walker, 0 to 1, free of the floor's texture) sampled on
//! a `SIDE x SIDE` grid in the walker's body frame: centred on its refined
//! centre, rows along its long axis (the coverage's major axis), the grid
//! `SPAN_BODY_LENGTHS` body lengths wide, so a walker of any size in pixels
//! gives the same shape. Each cell is the mean of 3 x 3 bilinear samples.
//! The axis has no head: a shape and its half-turn are the same walker.
//!
//! **Template.** The mean of the confident frames' shapes (detected, not
//! doubtful), each turned end for end where that fits the template better;
//! made twice, the second time against the first mean, so that one frame's
//! head-to-tail choice does not decide.
//!
//! **Score.** The normalised cross-correlation of a frame's shape with the
//! template, the better of the two ends: 1 for the same look, about 0 for
//! floor or noise. A frame whose score is under `min_template_score` of
//! the confident frames' median is doubtful: whatever was measured there
//! does not look like the walker (a dark stone that moved in the
//! differences, a part of the walker merged with the floor, a second
//! animal). Cost: `O(SIDE²)` per frame.

use geometry::Vec2;

/// Cells on a side of a shape.
pub const SIDE: usize = 12;

/// Width of the grid, body lengths: the body and its legs, a margin of floor.
pub const SPAN_BODY_LENGTHS: f64 = 1.5;

/// A walker's coverage in its body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape(pub [f32; SIDE * SIDE]);

/// A coverage map: `side x side` values, the first at pixel `origin`.
pub struct CoverageMap<'a> {
    /// Coverage by pixel, row-major; `None` counts as 0.
    pub values: &'a [Option<f64>],
    /// Pixels on a side.
    pub side: usize,
    /// The level-0 pixel of the first value.
    pub origin: (usize, usize),
}

impl CoverageMap<'_> {
    fn at(&self, p: Vec2) -> f64 {
        let (x, y) = (p.x - self.origin.0 as f64, p.y - self.origin.1 as f64);
        if x < 0.0 || y < 0.0 || x > (self.side - 1) as f64 || y > (self.side - 1) as f64 {
            return 0.0;
        }
        let (i, j) = ((x as usize).min(self.side - 2), (y as usize).min(self.side - 2));
        let (fx, fy) = (x - i as f64, y - j as f64);
        let v = |i: usize, j: usize| self.values[j * self.side + i].unwrap_or(0.0);
        (1.0 - fy) * ((1.0 - fx) * v(i, j) + fx * v(i + 1, j))
            + fy * ((1.0 - fx) * v(i, j + 1) + fx * v(i + 1, j + 1))
    }
}

impl Shape {
    /// The shape of the walker at `centre_px` with its long axis at
    /// `axis_rad` (image axes), `length_px` long, from `map`.
    pub fn sample(map: &CoverageMap<'_>, centre_px: Vec2, axis_rad: f64, length_px: f64) -> Shape {
        let cell_px = SPAN_BODY_LENGTHS * length_px / SIDE as f64;
        let (sin, cos) = axis_rad.sin_cos();
        let mut cells = [0.0f32; SIDE * SIDE];
        let half = 0.5 * (SIDE as f64 - 1.0);
        for (k, cell) in cells.iter_mut().enumerate() {
            let (along, across) = ((k % SIDE) as f64 - half, (k / SIDE) as f64 - half);
            let mut sum = 0.0;
            for sub in 0..9 {
                let a = (along + ((sub % 3) as f64 - 1.0) / 3.0) * cell_px;
                let c = (across + ((sub / 3) as f64 - 1.0) / 3.0) * cell_px;
                sum += map.at(Vec2::new(
                    centre_px.x + a * cos - c * sin,
                    centre_px.y + a * sin + c * cos,
                ));
            }
            *cell = (sum / 9.0) as f32;
        }
        Shape(cells)
    }

    /// The same walker turned end for end.
    fn half_turn(&self) -> Shape {
        let mut cells = self.0;
        cells.reverse();
        Shape(cells)
    }

    /// Normalised cross-correlation with `other`, -1 to 1 (0 where either
    /// is uniform).
    fn correlation(&self, other: &Shape) -> f64 {
        let n = (SIDE * SIDE) as f64;
        let mean = |s: &Shape| s.0.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
        let (ma, mb) = (mean(self), mean(other));
        let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
        for (&a, &b) in self.0.iter().zip(&other.0) {
            let (a, b) = (f64::from(a) - ma, f64::from(b) - mb);
            ab += a * b;
            aa += a * a;
            bb += b * b;
        }
        if aa <= 0.0 || bb <= 0.0 {
            return 0.0;
        }
        ab / (aa * bb).sqrt()
    }

    /// How much this looks like `template`: the better end's correlation.
    pub fn score(&self, template: &Shape) -> f64 {
        self.correlation(template)
            .max(self.half_turn().correlation(template))
    }
}

/// The mean of `shapes`, each turned to its better end (module doc); `None`
/// for no shapes.
pub fn learn(shapes: &[Shape]) -> Option<Shape> {
    let first = *shapes.first()?;
    let mean_against = |reference: &Shape| {
        let mut sum = [0.0f64; SIDE * SIDE];
        for shape in shapes {
            let turned = shape.half_turn();
            let best = if turned.correlation(reference) > shape.correlation(reference) {
                turned
            } else {
                *shape
            };
            for (s, v) in sum.iter_mut().zip(&best.0) {
                *s += f64::from(*v);
            }
        }
        Shape(sum.map(|s| (s / shapes.len() as f64) as f32))
    };
    Some(mean_against(&mean_against(&first)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coverage map of `side` pixels with a walker drawn by `covered`.
    fn map_of(side: usize, covered: impl Fn(f64, f64) -> bool) -> Vec<Option<f64>> {
        (0..side * side)
            .map(|k| covered((k % side) as f64, (k / side) as f64).then_some(1.0))
            .collect()
    }

    /// A body (an ellipse 20 x 8 px) with a head (a disc at its +axis end),
    /// centred at (c, c), its axis at `axis`.
    fn walker(u: f64, v: f64, c: f64, axis: f64) -> bool {
        let (du, dv) = (u - c, v - c);
        let (sin, cos) = axis.sin_cos();
        let (a, b) = (du * cos + dv * sin, -du * sin + dv * cos);
        (a / 10.0).powi(2) + (b / 4.0).powi(2) <= 1.0 || (a - 11.0).powi(2) + b * b <= 9.0
    }

    #[test]
    fn the_same_walker_turned_and_moved_scores_near_one_and_floor_near_zero() {
        let side = 49;
        let reference = map_of(side, |u, v| walker(u, v, 24.0, 0.0));
        let map = CoverageMap {
            values: &reference,
            side,
            origin: (100, 200),
        };
        let template = Shape::sample(&map, Vec2::new(124.0, 224.0), 0.0, 22.0);
        // The same walker turned by 2 rad and moved, sampled along its own
        // axis, and its axis given the other way round.
        let turned = map_of(side, |u, v| walker(u, v, 22.5, 2.0));
        let map = CoverageMap {
            values: &turned,
            side,
            origin: (100, 200),
        };
        for axis in [2.0, 2.0 - std::f64::consts::PI] {
            let shape = Shape::sample(&map, Vec2::new(122.5, 222.5), axis, 22.0);
            assert!(shape.score(&template) > 0.9, "{}", shape.score(&template));
        }
        // A blob of the wrong shape (a disc), and noise-like speckle.
        let disc = map_of(side, |u, v| (u - 24.0).hypot(v - 24.0) <= 7.0);
        let map = CoverageMap {
            values: &disc,
            side,
            origin: (100, 200),
        };
        let shape = Shape::sample(&map, Vec2::new(124.0, 224.0), 0.0, 22.0);
        assert!(shape.score(&template) < 0.75, "{}", shape.score(&template));
        let speckle = map_of(side, |u, v| ((u * 7.0 + v * 13.0) as usize).is_multiple_of(5));
        let map = CoverageMap {
            values: &speckle,
            side,
            origin: (100, 200),
        };
        let shape = Shape::sample(&map, Vec2::new(124.0, 224.0), 0.0, 22.0);
        assert!(shape.score(&template).abs() < 0.3, "{}", shape.score(&template));
    }

    #[test]
    fn the_template_of_walkers_seen_either_way_round_keeps_the_head() {
        let side = 49;
        let shapes: Vec<Shape> = (0..10)
            .map(|k| {
                let axis = 0.3 * k as f64;
                let values = map_of(side, |u, v| walker(u, v, 24.0, axis));
                let map = CoverageMap {
                    values: &values,
                    side,
                    origin: (0, 0),
                };
                // Every other one given the axis the other way round.
                let given = if k % 2 == 0 {
                    axis
                } else {
                    axis + std::f64::consts::PI
                };
                Shape::sample(&map, Vec2::new(24.0, 24.0), given, 22.0)
            })
            .collect();
        let template = learn(&shapes).unwrap();
        // Averaging unturned ends would give a symmetric blur; the head is kept.
        assert!(template.correlation(&template.half_turn()) < 0.95);
        for shape in &shapes {
            assert!(shape.score(&template) > 0.9, "{}", shape.score(&template));
        }
        assert!(learn(&[]).is_none());
    }
}
