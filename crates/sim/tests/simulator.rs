//! The simulated world end to end: frames, truth, timing, determinism.

use geometry::Vec2;
use hal::{Clock, Drive, Frame, FrameSource, HalError};
use robot::{tick_delta, DiffDrive, Odometry, OdometryMethod, WheelSpeeds};
use sim::floor::PatternKind;
use sim::{OpenLoopPath, Scenario, Simulator};

fn quiet_floor(mut s: Scenario) -> Scenario {
    s.floor.pattern = PatternKind::Homogeneous;
    s.floor.mean_level = 170.0;
    s
}

/// Centroid of the dark blob, weighted by how much darker than the floor each pixel is.
fn dark_centroid(frame: &Frame, floor_level: f64) -> Option<Vec2> {
    let (mut sum, mut weight) = (Vec2::ZERO, 0.0);
    for v in 0..frame.height_px {
        for u in 0..frame.width_px {
            let darkness = floor_level - f64::from(frame.get(u, v)?);
            if darkness > 30.0 {
                sum += Vec2::new(f64::from(u), f64::from(v)) * darkness;
                weight += darkness;
            }
        }
    }
    (weight > 0.0).then(|| sum * (1.0 / weight))
}

#[test]
fn the_walker_in_truth_is_where_it_is_drawn() {
    let mut scenario = quiet_floor(Scenario::atta());
    scenario.sensor.vignetting = 0.0;
    let mut sim = Simulator::new(&scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    let path = OpenLoopPath::default();
    let mut checked = 0;
    for _ in 0..150 {
        sim.command(path.command_at(sim.now_s())).unwrap();
        sim.next_frame(&mut frame).unwrap();
        let truth = *sim.last_truth().unwrap();
        let margin = 20.0;
        if truth.walker_px.x < margin
            || truth.walker_px.y < margin
            || truth.walker_px.x > 511.0 - margin
            || truth.walker_px.y > 511.0 - margin
        {
            continue;
        }
        let found = dark_centroid(&frame, 170.0).expect("the walker is visible");
        let error = (found - truth.walker_px).norm();
        // The thresholded centroid of an anti-aliased blob: a few tenths of a pixel.
        assert!(
            error < 0.5,
            "frame {}: drawn at {found:?}, truth {:?} ({error:.2} px)",
            frame.index,
            truth.walker_px
        );
        checked += 1;
    }
    assert!(checked > 50, "only {checked} frames had the walker in view");
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let run = |seed: u64| {
        let mut scenario = Scenario::lcd();
        scenario.seed = seed;
        let mut sim = Simulator::new(&scenario).unwrap();
        let mut frame = Frame::new(512, 512);
        let path = OpenLoopPath::default();
        let mut bytes = Vec::new();
        for _ in 0..60 {
            sim.command(path.command_at(sim.now_s())).unwrap();
            sim.next_frame(&mut frame).unwrap();
            bytes.extend_from_slice(&frame.pixels[..4096]);
            let t = sim.last_truth().unwrap();
            bytes.extend_from_slice(&t.robot.x.to_le_bytes());
            bytes.extend_from_slice(&t.walker.position.y.to_le_bytes());
        }
        bytes
    };
    let a = run(3);
    assert_eq!(a, run(3));
    assert_ne!(a, run(4));
}

#[test]
fn frames_arrive_at_the_frame_rate_after_the_delay() {
    let scenario = Scenario::atta();
    let mut sim = Simulator::new(&scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    for k in 0..10u64 {
        sim.next_frame(&mut frame).unwrap();
        assert_eq!(frame.index, k);
        let capture = k as f64 / scenario.fps;
        assert!((frame.capture_time_s - capture).abs() < 1e-9);
        assert!((frame.available_time_s - capture - scenario.sensor.delay_s).abs() < 1e-9);
        assert!((sim.now_s() - frame.available_time_s).abs() < 1e-9);
    }
    let mut wrong = Frame::new(64, 64);
    assert!(matches!(
        sim.next_frame(&mut wrong),
        Err(HalError::FrameSize { .. })
    ));
}

#[test]
fn a_delay_of_several_frames_delivers_every_frame_in_order() {
    let mut scenario = Scenario::atta();
    scenario.sensor.delay_s = 0.2;
    let mut sim = Simulator::new(&scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    for k in 0..40u64 {
        sim.next_frame(&mut frame).unwrap();
        assert_eq!(frame.index, k);
        assert!((sim.now_s() - (k as f64 / scenario.fps + 0.2)).abs() < 1e-9);
    }
    assert_eq!(sim.frames_dropped(), 0);
}

#[test]
fn the_run_ends_after_its_duration() {
    let mut scenario = Scenario::atta();
    scenario.duration_s = 1.0;
    let mut sim = Simulator::new(&scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    let mut n = 0;
    while sim.next_frame(&mut frame).is_ok() {
        n += 1;
    }
    assert_eq!(n, 30);
    assert!(matches!(
        sim.next_frame(&mut frame),
        Err(HalError::EndOfStream { .. })
    ));
}

#[test]
fn commands_act_after_the_latency_and_encoders_follow_the_wheels() {
    let scenario = Scenario::atta();
    let drive = scenario.robot.drive;
    let mut sim = Simulator::new(&scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    sim.next_frame(&mut frame).unwrap();
    let start = sim.robot_pose();
    let counts0 = sim.read_encoders().unwrap().counts;
    sim.command(WheelSpeeds {
        right_m_s: 0.1,
        left_m_s: 0.1,
    })
    .unwrap();
    let mut odometry = Odometry::new(drive, start, OdometryMethod::RungeKutta2);
    let mut last = counts0;
    for _ in 0..90 {
        sim.next_frame(&mut frame).unwrap();
        let counts = sim.read_encoders().unwrap().counts;
        let bits = scenario.robot.physics.counter_bits;
        odometry.update_ticks(
            tick_delta(last.right, counts.right, bits),
            tick_delta(last.left, counts.left, bits),
        );
        last = counts;
    }
    let truth = sim.robot_pose();
    let travelled = truth.translation().distance(start.translation());
    // About 3 s at 0.1 m/s, less the motor lag and the latency.
    assert!((0.28..0.31).contains(&travelled), "travelled {travelled}");
    // Odometry from integer ticks agrees with the truth to within the
    // simulated radius error, slip and one tick.
    let odo_error = odometry.pose().translation().distance(truth.translation());
    assert!(odo_error < 0.01 * travelled + 0.002, "odometry error {odo_error}");
    assert!(odo_error > 0.0);
    let _ = DiffDrive::default();
}

fn sharpness(frame: &Frame) -> f64 {
    let w = frame.width_px as usize;
    let mut sum = 0.0;
    for v in 100..400 {
        for u in 100..400 {
            let d = f64::from(frame.pixels[v * w + u + 1]) - f64::from(frame.pixels[v * w + u]);
            sum += d * d;
        }
    }
    sum
}

#[test]
fn motion_blur_grows_with_speed() {
    let mut scenario = Scenario::atta();
    scenario.sensor.noise_sigma_level = 0.0;
    let mut sharp = Vec::new();
    for speed in [0.0, 0.1, 0.3] {
        let mut sim = Simulator::new(&scenario).unwrap();
        let mut frame = Frame::new(512, 512);
        sim.command(WheelSpeeds {
            right_m_s: speed,
            left_m_s: speed,
        })
        .unwrap();
        for _ in 0..20 {
            sim.next_frame(&mut frame).unwrap();
        }
        sharp.push(sharpness(&frame));
    }
    assert!(
        sharp[0] > 1.1 * sharp[1] && sharp[1] > 1.1 * sharp[2],
        "sharpness {sharp:?}"
    );
}

fn frame_stats(scenario: &Scenario) -> (f64, f64, f64, f64) {
    let mut sim = Simulator::new(scenario).unwrap();
    let mut frame = Frame::new(512, 512);
    sim.next_frame(&mut frame).unwrap();
    let px: Vec<f64> = frame.pixels.iter().map(|&p| f64::from(p)).collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let sd = (px.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / px.len() as f64).sqrt();
    let block_mean = |u0: usize, v0: usize| {
        let sum: f64 = (v0..v0 + 32)
            .flat_map(|v| (u0..u0 + 32).map(move |u| v * 512 + u))
            .map(|i| px[i])
            .sum();
        sum / 1024.0
    };
    let (centre, corner) = (block_mean(240, 240), block_mean(0, 0));
    (mean, sd, centre, corner)
}

#[test]
fn floors_sensor_options_and_vignetting_show() {
    let flat = |mut s: Scenario| {
        s.sensor.vignetting = 0.0;
        s.sensor.noise_sigma_level = 0.0;
        s
    };
    let textured_sd = frame_stats(&flat(Scenario::atta())).1;
    let homogeneous_sd = frame_stats(&flat(Scenario::homogeneous())).1;
    assert!(textured_sd > 10.0, "textured floor sd {textured_sd}");
    assert!(homogeneous_sd < 3.0, "homogeneous floor sd {homogeneous_sd}");
    let textured = frame_stats(&Scenario::atta());
    let homogeneous = frame_stats(&Scenario::homogeneous());
    // Vignetting: the corners of a uniform floor are darker than its centre.
    assert!(
        homogeneous.3 < homogeneous.2 - 15.0,
        "corner {} centre {}",
        homogeneous.3,
        homogeneous.2
    );
    let mut ir = Scenario::atta();
    ir.sensor.infrared = true;
    let infrared = frame_stats(&ir);
    assert!(
        infrared.1 < 0.7 * textured.1,
        "infrared sd {} vs {}",
        infrared.1,
        textured.1
    );
}

#[test]
fn the_floor_does_not_repeat() {
    // Frames half a metre and more apart on the same floor are uncorrelated.
    let grab = |x: f64| {
        let mut scenario = Scenario::atta();
        scenario.start.walker_x_m = x;
        scenario.sensor.noise_sigma_level = 0.0;
        scenario.sensor.vignetting = 0.0;
        let mut sim = Simulator::new(&scenario).unwrap();
        let mut frame = Frame::new(512, 512);
        sim.next_frame(&mut frame).unwrap();
        // Horizontal differences: the small features, which visual odometry uses.
        frame
            .pixels
            .windows(2)
            .map(|p| f64::from(p[1]) - f64::from(p[0]))
            .collect::<Vec<_>>()
    };
    let a = grab(2.0);
    for x in [2.5, 3.0, 4.0, 7.5] {
        let b = grab(x);
        let (ma, mb) = (
            a.iter().sum::<f64>() / a.len() as f64,
            b.iter().sum::<f64>() / b.len() as f64,
        );
        let cov: f64 = a.iter().zip(&b).map(|(p, q)| (p - ma) * (q - mb)).sum();
        let va: f64 = a.iter().map(|p| (p - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|q| (q - mb).powi(2)).sum();
        let r = cov / (va * vb).sqrt();
        assert!(r.abs() < 0.03, "correlation {r} between x = 2 and x = {x}");
    }
}
