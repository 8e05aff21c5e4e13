//! Errors of the geometry crate.

use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometryError {
    /// A fit was given fewer point pairs than it needs.
    #[error("a similarity fit needs at least {needed} point pairs, got {got}")]
    TooFewPoints { needed: usize, got: usize },
    /// The source and destination point lists differ in length.
    #[error("point lists differ in length: {source_len} source points, {destination_len} destination points")]
    LengthMismatch {
        source_len: usize,
        destination_len: usize,
    },
    /// All source points coincide (or nearly), so rotation and scale are undefined.
    #[error("the source points are degenerate (spread {spread:.3e}); rotation and scale are undefined")]
    Degenerate { spread: f64 },
    /// A point or weight was NaN or infinite.
    #[error("point pair {index} is not finite")]
    NotFinite { index: usize },
    /// A camera model parameter is out of range.
    #[error("camera model: {field} = {value} is invalid: {reason}")]
    InvalidCamera {
        field: &'static str,
        value: f64,
        reason: &'static str,
    },
}
