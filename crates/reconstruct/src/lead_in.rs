//! The frames before the walker was first found, followed backwards from
//! where the track started (the acquisition's first link, or the first
//! anchor): kept while the walker is seen, given up where it was lost.
//!
//! Forwards, a lost walker is searched for and re-acquired, and the search's
//! frames are doubtful for a moment. Backwards from the seed there is no
//! such end: once the walker fades into the floor (a faint walker that only
//! its motion shows, before the motion that found it) the track follows
//! spots of floor back to the first frame, and the first frame is the
//! trajectory's origin, so a wrong one moves every position after it. So,
//! walking back from the seed: a stretch of frames none of which is
//! `detected` that holds `LOST_S` worth of frames where the walker was *not
//! seen* (nothing found, found only faintly, away from the track, re-acquired
//! or too fast: not merely seen in part or unconfirmed while still) is where
//! the walker was lost, and that stretch and every frame before it lose
//! their position: `Missing`, with the reason that says so. A walker paused
//! at the start under the camera (found by its looks where it stood) or
//! fading for a few frames is kept.
//!
//! **The origin.** Then the first frames, up to the first one `detected`
//! or corrected, lose their position too, with their own reason, while
//! they are doubtful for a reason that puts the position off the body
//! (seen in part, beside such frames, faint, unlike the template, with
//! something else, a jump, a motion away from the track, re-acquired, of
//! the wrong size) or, doubtful only as unconfirmed (found by its looks,
//! detected for a moment), lie further from the next frame's position than
//! a walker goes at its usual pace: the first position is the trajectory's origin, and a walker
//! measured 6 px off its centre there (half of it over floor of its own
//! grey) moves every later position by as much.
//!
//! Cost: one pass back from the seed and one forward from the first frame,
//! `O(seed)`.

use crate::locate::USUAL_SPEED_M_S;
use crate::pipeline::{FrameResult, WalkerFlag};
use crate::reason::Reason;

/// The time's worth of frames, in a stretch without a detected frame, in
/// which the walker was not seen, that makes the stretch a loss, seconds.
pub(crate) const LOST_S: f64 = 0.5;

/// Never fewer frames than this, whatever the frame rate.
const MIN_LOST_FRAMES: usize = 5;

/// Whether a doubtful or missing frame's reason says the walker was not seen
/// there (rather than seen in part, or seen still before it was confirmed).
fn not_seen(reason: Option<Reason>) -> bool {
    matches!(
        reason,
        Some(
            Reason::NoWalkerFound
                | Reason::WeaklySeen
                | Reason::StillAway
                | Reason::AwayUnconfirmed
                | Reason::Reacquired
                | Reason::TooFast
        )
    )
}

/// Applies the module's two rules: the loss before `seed_position` (frame
/// positions, in order; `fps` sets how many frames `LOST_S` is), then the
/// untrusted origin (`length_m`: the walker's body length). Returns the
/// number of frames that lost their position.
pub(crate) fn judge_lead_in(
    results: &mut [FrameResult],
    seed_position: usize,
    fps: f64,
    length_m: f64,
) -> usize {
    let lost = judge_loss(results, seed_position, fps);
    lost + judge_origin(results, length_m)
}

/// The first rule of the module: the stretch where the walker was lost,
/// followed back from the seed, and every frame before it.
fn judge_loss(results: &mut [FrameResult], seed_position: usize, fps: f64) -> usize {
    let needed = ((LOST_S * fps).round() as usize).max(MIN_LOST_FRAMES);
    let seed = seed_position.min(results.len());
    // The frame nearest the seed of the stretch in progress, and how many of
    // its frames did not see the walker.
    let mut stretch: Option<(usize, usize)> = None;
    let mut cut = None;
    for k in (0..seed).rev() {
        let judged = &results[k].judged;
        match judged.flag {
            WalkerFlag::Detected | WalkerFlag::Corrected => stretch = None,
            WalkerFlag::Absent => {}
            WalkerFlag::Doubtful | WalkerFlag::Missing => {
                let (start, count) = stretch.unwrap_or((k, 0));
                let count = count + usize::from(not_seen(judged.reason));
                stretch = Some((start, count));
                if count >= needed {
                    cut = Some(start);
                    break;
                }
            }
        }
    }
    let Some(cut) = cut else { return 0 };
    results[..=cut]
        .iter_mut()
        .filter(|r| matches!(r.judged.flag, WalkerFlag::Detected | WalkerFlag::Doubtful))
        .map(|r| forget(r, Reason::LostBeforeFound))
        .count()
}

/// Whether a doubtful frame's reason says its position may be off the body
/// (seen in part, beside such frames, faint, unlike the walker, with
/// something else, a jump, a motion away from the track, a re-acquisition,
/// a motion of the wrong size: on a walker at the limit of contrast these
/// were 5 to 9 px off), rather than only unconfirmed (the walker found by
/// its looks, where it stood or a little further on; detected for a
/// moment), where the position is the walker's but its trust is not.
fn off_body(reason: Option<Reason>) -> bool {
    matches!(
        reason,
        Some(
            Reason::AwayUnconfirmed
                | Reason::Reacquired
                | Reason::SizeMismatch
                | Reason::SmallerThanUsual
                | Reason::ShorterThanUsual
                | Reason::BesideSeenInPart
                | Reason::WeaklySeen
                | Reason::UnlikeTemplate
                | Reason::LargerThanWalker
                | Reason::TooFast
        )
    )
}

/// The second rule: the first frames, up to the first trusted one, lose
/// their position while it is off the body, or while it is only
/// unconfirmed and not where the next frame's puts the walker (further
/// than a walker at its usual pace, `USUAL_SPEED_M_S`, goes in the time,
/// plus `ORIGIN_TOLERANCE_LENGTHS` of its `length_m`).
fn judge_origin(results: &mut [FrameResult], length_m: f64) -> usize {
    let mut forgotten = 0;
    for k in 0..results.len() {
        let r = &results[k];
        let doubtful = match r.judged.flag {
            WalkerFlag::Detected | WalkerFlag::Corrected => break,
            WalkerFlag::Missing | WalkerFlag::Absent => continue,
            WalkerFlag::Doubtful => r,
        };
        if !off_body(doubtful.judged.reason) {
            let next = results.get(k + 1).filter(|n| n.measured.walker_m.is_some());
            let consistent = match (doubtful.measured.walker_m, next) {
                (Some(here), Some(next)) => {
                    let reach_m = USUAL_SPEED_M_S * (next.time_s - doubtful.time_s).abs()
                        + ORIGIN_TOLERANCE_LENGTHS * length_m;
                    next.measured
                        .walker_m
                        .is_some_and(|p| p.distance(here) <= reach_m)
                }
                _ => false,
            };
            if consistent {
                break;
            }
        }
        forget(&mut results[k], Reason::UntrustedOrigin);
        forgotten += 1;
    }
    forgotten
}

/// How far beyond its usual pace an unconfirmed first position may lie from
/// the next one and still be the origin, body lengths.
const ORIGIN_TOLERANCE_LENGTHS: f64 = 0.1;

/// Takes a frame's position away, for `reason`.
fn forget(r: &mut FrameResult, reason: Reason) {
    r.measured.walker_px = None;
    r.measured.axis_px_rad = None;
    r.measured.refined = false;
    r.measured.walker_m = None;
    r.judged.flag = WalkerFlag::Missing;
    r.judged.reason = Some(reason);
    r.judged.confidence = 0.0;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame_result::test_frame;
    use geometry::Vec2;

    /// Frames at 30 fps, each `(flag, reason)`, at pixel (k, 0).
    fn run(flags: &[(WalkerFlag, Option<Reason>)]) -> Vec<FrameResult> {
        flags
            .iter()
            .enumerate()
            .map(|(k, &(flag, reason))| {
                let mut r = test_frame(k, 30.0);
                r.measured.walker_px = (flag != WalkerFlag::Missing).then_some(Vec2::new(k as f64, 0.0));
                // 1 mm a frame: 30 mm/s, under the usual pace.
                r.measured.walker_m = r.measured.walker_px.map(|p| p * 1e-3);
                r.judged.flag = flag;
                r.judged.reason = reason;
                r
            })
            .collect()
    }

    /// The walker's body length in the tests, metres.
    const LENGTH_M: f64 = 0.012;

    const DETECTED: (WalkerFlag, Option<Reason>) = (WalkerFlag::Detected, None);
    const FAINT: (WalkerFlag, Option<Reason>) = (WalkerFlag::Doubtful, Some(Reason::WeaklySeen));
    const PART: (WalkerFlag, Option<Reason>) = (WalkerFlag::Doubtful, Some(Reason::SmallerThanUsual));
    const STILL: (WalkerFlag, Option<Reason>) = (WalkerFlag::Doubtful, Some(Reason::StillUnconfirmed));

    #[test]
    fn a_walker_lost_before_the_seed_gives_up_that_stretch_and_all_before_it() {
        // 0..10 detected (a spot of floor that happened to pass), 10..40
        // faint with a frame seen in part among them, 40..44 seen in part,
        // the seed at 50.
        let mut flags = vec![DETECTED; 10];
        flags.extend(vec![FAINT; 15]);
        flags.push(PART);
        flags.extend(vec![FAINT; 14]);
        flags.extend(vec![PART; 4]);
        flags.extend(vec![DETECTED; 16]);
        let mut results = run(&flags);
        let lost = judge_lead_in(&mut results, 50, 30.0, LENGTH_M);
        assert_eq!(lost, 44);
        for r in &results[..44] {
            assert_eq!(r.judged.flag, WalkerFlag::Missing, "frame {}", r.position);
            assert_eq!(r.judged.reason, Some(Reason::LostBeforeFound));
            assert!(r.measured.walker_px.is_none() && r.measured.walker_m.is_none());
        }
        assert!(results[44..]
            .iter()
            .all(|r| r.judged.flag == WalkerFlag::Detected));
    }

    #[test]
    fn the_first_frames_off_the_body_before_the_first_trusted_one_are_not_the_origin() {
        let mut flags = vec![PART; 4];
        flags.push((WalkerFlag::Missing, Some(Reason::NoWalkerFound)));
        flags.push(FAINT);
        flags.push(DETECTED);
        flags.extend(vec![PART; 3]);
        let mut results = run(&flags);
        assert_eq!(judge_lead_in(&mut results, 6, 30.0, LENGTH_M), 5);
        for r in &results[..6] {
            assert_eq!(r.judged.flag, WalkerFlag::Missing, "frame {}", r.position);
            assert!(r.measured.walker_px.is_none());
        }
        assert_eq!(results[0].judged.reason, Some(Reason::UntrustedOrigin));
        assert_eq!(results[4].judged.reason, Some(Reason::NoWalkerFound));
        // After the first trusted frame, doubtful frames stay.
        assert!(results[7..].iter().all(|r| r.judged.flag == WalkerFlag::Doubtful));
    }

    #[test]
    fn an_unconfirmed_first_frame_is_the_origin_where_the_next_agrees() {
        const AWAY: (WalkerFlag, Option<Reason>) = (WalkerFlag::Doubtful, Some(Reason::StillAway));
        let flags = [AWAY, AWAY, AWAY, DETECTED];
        // One millimetre a frame: frame 0 is the origin.
        let mut results = run(&flags);
        assert_eq!(judge_lead_in(&mut results, 3, 30.0, LENGTH_M), 0);
        // Frame 0 measured 4 mm off: more than 1.3 mm at the usual pace plus
        // 1.2 mm from frame 1's; frame 1 is the origin.
        let mut results = run(&flags);
        results[0].measured.walker_m = Some(Vec2::new(-0.003, 0.0));
        assert_eq!(judge_lead_in(&mut results, 3, 30.0, LENGTH_M), 1);
        assert_eq!(results[0].judged.reason, Some(Reason::UntrustedOrigin));
        assert_eq!(results[1].judged.flag, WalkerFlag::Doubtful);
    }

    #[test]
    fn a_walker_paused_or_fading_before_the_seed_is_kept() {
        // Still under the camera for 3 s, then seen in part for a second,
        // faint for less than half a second at a time.
        let mut flags = vec![STILL; 90];
        flags.extend(vec![PART; 30]);
        for _ in 0..4 {
            flags.extend(vec![FAINT; 14]);
            flags.push(DETECTED);
        }
        flags.extend(vec![DETECTED; 10]);
        let mut results = run(&flags);
        let before = results.clone();
        assert_eq!(judge_lead_in(&mut results, flags.len() - 5, 30.0, LENGTH_M), 0);
        assert_eq!(results, before);
    }

    #[test]
    fn nothing_after_the_seed_is_touched_and_corrections_stay() {
        // A correction first: the frames after it are not the origin.
        let mut flags = vec![(WalkerFlag::Corrected, None)];
        flags.extend(vec![FAINT; 40]);
        flags.extend(vec![DETECTED; 5]);
        flags.extend(vec![FAINT; 40]);
        let mut results = run(&flags);
        assert_eq!(judge_lead_in(&mut results, 41, 30.0, LENGTH_M), 40);
        assert_eq!(results[0].judged.flag, WalkerFlag::Corrected);
        assert!(results[41..].iter().all(|r| r.judged.flag != WalkerFlag::Missing));
        // A seed at the first frame has nothing before it.
        let mut results = run(&flags);
        assert_eq!(judge_lead_in(&mut results, 0, 30.0, LENGTH_M), 0);
    }

    #[test]
    fn the_frame_rate_sets_how_long_a_loss_is() {
        let mut flags = vec![DETECTED];
        flags.extend(vec![FAINT; 20]);
        flags.push(DETECTED);
        // 20 faint frames: a loss at 30 fps (0.67 s), and the frame before
        // it with it; not at 60 fps (0.33 s).
        assert_eq!(judge_lead_in(&mut run(&flags), 21, 30.0, LENGTH_M), 21);
        assert_eq!(judge_lead_in(&mut run(&flags), 21, 60.0, LENGTH_M), 0);
    }
}
