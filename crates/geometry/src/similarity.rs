//! 2-D similarity transforms (rotation, uniform scale, translation) and their
//! least-squares fit from point pairs. (Being written: see issue 2.)

use crate::{GeometryError, Vec2};

/// `p -> scale * R(angle) p + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity2 {
    pub scale: f64,
    pub angle_rad: f64,
    pub tx: f64,
    pub ty: f64,
}

/// Least-squares similarity mapping `source[i]` onto `destination[i]`.
pub fn fit_similarity(source: &[Vec2], destination: &[Vec2]) -> Result<Similarity2, GeometryError> {
    let _ = (source, destination);
    Err(GeometryError::TooFewPoints { needed: 2, got: 0 })
}
