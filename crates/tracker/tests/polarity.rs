//! The tracker on the photograph presets: the ant drawn from a photograph on
//! a brick photograph (dark on light, JPEG), and bright under infrared light
//! on dark gravel, whose polarity the tracker must find.

use tracker::{Polarity, RobotSetup, Tracker, TrackerParams};

/// Runs the closed loop for `duration_s` of `preset` (seed 3), starting
/// from the frame's centre or by frame differencing, and returns the frames
/// without a detection, those detected more than 5 px from the truth, and
/// the polarity the tracker settled on.
fn closed_loop(
    preset: &str,
    duration_s: f64,
    polarity: Polarity,
    from_centre: bool,
) -> (u64, u64, Option<bool>) {
    let mut scenario = sim::Scenario::preset(preset).expect("preset");
    scenario.seed = 3;
    scenario.duration_s = duration_s;
    let mut world = sim::Simulator::new(&scenario).expect("simulator");
    let setup = RobotSetup {
        camera: *world.camera_model(),
        drive: scenario.robot.drive,
        mount: scenario.robot.mount,
        counter_bits: scenario.robot.physics.counter_bits,
        start_pose: world.robot_pose(),
    };
    let params = TrackerParams {
        limits: scenario.robot.limits,
        latency_s: scenario.sensor.delay_s - 0.5 * scenario.sensor.exposure_s
            + scenario.robot.command_latency_s,
        polarity,
        ..TrackerParams::default()
    };
    let mut t = Tracker::new(&params, setup).expect("tracker");
    if from_centre {
        t.set_start_pixel(t.zones().centre());
    }
    let (mut missing, mut wrong) = (0, 0);
    tracker::run(&mut world, &mut t, |o, w| {
        let truth = w.last_truth().expect("truth");
        match o.record.detection {
            None => missing += 1,
            Some(d) if d.position_px.distance(truth.walker_px) > 5.0 => wrong += 1,
            Some(_) => {}
        }
        true
    })
    .expect("loop");
    (missing, wrong, t.bright_walker())
}

#[test]
fn the_bright_infrared_walker_is_found_and_followed() {
    let (missing, wrong, bright) = closed_loop("atta-ir", 12.0, Polarity::Auto, true);
    assert_eq!(bright, Some(true));
    assert_eq!((missing, wrong), (0, 0));
    // Told to look for a dark walker, the tracker cannot see it.
    let (missing, _, _) = closed_loop("atta-ir", 4.0, Polarity::Dark, true);
    assert!(missing > 60, "{missing} frames without a detection");
}

#[test]
fn the_photographed_ant_on_bricks_is_followed() {
    let (missing, wrong, bright) = closed_loop("atta-photo", 12.0, Polarity::Auto, true);
    assert_eq!(bright, Some(false));
    assert_eq!((missing, wrong), (0, 0));
}

#[test]
fn the_bright_walker_is_acquired_by_what_moves() {
    // No starting pixel: frame differencing on the frame and on its
    // negative; the walker moves within the first frames.
    let (missing, wrong, bright) = closed_loop("atta-ir", 6.0, Polarity::Auto, false);
    assert_eq!(bright, Some(true));
    assert!(
        missing < 30,
        "{missing} frames before and after acquisition without the walker"
    );
    assert_eq!(wrong, 0);
}
