//! Errors of the geometry crate.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    /// A fit was given fewer usable point pairs (pairs with a positive weight)
    /// than it needs.
    #[error("a similarity fit needs at least {needed} point pairs with positive weight, got {got}")]
    TooFewPoints { needed: usize, got: usize },
    /// The source and destination point lists differ in length.
    #[error(
        "point lists differ in length: {source_len} source points, {destination_len} destination points"
    )]
    LengthMismatch {
        source_len: usize,
        destination_len: usize,
    },
    /// The weight list of a weighted fit differs in length from the point lists.
    #[error("{weights_len} weights given for {points_len} point pairs")]
    WeightCountMismatch { weights_len: usize, points_len: usize },
    /// All source points coincide (or nearly), so rotation and scale are undefined.
    #[error("the source points are degenerate (spread {spread:.3e}); rotation and scale are undefined")]
    Degenerate { spread: f64 },
    /// A point was NaN or infinite.
    #[error("point pair {index} is not finite")]
    NotFinite { index: usize },
    /// A weight was negative, NaN or infinite.
    #[error("weight {index} is {weight}; weights must be finite and non-negative")]
    InvalidWeight { index: usize, weight: f64 },
    /// The points are finite but so large that the fit's sums overflowed `f64`.
    #[error("the similarity fit overflowed: coordinates too large (max norm {max_norm:.3e})")]
    Overflow { max_norm: f64 },
    /// A camera model parameter is out of range.
    #[error("camera model: {field} = {value} is invalid: {reason}")]
    InvalidCamera {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
}
