//! Visual-odometry throughput on simulated 512 x 512 frame pairs of the
//! `atta` preset (concrete), the camera driving the figure of eight of
//! `tests/vo_support` (0.12-0.25 m/s, turning; motion blur).
//! `cargo bench -p walkertrack-vision --bench visual_odometry`.
//!
//! Target: >= 1000 frame pairs/s on one core, i.e. <= 1 ms a pair.
//!
//! - `process`: [`VisualOdometry::process`] frame after frame, keyframes
//!   made at their natural rate (the sequence is played forwards then
//!   backwards, so it never jumps); the real-time and offline sequential cost;
//! - `estimate_to_reference`: one [`MotionEstimator::estimate`] against a
//!   fixed reference (pyramid, tracking, RANSAC, refinement): the steady state;
//! - `new_reference_and_estimate`: [`MotionEstimator::set_reference`] then
//!   `estimate`, a keyframe made for every pair (the worst case, and the cost
//!   of [`vision::estimate_motion`] without its allocation).

use divan::{black_box, Bencher};
use vision::{GrayView, MotionEstimator, VisualOdometry, VisualOdometryParams};

fn main() {
    divan::main();
}

#[path = "../tests/vo_support/mod.rs"]
mod vo_support;

/// Frames 90..154 of the drive: the camera is under way (after the first stop).
fn frames() -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut k = 0;
    vo_support::for_each_frame("atta", 1, 154, |pixels, _| {
        if k >= 90 {
            out.push(pixels.to_vec());
        }
        k += 1;
    });
    out
}

fn view(pixels: &[u8]) -> GrayView<'_> {
    GrayView::new(512, 512, pixels).expect("512 x 512")
}

#[divan::bench]
fn process(bencher: Bencher) {
    let frames = frames();
    let mut vo = VisualOdometry::new(VisualOdometryParams::default(), 512, 512).expect("params");
    let n = frames.len();
    let mut k = 0;
    bencher.bench_local(|| {
        // Forwards, then backwards: 0, 1, .., n-1, n-2, .., 1, 0, 1, ..
        let phase = k % (2 * n - 2);
        let index = if phase < n { phase } else { 2 * n - 2 - phase };
        k += 1;
        black_box(vo.process(&view(&frames[index]), None, None).expect("step"))
    });
}

#[divan::bench]
fn estimate_to_reference(bencher: Bencher) {
    let frames = frames();
    let mut estimator = MotionEstimator::new(VisualOdometryParams::default(), 512, 512).expect("params");
    estimator.set_reference(&view(&frames[0]), None).expect("frame");
    // The next 4 frames, each predicted by the motion found for it beforehand
    // (found by visual odometry, which predicts from the previous step).
    let mut vo = VisualOdometry::new(VisualOdometryParams::default(), 512, 512).expect("params");
    let next: Vec<_> = (0..5)
        .map(|i| {
            let step = vo.process(&view(&frames[i]), None, None).expect("frame");
            assert!(step.is_ok() && step.keyframe_index == 0, "{step:?}");
            (i, step.from_keyframe)
        })
        .skip(1)
        .collect();
    let mut k = 0;
    bencher.bench_local(|| {
        let (i, predicted) = next[k % next.len()];
        k += 1;
        black_box(
            estimator
                .estimate(&view(&frames[i]), None, Some(&predicted))
                .expect("frame"),
        )
    });
}

#[divan::bench]
fn new_reference_and_estimate(bencher: Bencher) {
    let frames = frames();
    let mut estimator = MotionEstimator::new(VisualOdometryParams::default(), 512, 512).expect("params");
    let mut k = 0;
    bencher.bench_local(|| {
        let i = k % (frames.len() - 1);
        k += 1;
        estimator.set_reference(&view(&frames[i]), None).expect("frame");
        black_box(
            estimator
                .estimate(&view(&frames[i + 1]), None, None)
                .expect("frame"),
        )
    });
}

#[divan::bench]
fn set_reference(bencher: Bencher) {
    let frames = frames();
    let mut estimator = MotionEstimator::new(VisualOdometryParams::default(), 512, 512).expect("params");
    let mut k = 0;
    bencher.bench_local(|| {
        k += 1;
        black_box(
            estimator
                .set_reference(&view(&frames[k % frames.len()]), None)
                .expect("frame"),
        )
    });
}
