//! The detectors on frames from the simulator (`sim`), against its ground
//! truth: concrete (`atta`) and homogeneous floors, the camera driving so
//! that frames carry motion blur, and acquisition with the robot standing.
//!
//! Run with `--nocapture` to see the measured accuracies.

use hal::{Frame, FrameSource};
use sim::{Scenario, Simulator};
// Only the steering of `support` is needed here, not its recording.
#[allow(dead_code)]
mod support;

use vision::{Acquisition, AcquisitionParams, AcquisitionResult, Detector, GrayView, Roi, ThresholdDetector};

/// Errors of a detector in a square ROI of half side `half_px` around the truth over `frames`
/// frames of `preset`, with the camera kept moving: it chases a point
/// circling 3 cm around the walker (speed capped at 8 cm/s, about 5 cm/s
/// on average), so the walker stays in view and every frame is blurred.
/// Returns the errors (infinite where nothing was found) and the median
/// camera speed, m/s.
fn errors_while_driving(
    preset: &str,
    frames: usize,
    half_px: f64,
    detector: &mut dyn Detector,
) -> (Vec<f64>, f64) {
    let scenario = Scenario::preset(preset).expect("preset");
    let mut sim = Simulator::new(&scenario).expect("simulator");
    let mut frame = Frame::new(512, 512);
    let (mut errors, mut speeds) = (Vec::new(), Vec::new());
    let (mut previous_px, mut previous_camera) = (None, None);
    for _ in 0..frames {
        sim.next_frame(&mut frame).expect("frame");
        let truth = *sim.last_truth().expect("truth");
        if let Some(camera) = previous_camera {
            speeds.push(truth.camera.translation().distance(camera) * scenario.fps);
        }
        previous_camera = Some(truth.camera.translation());
        support::chase_circling_point(&mut sim, &scenario, &truth);

        let view = GrayView::new(frame.width_px, frame.height_px, &frame.pixels).expect("frame");
        let roi = Roi::around(truth.walker_px, half_px, 512, 512).expect("walker in view");
        let expected = previous_px.unwrap_or(truth.walker_px);
        let found = detector.detect(&view, &roi, Some(expected), None);
        errors.push(found.map_or(f64::INFINITY, |d| d.position_px.distance(truth.walker_px)));
        previous_px = Some(truth.walker_px);
    }
    speeds.sort_by(f64::total_cmp);
    (errors, speeds[speeds.len() / 2])
}

/// `(fraction within 0.5 px, median, 99th percentile, maximum)`.
fn summary(errors: &[f64]) -> (f64, f64, f64, f64) {
    let mut sorted = errors.to_vec();
    sorted.sort_by(f64::total_cmp);
    let at = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize];
    let within = errors.iter().filter(|&&e| e <= 0.5).count() as f64 / errors.len() as f64;
    (within, at(0.5), at(0.99), at(1.0))
}

fn check_threshold_detector(preset: &str, side_px: u32) {
    let half = 0.5 * (f64::from(side_px) - 1.0);
    let (errors, speed) = errors_while_driving(preset, 300, half, &mut ThresholdDetector::default());
    let (within, median, p99, max) = summary(&errors);
    eprintln!(
        "{preset}, {side_px} px ROI: camera {speed:.3} m/s; {:.1} % within 0.5 px, median {median:.3} px, \
         p99 {p99:.3} px, max {max:.3} px",
        100.0 * within
    );
    assert!(speed > 0.03, "the camera must move: {speed} m/s");
    assert!(within >= 0.99, "{:.1} % within 0.5 px", 100.0 * within);
    assert!(max <= 3.0, "a detection {max} px from the truth");
}

#[test]
fn threshold_detector_on_concrete_while_driving() {
    check_threshold_detector("atta", 64);
}

#[test]
fn threshold_detector_on_concrete_in_a_larger_roi() {
    check_threshold_detector("atta", 96);
}

#[test]
fn threshold_detector_on_a_homogeneous_floor_while_driving() {
    check_threshold_detector("homogeneous", 64);
}

#[test]
fn acquisition_finds_the_ant_once_it_moves() {
    let scenario = Scenario::preset("atta").expect("preset");
    let mut sim = Simulator::new(&scenario).expect("simulator");
    let mut acquisition = Acquisition::new(AcquisitionParams::default()).expect("params");
    let mut frame = Frame::new(512, 512);
    let mut start = None;
    let mut found = None;
    for k in 0..90 {
        sim.next_frame(&mut frame).expect("frame");
        let truth = sim.last_truth().expect("truth").walker_px;
        let start = *start.get_or_insert(truth);
        let view = GrayView::new(frame.width_px, frame.height_px, &frame.pixels).expect("frame");
        if let AcquisitionResult::Found { position_px } = acquisition.update(&view) {
            let error = position_px.distance(truth);
            eprintln!(
                "atta: found at frame {k} ({:.2} s), the ant {:.2} px from its start, error {error:.3} px",
                f64::from(k) / scenario.fps,
                truth.distance(start)
            );
            assert!(truth.distance(start) > 0.0, "found before the ant moved");
            found = Some(error);
            break;
        }
    }
    let error = found.expect("found within 3 s");
    assert!(error <= 2.0, "{error} px from the truth");
}
