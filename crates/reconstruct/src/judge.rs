//! The last word on each detected frame, from the whole run: a walker that
//! would have jumped faster than walkers move, or whose measured size is not
//! the walker's, is flagged doubtful (never moved or filled in), so that a
//! person looks at it and no wrong position is reported `detected`.
//!
//! **Size.** The walker's area is measured in every frame by the step that
//! placed it (the refinement's coverage sum, the motion candidate's pixels
//! at half its peak, or the threshold detector's blob: three different
//! measures, each judged against its own kind). Its usual size is the
//! median of the same kind's areas over the `SIZE_WINDOW` detected frames
//! of that kind on each side, so that a walker whose apparent size drifts
//! over a long run (gain, focus, posture) is judged against its recent self.
//! A walker measured under `min_area_fraction` of that is seen only in part:
//! over a floor of its own grey, half hidden or half out of view, its
//! centroid is that of the visible part, up to half a body from its centre.
//! One over `max_area_ratio` times it has something else moving with it.
//! Cost: `O(n w)` for `n` frames and a window of `w`.
//!
//! **Fading.** A walker does not vanish into a floor of its own grey in one
//! frame: in the frames before a stretch seen only in part, and after it,
//! the visible part already pulls the centroid off the body while the size
//! is still within bounds. So the detected frames within `PART_MARGIN_S` of
//! a frame seen only in part, themselves measured under
//! `FADING_LENGTH_FRACTION` of the usual length or `FADING_AREA_FRACTION`
//! of the usual area, are doubtful too.
//!
//! **Faintly seen.** A frame placed by a motion candidate barely above the
//! differences' noise, or by a blob of the walker's polarity barely above
//! the contrast asked of it (`confidence` under `MIN_UNREFINED_CONFIDENCE`),
//! that the refinement could not confirm (no compact region of the
//! walker's polarity against the aligned floor around it) rests on a few
//! noisy pixels or a spot of floor: doubtful.

use geometry::Vec2;

use crate::template::{learn, Shape};

use crate::pipeline::{FrameResult, WalkerFlag};
use crate::reason::Reason;

/// How a frame's walker area was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SizeKind {
    Refined,
    Motion,
    Appearance,
}

/// A frame's walker areas: by the step that found it (motion or
/// appearance), and by the refinement where it ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sizes {
    pub found: (SizeKind, f64),
    pub refined_px: Option<f64>,
    /// The refined walker's length along its axis, pixels.
    pub refined_length_px: Option<f64>,
    /// The refined walker's body-frame shape (`template`).
    pub refined_shape: Option<Shape>,
}

impl Sizes {
    fn of(&self, kind: SizeKind) -> Option<f64> {
        match kind {
            SizeKind::Refined => self.refined_px,
            _ => (self.found.0 == kind).then_some(self.found.1),
        }
    }

    /// The measure a frame is judged by: the refinement's where it ran.
    fn judged(&self) -> (SizeKind, f64) {
        self.refined_px.map_or(self.found, |a| (SizeKind::Refined, a))
    }
}

/// Frames of the same kind on each side that give the usual size.
const SIZE_WINDOW: usize = 75;

/// Fewer frames of a kind than this, and no size is judged: too few to
/// know the walker's size.
const MIN_SIZES: usize = 15;

/// Flags detected frames whose walker is much smaller or larger than usual.
pub(crate) fn judge_size(
    results: &mut [FrameResult],
    sizes: &[Option<Sizes>],
    min_area_fraction: f64,
    max_area_ratio: f64,
    min_length_fraction: f64,
) {
    let detected: Vec<bool> = results
        .iter()
        .map(|r| r.judged.flag == WalkerFlag::Detected)
        .collect();
    let doubts = size_doubts(&detected, sizes, min_area_fraction, max_area_ratio)
        .into_iter()
        .chain(length_doubts(&detected, sizes, min_length_fraction));
    for (k, reason) in doubts {
        results[k].judged.flag = WalkerFlag::Doubtful;
        results[k].judged.reason.get_or_insert(reason);
    }
}

/// The median of `values[i - SIZE_WINDOW ..= i + SIZE_WINDOW]` (clipped
/// to the slice), with `window` as scratch.
fn windowed_median(values: &[f64], i: usize, window: &mut Vec<f64>) -> f64 {
    let (first, end) = (
        i.saturating_sub(SIZE_WINDOW),
        (i + SIZE_WINDOW + 1).min(values.len()),
    );
    window.clear();
    window.extend_from_slice(&values[first..end]);
    let mid = window.len() / 2;
    window.select_nth_unstable_by(mid, f64::total_cmp);
    window[mid]
}

/// The (detected, refined) frames whose walker is shorter than usual.
fn length_doubts(
    detected: &[bool],
    sizes: &[Option<Sizes>],
    min_length_fraction: f64,
) -> Vec<(usize, Reason)> {
    let (frames, lengths): (Vec<usize>, Vec<f64>) = sizes
        .iter()
        .enumerate()
        .filter(|(k, _)| detected[*k])
        .filter_map(|(k, s)| s.and_then(|s| s.refined_length_px).map(|l| (k, l)))
        .unzip();
    if frames.len() < MIN_SIZES {
        return Vec::new();
    }
    let mut window = Vec::with_capacity(2 * SIZE_WINDOW + 1);
    (0..frames.len())
        .filter(|&i| lengths[i] < min_length_fraction * windowed_median(&lengths, i, &mut window))
        .map(|i| (frames[i], Reason::ShorterThanUsual))
        .collect()
}

/// The frames (among the `detected`) whose size is not the walker's, and why.
fn size_doubts(
    detected: &[bool],
    sizes: &[Option<Sizes>],
    min_area_fraction: f64,
    max_area_ratio: f64,
) -> Vec<(usize, Reason)> {
    let mut doubts = Vec::new();
    let mut window = Vec::with_capacity(2 * SIZE_WINDOW + 1);
    for kind in [SizeKind::Refined, SizeKind::Motion, SizeKind::Appearance] {
        // Every detected frame's area of this kind makes the usual size...
        let of_kind: Vec<(usize, f64)> = sizes
            .iter()
            .enumerate()
            .filter(|(k, _)| detected[*k])
            .filter_map(|(k, s)| s.and_then(|s| s.of(kind)).map(|a| (k, a)))
            .collect();
        if of_kind.len() < MIN_SIZES {
            continue;
        }
        let areas: Vec<f64> = of_kind.iter().map(|(_, a)| *a).collect();
        for (i, &(k, area)) in of_kind.iter().enumerate() {
            // ...and the frames measured by it are judged against it.
            if sizes[k].map(|s| s.judged().0) != Some(kind) {
                continue;
            }
            let usual = windowed_median(&areas, i, &mut window);
            let reason = if area < min_area_fraction * usual {
                Some(Reason::SmallerThanUsual)
            } else if area > max_area_ratio * usual {
                Some(Reason::LargerThanWalker)
            } else {
                None
            };
            if let Some(reason) = reason {
                doubts.push((k, reason));
            }
        }
    }
    doubts
}

/// Fewer confident shapes than this, and no template is learned.
const MIN_TEMPLATE_SHAPES: usize = 30;

/// Flags the detected, refined frames whose shape scores under
/// `min_score` of the confident frames' median against the run's template
/// (`template`'s doc). Run after the other judgements, so that the
/// template is learned from the frames they left confident.
pub(crate) fn judge_template(results: &mut [FrameResult], sizes: &[Option<Sizes>], min_score: f64) {
    if min_score <= 0.0 {
        return;
    }
    let shape = |k: usize| sizes[k].and_then(|s| s.refined_shape);
    let confident: Vec<usize> = (0..results.len())
        .filter(|&k| results[k].judged.flag == WalkerFlag::Detected && shape(k).is_some())
        .collect();
    if confident.len() < MIN_TEMPLATE_SHAPES {
        return;
    }
    let shapes: Vec<Shape> = confident.iter().filter_map(|&k| shape(k)).collect();
    let Some(template) = learn(&shapes) else { return };
    let mut scores: Vec<f64> = shapes.iter().map(|s| s.score(&template)).collect();
    let mid = scores.len() / 2;
    scores.select_nth_unstable_by(mid, f64::total_cmp);
    let floor = min_score * scores[mid];
    for k in confident {
        if shape(k).is_some_and(|s| s.score(&template) < floor) {
            results[k].judged.flag = WalkerFlag::Doubtful;
            results[k].judged.reason = Some(Reason::UnlikeTemplate);
        }
    }
}

/// Seconds on each side of a frame seen only in part whose detections are
/// doubtful too (7 frames at 30 fps: before a walker of the floor's grey
/// fades, its detection lags behind it on the part still seen for a few
/// frames; 0.1 s left such frames 5 to 6 mm off reported `detected`).
const PART_MARGIN_S: f64 = 0.25;

/// Beside a stretch seen only in part, a walker measured under these
/// fractions of its usual length or area is fading with it.
const FADING_LENGTH_FRACTION: f64 = 0.9;
const FADING_AREA_FRACTION: f64 = 0.8;

/// Each detected frame's `measure` over the windowed median of the same
/// measure over the detected frames (`None` where it has none, or too few
/// frames do).
fn usual_ratios(
    detected: &[bool],
    sizes: &[Option<Sizes>],
    measure: impl Fn(&Sizes) -> Option<f64>,
) -> Vec<Option<f64>> {
    let (frames, values): (Vec<usize>, Vec<f64>) = sizes
        .iter()
        .enumerate()
        .filter(|(k, _)| detected[*k])
        .filter_map(|(k, s)| s.as_ref().and_then(&measure).map(|v| (k, v)))
        .unzip();
    let mut ratios = vec![None; sizes.len()];
    if frames.len() < MIN_SIZES {
        return ratios;
    }
    let mut window = Vec::with_capacity(2 * SIZE_WINDOW + 1);
    for (i, &k) in frames.iter().enumerate() {
        ratios[k] = Some(values[i] / windowed_median(&values, i, &mut window));
    }
    ratios
}

/// Confidence (a motion's strength over the noise, or a blob's contrast over
/// the least asked, 0 to 1) under which an unrefined detection is doubtful.
const MIN_UNREFINED_CONFIDENCE: f64 = 0.5;

/// Flags the detected frames beside a stretch seen only in part, and those
/// resting on a faint motion alone (the module's doc). Run after
/// [`judge_size`].
pub(crate) fn judge_fading(results: &mut [FrameResult], sizes: &[Option<Sizes>]) {
    let in_part = |r: &FrameResult| {
        matches!(
            r.judged.reason,
            Some(Reason::SmallerThanUsual | Reason::ShorterThanUsual)
        )
    };
    let part_times: Vec<f64> = results.iter().filter(|r| in_part(r)).map(|r| r.time_s).collect();
    let detected: Vec<bool> = results
        .iter()
        .map(|r| r.judged.flag == WalkerFlag::Detected)
        .collect();
    let lengths = usual_ratios(&detected, sizes, |s| s.refined_length_px);
    let areas = usual_ratios(&detected, sizes, |s| s.refined_px);
    let fading = |k: usize| {
        lengths[k].is_some_and(|q| q < FADING_LENGTH_FRACTION)
            || areas[k].is_some_and(|q| q < FADING_AREA_FRACTION)
    };
    for (k, r) in results.iter_mut().enumerate() {
        if r.judged.flag != WalkerFlag::Detected {
            continue;
        }
        // The frames seen in part just before and just after this one.
        let after = part_times.partition_point(|&t| t < r.time_s);
        let beside = part_times[after.saturating_sub(1)..(after + 1).min(part_times.len())]
            .iter()
            .any(|t| (t - r.time_s).abs() <= PART_MARGIN_S + 1e-9)
            && fading(k);
        let faint = sizes[k].is_some_and(|s| s.refined_px.is_none())
            && r.judged.confidence < MIN_UNREFINED_CONFIDENCE;
        let reason = if beside {
            Reason::BesideSeenInPart
        } else if faint {
            Reason::WeaklySeen
        } else {
            continue;
        };
        r.judged.flag = WalkerFlag::Doubtful;
        r.judged.reason = Some(reason);
    }
}

/// A stretch of detected frames shorter than this, with doubtful or missing
/// frames on both sides, is doubtful, seconds.
pub(crate) const BRIEF_S: f64 = 0.2;

/// Never fewer frames than this, whatever the frame rate.
const MIN_BRIEF_FRAMES: usize = 3;

/// **Brief.** Trust needs continuity: where the walker is doubtful or
/// missing on both sides of a stretch of detected frames shorter than
/// `BRIEF_S` (at `fps`), that stretch is a moment of the walker's looks
/// coming together in a floor that hides it, not a walker seen: doubtful.
/// (On a walker at the limit of contrast, such moments were 4 to 9 mm off.)
/// A correction or an absence beside a stretch, or the input's end, does not
/// count as doubtful. Cost: `O(n)`.
pub(crate) fn judge_brief(results: &mut [FrameResult], fps: f64) {
    let shortest = ((BRIEF_S * fps).round() as usize).max(MIN_BRIEF_FRAMES);
    let doubtful = |r: Option<&FrameResult>| {
        r.is_some_and(|r| matches!(r.judged.flag, WalkerFlag::Doubtful | WalkerFlag::Missing))
    };
    let mut start = 0;
    while start < results.len() {
        if results[start].judged.flag != WalkerFlag::Detected {
            start += 1;
            continue;
        }
        let end = start
            + results[start..]
                .iter()
                .take_while(|r| r.judged.flag == WalkerFlag::Detected)
                .count();
        let before = start.checked_sub(1).map(|k| &results[k]);
        if end - start < shortest && doubtful(before) && doubtful(results.get(end)) {
            for r in &mut results[start..end] {
                r.judged.flag = WalkerFlag::Doubtful;
                r.judged.reason = Some(Reason::BriefAmongDoubtful);
            }
        }
        start = end;
    }
}

/// Flags a detected walker that would have moved faster than is plausible
/// since the last trusted position.
pub(crate) fn judge_speed(results: &mut [FrameResult], max_speed_m_s: f64) {
    // Pixel noise and the time between frames: a tolerance of 2 mm.
    const TOLERANCE_M: f64 = 0.002;
    let mut last: Option<(f64, Vec2)> = None;
    for r in results.iter_mut() {
        let Some(p) = r.measured.walker_m else { continue };
        if let Some((t, q)) = last {
            let allowed = max_speed_m_s * (r.time_s - t) + TOLERANCE_M;
            if r.judged.flag == WalkerFlag::Detected && p.distance(q) > allowed {
                r.judged.flag = WalkerFlag::Doubtful;
                r.judged.reason = Some(Reason::TooFast);
                continue;
            }
        }
        if matches!(r.judged.flag, WalkerFlag::Detected | WalkerFlag::Corrected) {
            last = Some((r.time_s, p));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame_result::test_frame;

    /// Frame `k` of a 30 fps run, detected with `confidence`.
    fn detected_frame(k: usize, confidence: f64) -> FrameResult {
        let mut frame = test_frame(k, 30.0);
        frame.judged.confidence = confidence;
        frame
    }

    #[test]
    fn brief_stretches_between_doubtful_frames_are_doubtful() {
        // d: detected, x: doubtful, m: missing, c: corrected.
        let pattern = "ddxddxmdddddddxddc";
        let mut results: Vec<FrameResult> = pattern
            .chars()
            .enumerate()
            .map(|(k, c)| {
                let mut r = detected_frame(k, 1.0);
                r.judged.flag = match c {
                    'x' => WalkerFlag::Doubtful,
                    'm' => WalkerFlag::Missing,
                    'c' => WalkerFlag::Corrected,
                    _ => WalkerFlag::Detected,
                };
                r
            })
            .collect();
        judge_brief(&mut results, 30.0);
        let flags: String = results
            .iter()
            .map(|r| match (r.judged.flag, r.judged.reason) {
                (WalkerFlag::Doubtful, Some(Reason::BriefAmongDoubtful)) => 'b',
                (WalkerFlag::Doubtful, _) => 'x',
                (WalkerFlag::Missing, _) => 'm',
                (WalkerFlag::Corrected, _) => 'c',
                _ => 'd',
            })
            .collect();
        // The first two lead the input; the pair between x and x is brief;
        // seven in a row are not (6 frames at 30 fps is 0.2 s); the last
        // pair has a correction after it.
        assert_eq!(flags, "ddxbbxmdddddddxddc");
        // At 10 fps the shortest is three frames: nothing more changes.
        let mut slow: Vec<FrameResult> = results.clone();
        judge_brief(&mut slow, 10.0);
        assert_eq!(slow, results);
    }

    /// A shape: a bar along the axis (`along`) or across it, one cell of
    /// it brighter by `bump`.
    fn bar(along: bool, bump: usize) -> Option<Shape> {
        use crate::template::SIDE;
        let mut cells = [0.0f32; SIDE * SIDE];
        for (k, cell) in cells.iter_mut().enumerate() {
            let (i, j) = (k % SIDE, k / SIDE);
            let (a, c) = if along { (i, j) } else { (j, i) };
            if (2..10).contains(&a) && (5..7).contains(&c) {
                *cell = if k == bump { 0.7 } else { 1.0 };
            }
        }
        Some(Shape(cells))
    }

    #[test]
    fn a_refined_walker_that_does_not_look_like_the_runs_is_doubted() {
        let mut results: Vec<FrameResult> = (0..60).map(|k| detected_frame(k, 0.9)).collect();
        let mut sizes: Vec<Option<Sizes>> = (0..60)
            .map(|k| {
                refined(150.0).map(|s| Sizes {
                    refined_shape: bar(true, 60 + k % 8),
                    ..s
                })
            })
            .collect();
        sizes[33] = sizes[33].map(|s| Sizes {
            refined_shape: bar(false, 0),
            ..s
        });
        // Not refined: no shape, not judged by it.
        sizes[40] = sizes[40].map(|s| Sizes {
            refined_shape: None,
            ..s
        });
        judge_template(&mut results, &sizes, 0.75);
        let doubted: Vec<usize> = (0..60)
            .filter(|&k| results[k].judged.flag == WalkerFlag::Doubtful)
            .collect();
        assert_eq!(doubted, vec![33]);
        assert_eq!(results[33].judged.reason, Some(Reason::UnlikeTemplate));
        // Off, or too few confident frames to learn from: nothing judged.
        let mut again: Vec<FrameResult> = (0..60).map(|k| detected_frame(k, 0.9)).collect();
        judge_template(&mut again, &sizes, 0.0);
        judge_template(&mut again[..20], &sizes[..20], 0.75);
        assert!(again.iter().all(|r| r.judged.flag == WalkerFlag::Detected));
    }

    #[test]
    fn frames_beside_a_walker_seen_in_part_and_faint_unrefined_motions_are_doubted() {
        let mut results: Vec<FrameResult> = (0..40).map(|k| detected_frame(k, 0.9)).collect();
        for r in &mut results[20..=22] {
            r.judged.flag = WalkerFlag::Doubtful;
            r.judged.reason = Some(Reason::SmallerThanUsual);
        }
        // Doubtful for another reason: no fading around it.
        results[8].judged.flag = WalkerFlag::Doubtful;
        results[8].judged.reason = Some(Reason::TooFast);
        let mut sizes: Vec<Option<Sizes>> = (0..40).map(|_| refined(150.0)).collect();
        let unrefined = Some(Sizes {
            found: (SizeKind::Motion, 150.0),
            refined_px: None,
            refined_length_px: None,
            refined_shape: None,
        });
        // Beside the stretch, fading (shorter, or smaller) or not (25).
        for k in [17, 18, 19, 23, 24] {
            let (area, length) = if k == 18 { (100.0, 20.0) } else { (150.0, 17.0) };
            sizes[k] = refined(area).map(|s| Sizes {
                refined_length_px: Some(length),
                ..s
            });
        }
        // Faint and unrefined (a motion, a blob); faint but refined;
        // unrefined but strong.
        results[30].judged.confidence = 0.3;
        sizes[30] = unrefined;
        results[36].judged.confidence = 0.05;
        sizes[36] = Some(Sizes {
            found: (SizeKind::Appearance, 150.0),
            refined_px: None,
            refined_length_px: None,
            refined_shape: None,
        });
        results[32].judged.confidence = 0.3;
        results[34].judged.confidence = 0.8;
        sizes[34] = unrefined;
        judge_fading(&mut results, &sizes);
        let doubted: Vec<(usize, Reason)> = results
            .iter()
            .enumerate()
            .filter(|(k, r)| r.judged.flag == WalkerFlag::Doubtful && !(20..=22).contains(k) && *k != 8)
            .map(|(k, r)| (k, r.judged.reason.unwrap()))
            .collect();
        let beside = Reason::BesideSeenInPart;
        assert_eq!(
            doubted,
            vec![
                (17, beside),
                (18, beside),
                (19, beside),
                (23, beside),
                (24, beside),
                (30, Reason::WeaklySeen),
                (36, Reason::WeaklySeen),
            ]
        );
        assert_eq!(results[8].judged.reason, Some(Reason::TooFast));
        assert_eq!(results[21].judged.reason, Some(Reason::SmallerThanUsual));
    }

    fn refined(area: f64) -> Option<Sizes> {
        Some(Sizes {
            found: (SizeKind::Motion, 100.0),
            refined_px: Some(area),
            refined_length_px: Some(20.0),
            refined_shape: None,
        })
    }

    #[test]
    fn a_walker_seen_in_part_or_with_company_is_doubted_and_the_rest_is_not() {
        // The walker's usual refined area is 150 px, with +-10 % of noise.
        let mut sizes: Vec<Option<Sizes>> = (0..200)
            .map(|k| refined(150.0 * (1.0 + 0.1 * ((k as f64) * 1.7).sin())))
            .collect();
        sizes[40] = refined(60.0);
        sizes[41] = refined(90.0);
        sizes[120] = refined(500.0);
        sizes[7] = None;
        // Not refined: judged by its motion area against the run's motion areas.
        sizes[150] = Some(Sizes {
            found: (SizeKind::Motion, 30.0),
            refined_px: None,
            refined_length_px: None,
            refined_shape: None,
        });
        let mut detected = vec![true; 200];
        // A doubtful frame is neither judged nor part of the usual size.
        detected[41] = false;
        let doubts = size_doubts(&detected, &sizes, 0.65, 3.0);
        let frames: Vec<usize> = doubts.iter().map(|(k, _)| *k).collect();
        assert_eq!(frames, vec![40, 120, 150], "{doubts:?}");
        assert_eq!(doubts[0].1, Reason::SmallerThanUsual);
        assert_eq!(doubts[1].1, Reason::LargerThanWalker);
    }

    #[test]
    fn too_few_measurements_of_a_kind_judge_nothing() {
        let mut sizes: Vec<Option<Sizes>> = (0..10).map(|_| refined(150.0)).collect();
        sizes[3] = refined(10.0);
        assert!(size_doubts(&[true; 10], &sizes, 0.65, 3.0).is_empty());
    }

    #[test]
    fn a_walker_shorter_than_usual_is_doubted_whatever_its_area() {
        // Usual length 20 px (+-5 %); frame 60 measures 15 px with its usual
        // area (the visible end spread onto the floor), frame 61 17 px, and
        // frame 62, not detected, 5 px.
        let mut sizes: Vec<Option<Sizes>> = (0..120)
            .map(|k| {
                refined(150.0).map(|s| Sizes {
                    refined_length_px: Some(20.0 * (1.0 + 0.05 * ((k as f64) * 1.3).sin())),
                    ..s
                })
            })
            .collect();
        for (k, length) in [(60, 15.0), (61, 17.0), (62, 5.0)] {
            sizes[k] = sizes[k].map(|s| Sizes {
                refined_length_px: Some(length),
                ..s
            });
        }
        let mut detected = vec![true; 120];
        detected[62] = false;
        let doubts = length_doubts(&detected, &sizes, 0.8);
        assert_eq!(
            doubts.iter().map(|(k, _)| *k).collect::<Vec<_>>(),
            vec![60],
            "{doubts:?}"
        );
        assert_eq!(doubts[0].1, Reason::ShorterThanUsual);
        assert!(size_doubts(&detected, &sizes, 0.65, 3.0).is_empty());
    }
}
