//! Angle arithmetic on the circle.

use std::f64::consts::{PI, TAU};

/// Wraps an angle in radians into `(-pi, pi]`.
///
/// Exact for inputs already in range; for others the error is that of one
/// floating-point remainder. Non-finite input is returned unchanged (NaN stays
/// NaN) so that a bad value is visible downstream rather than hidden.
pub fn wrap_angle(angle_rad: f64) -> f64 {
    if !angle_rad.is_finite() {
        return angle_rad;
    }
    if angle_rad > -PI && angle_rad <= PI {
        return angle_rad;
    }
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_interval() {
        assert_eq!(wrap_angle(0.5), 0.5);
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(TAU + 0.25) - 0.25).abs() < 1e-12);
        assert!((wrap_angle(-TAU - 0.25) + 0.25).abs() < 1e-12);
    }

    #[test]
    fn nan_stays_nan() {
        assert!(wrap_angle(f64::NAN).is_nan());
    }
}
