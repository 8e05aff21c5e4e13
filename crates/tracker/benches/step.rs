//! The real-time tracker's cost per frame: detection in the ROI, zones,
//! predictor, odometry and controller (`Tracker::step`), on simulated frames
//! of the ant scenario, and of the ant drawn from a photograph on a brick
//! photograph (`atta-photo`, JPEG) and bright under infrared light on gravel
//! (`atta-ir`, polarity found, the ROI's negative taken every frame).
//! `cargo bench -p walkertrack-tracker`.

use divan::{black_box, Bencher};
use hal::{Drive, Frame, FrameSource};
use robot::EncoderReading;
use tracker::{RobotSetup, Tracker, TrackerParams};

fn main() {
    divan::main();
}

struct Recorded {
    frames: Vec<Frame>,
    readings: Vec<(EncoderReading, f64)>,
    setup: RobotSetup,
}

/// Frames of the ant scenario with the robot creeping forward, so that the
/// walker moves across the image and odometry changes.
fn record(scenario: &sim::Scenario, n: usize) -> Recorded {
    let mut world = sim::Simulator::new(scenario).expect("simulator");
    let setup = RobotSetup {
        camera: *world.camera_model(),
        drive: scenario.robot.drive,
        mount: scenario.robot.mount,
        counter_bits: scenario.robot.physics.counter_bits,
        start_pose: world.robot_pose(),
    };
    world
        .command(robot::WheelSpeeds {
            right_m_s: 0.005,
            left_m_s: 0.005,
        })
        .expect("command");
    let mut frames = Vec::with_capacity(n);
    let mut readings = Vec::with_capacity(n);
    for _ in 0..n {
        let mut frame = Frame::new(512, 512);
        world.next_frame(&mut frame).expect("frame");
        readings.push((
            world.read_encoders().expect("encoders"),
            hal::Clock::now_s(&world),
        ));
        frames.push(frame);
    }
    Recorded {
        frames,
        readings,
        setup,
    }
}

#[divan::bench(args = ["atta", "atta-photo", "atta-ir"])]
fn tracker_step(bencher: Bencher, preset: &str) {
    let scenario = sim::Scenario::preset(preset).expect("preset");
    let recorded = record(&scenario, 300);
    let params = TrackerParams::default();
    let new_tracker = || {
        let mut t = Tracker::new(&params, recorded.setup).expect("tracker");
        t.set_start_pixel(t.zones().centre());
        t
    };
    let mut tracker = new_tracker();
    let mut k = 0;
    bencher.bench_local(|| {
        if k == recorded.frames.len() {
            k = 0;
            tracker = new_tracker();
        }
        let (reading, now) = recorded.readings[k];
        let record = tracker.step(&recorded.frames[k], reading, now).expect("step");
        k += 1;
        black_box(record)
    });
}
