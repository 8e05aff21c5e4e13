//! Tests of the threshold detector: hand-made images, and Otsu and the
//! centroid against naive references.

use super::*;
use crate::testing::Image;
use proptest::prelude::*;
use std::f64::consts::PI;

fn detect(image: &Image, roi: &Roi, expected: Option<Vec2>) -> Option<Detection> {
    ThresholdDetector::default().detect(&image.view(), roi, expected, None)
}

/// An ant-sized ellipse (16 x 5 px) at `centre` on a flat floor.
fn ant(centre: Vec2, angle_rad: f64) -> Image {
    let mut image = Image::flat(64, 64, 140);
    image.ellipse(centre, 8.0, 2.5, angle_rad, 28.0);
    image
}

/// Difference of two axis orientations, modulo pi, in [0, pi/2].
fn axis_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(PI);
    d.min(PI - d)
}

#[test]
fn an_ellipse_is_found_to_a_twentieth_of_a_pixel() {
    for (k, (dx, dy)) in [(0.0, 0.0), (0.25, 0.1), (0.5, 0.5), (0.73, 0.31), (0.9, 0.6)]
        .into_iter()
        .enumerate()
    {
        let centre = Vec2::new(32.0 + dx, 30.0 + dy);
        let angle = 0.4 + 0.7 * k as f64;
        let image = ant(centre, angle);
        let d = detect(&image, &image.view().full_roi(), None).expect("found");
        assert!(
            d.position_px.distance(centre) < 0.05,
            "{centre:?}: {:?}",
            d.position_px
        );
        assert!((d.area_px - PI * 8.0 * 2.5).abs() < 1.5, "area {}", d.area_px);
        assert!((d.length_px - 16.0).abs() < 0.5, "length {}", d.length_px);
        assert!(
            axis_difference(d.orientation_rad, angle) < 0.02,
            "{} vs {angle}",
            d.orientation_rad
        );
        assert_eq!(d.confidence, 1.0);
    }
}

#[test]
fn with_sensor_noise_the_error_stays_under_a_tenth_of_a_pixel() {
    for seed in 0..20 {
        let centre = Vec2::new(31.3, 32.6);
        let mut image = ant(centre, 1.0);
        image.noise(2.0, seed);
        let d = detect(&image, &image.view().full_roi(), None).expect("found");
        assert!(
            d.position_px.distance(centre) < 0.1,
            "seed {seed}: {:?}",
            d.position_px
        );
    }
}

#[test]
fn thin_legs_count_in_the_centroid() {
    // A body with three one-pixel legs on one side only: the silhouette's
    // centroid is pulled towards them, and so must the estimate be.
    let mut image = ant(Vec2::new(32.0, 32.0), 0.0);
    for x in [28.0, 32.5, 37.0] {
        image.segment(Vec2::new(x, 32.0), Vec2::new(x + 2.0, 39.0), 0.35, 28.0);
    }
    let truth = image.darkness_centroid(140.0);
    assert!(truth.y > 32.3, "the legs move the centroid: {truth:?}");
    let d = detect(&image, &image.view().full_roi(), None).expect("found");
    assert!(
        d.position_px.distance(truth) < 0.05,
        "{:?} vs {truth:?}",
        d.position_px
    );
}

#[test]
fn the_blob_nearest_the_expectation_wins() {
    let mut image = ant(Vec2::new(18.0, 20.0), 0.0);
    image.ellipse(Vec2::new(44.0, 42.0), 5.0, 3.0, 1.0, 60.0);
    let view = image.view();
    let near_second = detect(&image, &view.full_roi(), Some(Vec2::new(40.0, 40.0))).expect("found");
    assert!(near_second.position_px.distance(Vec2::new(44.0, 42.0)) < 0.1);
    let near_first = detect(&image, &view.full_roi(), Some(Vec2::new(10.0, 10.0))).expect("found");
    assert!(near_first.position_px.distance(Vec2::new(18.0, 20.0)) < 0.1);
    // With no expectation, the heavier (bigger and darker) one.
    let heaviest = detect(&image, &view.full_roi(), None).expect("found");
    assert!(heaviest.position_px.distance(Vec2::new(18.0, 20.0)) < 0.1);
}

#[test]
fn many_pale_stones_do_not_hide_the_walker() {
    // Stones at 100 on a floor at 135 cover a tenth of a large ROI:
    // Otsu splits stones from floor, its dark class (stones and walker)
    // is less than 40 levels darker than the bright one, yet the ROI
    // holds a clearly dark walker.
    let mut image = Image::flat(96, 96, 135);
    for k in 0..30 {
        let (x, y) = (5.0 + (k * 37 % 86) as f64, 5.0 + (k * 53 % 86) as f64);
        if (x - 48.0).abs() > 14.0 || (y - 48.0).abs() > 8.0 {
            image.ellipse(Vec2::new(x, y), 3.5, 3.0, 0.0, 100.0);
        }
    }
    let centre = Vec2::new(48.3, 47.8);
    image.ellipse(centre, 8.0, 2.5, 0.2, 28.0).noise(2.0, 3);
    let d = detect(&image, &image.view().full_roi(), None).expect("found");
    assert!(d.position_px.distance(centre) < 0.1, "{:?}", d.position_px);
}

#[test]
fn a_walker_on_a_seam_is_still_found() {
    // An isopod-sized blob (19 x 9 px) lying across a 2 px dark seam that
    // runs right through the ROI.
    let mut image = Image::flat(96, 96, 140);
    image.segment(Vec2::new(0.0, 50.0), Vec2::new(95.0, 50.0), 1.0, 70.0);
    let centre = Vec2::new(47.3, 48.6);
    image.ellipse(centre, 9.5, 4.5, 0.4, 45.0);
    let roi = Roi {
        u0: 0,
        v0: 0,
        u1: 96,
        v1: 96,
    };
    let d = detect(&image, &roi, Some(Vec2::new(48.0, 48.0))).expect("the walker, not the seam");
    // The seam under the body pulls the centroid a little towards it.
    assert!(d.position_px.distance(centre) < 1.5, "{:?}", d.position_px);
    let mut seam_only = Image::flat(96, 96, 140);
    seam_only.segment(Vec2::new(0.0, 50.0), Vec2::new(95.0, 50.0), 1.0, 70.0);
    assert!(detect(&seam_only, &roi, Some(Vec2::new(48.0, 48.0))).is_none());
}

#[test]
fn a_roi_reaching_past_the_border_is_clipped() {
    let centre = Vec2::new(9.3, 4.6);
    let mut image = ant(centre, 0.1);
    let roi = Roi::around(centre, 31.5, 64, 64).expect("inside");
    assert_eq!((roi.u0, roi.v0), (0, 0));
    let d = detect(&image, &roi, Some(centre)).expect("found");
    assert!(d.position_px.distance(centre) < 0.05, "{:?}", d.position_px);
    let beyond = Roi {
        u0: 0,
        v0: 0,
        u1: 1000,
        v1: 1000,
    };
    let d = detect(&image, &beyond, Some(centre)).expect("found");
    assert!(d.position_px.distance(centre) < 0.05);
    // A walker cut by the image border: its visible part, not a panic.
    image.ellipse(Vec2::new(62.0, 40.0), 8.0, 2.5, 0.0, 28.0);
    let cut = detect(&image, &beyond, Some(Vec2::new(62.0, 40.0))).expect("found");
    assert!(
        cut.position_px.x < 62.0 && cut.position_px.x > 57.0,
        "{:?}",
        cut.position_px
    );
}

#[test]
fn empty_outside_or_malformed_inputs_give_none() {
    let image = ant(Vec2::new(32.0, 32.0), 0.0);
    let view = image.view();
    let empty = Roi {
        u0: 10,
        v0: 10,
        u1: 10,
        v1: 30,
    };
    assert!(detect(&image, &empty, None).is_none());
    let outside = Roi {
        u0: 100,
        v0: 0,
        u1: 164,
        v1: 64,
    };
    assert!(detect(&image, &outside, None).is_none());
    let malformed = GrayView {
        width: 64,
        height: 64,
        pixels: &image.pixels[..100],
    };
    assert!(ThresholdDetector::default()
        .detect(&malformed, &view.full_roi(), None, None)
        .is_none());
    // Non-finite hints are ignored, not trusted.
    let d = ThresholdDetector::default().detect(
        &view,
        &view.full_roi(),
        Some(Vec2::new(f64::NAN, 0.0)),
        Some(f64::INFINITY),
    );
    assert!(d.is_some());
}

#[test]
fn a_bare_noisy_floor_gives_nothing() {
    let mut detector = ThresholdDetector::default();
    for seed in 0..50 {
        let mut image = Image::flat(64, 64, 140);
        // A 20 % vignetting-like ramp and the sensor noise.
        for (k, p) in image.pixels.iter_mut().enumerate() {
            *p = (140.0 - 28.0 * (k % 64) as f64 / 63.0) as u8;
        }
        image.noise(2.0, seed);
        let view = image.view();
        assert_eq!(
            detector.detect(&view, &view.full_roi(), None, None),
            None,
            "seed {seed}"
        );
    }
}

#[test]
fn a_pale_blob_is_refused_and_a_faint_one_scores_low() {
    let mut pale = Image::flat(64, 64, 140);
    pale.ellipse(Vec2::new(32.0, 32.0), 8.0, 2.5, 0.0, 110.0);
    assert!(detect(&pale, &pale.view().full_roi(), None).is_none());
    let mut faint = Image::flat(64, 64, 140);
    faint.ellipse(Vec2::new(32.0, 32.0), 8.0, 2.5, 0.0, 80.0);
    let d = detect(&faint, &faint.view().full_roi(), None).expect("found");
    assert!(
        (d.confidence - 0.5).abs() < 0.05,
        "contrast 60 of 40: {}",
        d.confidence
    );
}

#[test]
fn a_size_mismatch_lowers_the_confidence() {
    let image = ant(Vec2::new(32.0, 32.0), 0.0);
    let view = image.view();
    let mut detector = ThresholdDetector::default();
    let matched = detector
        .detect(&view, &view.full_roi(), None, Some(63.0))
        .expect("found");
    let doubled = detector
        .detect(&view, &view.full_roi(), None, Some(126.0))
        .expect("found");
    assert!(matched.confidence > 0.95);
    assert!(doubled.confidence < 0.15, "{}", doubled.confidence);
}

#[test]
fn area_limits_reject_blobs() {
    let image = ant(Vec2::new(32.0, 32.0), 0.0);
    let small = ThresholdParams {
        max_area_px: 40,
        ..ThresholdParams::default()
    };
    let view = image.view();
    assert!(ThresholdDetector::new(small)
        .unwrap()
        .detect(&view, &view.full_roi(), None, None)
        .is_none());
    let big = ThresholdParams {
        min_area_px: 100,
        ..ThresholdParams::default()
    };
    assert!(ThresholdDetector::new(big)
        .unwrap()
        .detect(&view, &view.full_roi(), None, None)
        .is_none());
}

#[test]
fn fixed_mode_uses_the_given_level() {
    let centre = Vec2::new(30.4, 33.2);
    let image = ant(centre, 2.0);
    let view = image.view();
    let fixed = |level| ThresholdParams {
        mode: ThresholdMode::Fixed { level },
        ..ThresholdParams::default()
    };
    let d = ThresholdDetector::new(fixed(84))
        .unwrap()
        .detect(&view, &view.full_roi(), None, None);
    assert!(d.expect("found").position_px.distance(centre) < 0.05);
    // Nothing is darker than 20.
    let none = ThresholdDetector::new(fixed(20))
        .unwrap()
        .detect(&view, &view.full_roi(), None, None);
    assert!(none.is_none());
}

#[test]
fn a_demanding_separation_refuses_the_split() {
    // The ant on a noisy floor: eta = 0.98.
    let mut image = ant(Vec2::new(32.0, 32.0), 0.0);
    image.noise(2.0, 7);
    let view = image.view();
    assert!(ThresholdDetector::default()
        .detect(&view, &view.full_roi(), None, None)
        .is_some());
    let strict = ThresholdParams {
        min_separation: 0.995,
        ..ThresholdParams::default()
    };
    let d = ThresholdDetector::new(strict)
        .unwrap()
        .detect(&view, &view.full_roi(), None, None);
    assert!(d.is_none());
}

#[test]
fn otsu_splits_two_modes() {
    let mut hist = [0u32; 256];
    hist[30] = 100;
    hist[140] = 900;
    let (level, bright, eta) = otsu(&hist).expect("two levels");
    assert!((31..=140).contains(&level));
    assert_eq!(bright, 140.0);
    assert!((eta - 1.0).abs() < 1e-12);
    let mut single = [0u32; 256];
    single[77] = 5;
    assert!(otsu(&single).is_none());
    assert!(otsu(&[0; 256]).is_none());
}

#[test]
fn parameters_are_checked_by_name() {
    let bad = |p: ThresholdParams| match p.validate() {
        Err(VisionError::InvalidParameter { parameter, .. }) => parameter,
        other => panic!("{other:?}"),
    };
    let d = ThresholdParams::default();
    assert!(d.validate().is_ok());
    assert_eq!(
        bad(ThresholdParams {
            mode: ThresholdMode::Fixed { level: 0 },
            ..d
        }),
        "mode.level"
    );
    assert_eq!(bad(ThresholdParams { min_area_px: 0, ..d }), "min_area_px");
    assert_eq!(bad(ThresholdParams { max_area_px: 10, ..d }), "max_area_px");
    assert_eq!(
        bad(ThresholdParams {
            min_contrast_level: f64::NAN,
            ..d
        }),
        "min_contrast_level"
    );
    assert_eq!(
        bad(ThresholdParams {
            min_separation: 1.5,
            ..d
        }),
        "min_separation"
    );
    assert_eq!(bad(ThresholdParams { reach_px: 17, ..d }), "reach_px");
    assert_eq!(bad(ThresholdParams { ring_px: 0, ..d }), "ring_px");
    assert_eq!(
        bad(ThresholdParams {
            grow_fraction: 0.6,
            ..d
        }),
        "grow_fraction"
    );
    assert!(ThresholdDetector::new(ThresholdParams { ring_px: 0, ..d }).is_err());
}

#[test]
fn parameters_read_from_toml() {
    let p: ThresholdParams =
        toml::from_str("mode = { kind = \"fixed\", level = 80 }\nmin_area_px = 20").unwrap();
    assert_eq!(p.mode, ThresholdMode::Fixed { level: 80 });
    assert_eq!(p.min_area_px, 20);
    assert_eq!(p.max_area_px, ThresholdParams::default().max_area_px);
    let round: ThresholdParams =
        toml::from_str(&toml::to_string(&ThresholdParams::default()).unwrap()).unwrap();
    assert_eq!(round, ThresholdParams::default());
    assert!(toml::from_str::<ThresholdParams>("min_aera_px = 20").is_err());
    assert_eq!(ThresholdDetector::default().name(), "threshold");
}

/// Otsu's criterion at level `t` (dark `< t`), straight from its definition.
fn between_class(hist: &[u32; 256], t: usize) -> f64 {
    let (dark, bright) = hist.split_at(t);
    let stats = |part: &[u32], offset: usize| {
        let n: f64 = part.iter().map(|&c| f64::from(c)).sum();
        let s: f64 = part
            .iter()
            .enumerate()
            .map(|(i, &c)| (i + offset) as f64 * f64::from(c))
            .sum();
        (n, if n > 0.0 { s / n } else { 0.0 })
    };
    let ((n0, m0), (n1, m1)) = (stats(dark, 0), stats(bright, t));
    n0 * n1 * (m1 - m0).powi(2)
}

proptest! {
    #[test]
    fn otsu_matches_a_brute_force_search(counts in proptest::collection::vec((0usize..256, 1u32..50), 2..20)) {
        let mut hist = [0u32; 256];
        for (level, count) in counts {
            hist[level] += count;
        }
        let occupied = hist.iter().filter(|&&c| c > 0).count();
        prop_assume!(occupied >= 2);
        let (level, ..) = otsu(&hist).expect("two levels");
        let best = (1..256).map(|t| between_class(&hist, t)).fold(0.0, f64::max);
        let got = between_class(&hist, level as usize);
        prop_assert!((got - best).abs() <= 1e-9 * best, "{got} vs {best}");
    }

    #[test]
    fn a_disc_is_found_at_its_centre(
        x in 20.0f64..44.0,
        y in 20.0f64..44.0,
        radius in 2.5f64..7.0,
        floor in 100u8..220,
        depth in 60.0f64..100.0,
    ) {
        let centre = Vec2::new(x, y);
        let mut image = Image::flat(64, 64, floor);
        image.ellipse(centre, radius, radius, 0.0, f64::from(floor) - depth);
        let d = detect(&image, &image.view().full_roi(), None).expect("found");
        prop_assert!(d.position_px.distance(centre) < 0.05, "{:?} vs {:?}", d.position_px, centre);
    }
}
