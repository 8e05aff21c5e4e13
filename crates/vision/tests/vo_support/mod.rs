//! Simulated sequences for the visual-odometry tests and benchmark: the
//! robot alternately stands and chases a point running a figure of eight
//! (1.6 m x 0.8 m from where the camera started, one lap in 42 s, 0.12-0.17
//! m/s), at up to 0.25 m/s so that it races to catch up after each stop.
//! The sequence has standing, starting, fast translation and rotation and
//! motion blur, and at first the walker in view.

use geometry::Vec2;
use hal::{Drive, Frame, FrameSource};
use robot::{CameraPointController, WheelSpeeds};
use sim::{FrameTruth, Scenario, Simulator};

/// Stands for the first 1.5 s of every 12 s, otherwise steers towards the
/// figure-of-eight point of `truth`'s time.
fn drive(sim: &mut Simulator, scenario: &Scenario, truth: &FrameTruth, origin: Vec2) {
    let t = truth.time_s;
    if t % 12.0 < 1.5 {
        let stop = WheelSpeeds {
            right_m_s: 0.0,
            left_m_s: 0.0,
        };
        sim.command(stop).expect("command");
        return;
    }
    let controller = CameraPointController {
        gain_per_s: 3.0,
        max_camera_speed_m_s: 0.25,
        arrive_radius_m: 0.0,
    };
    let w = 0.15;
    let target = origin + Vec2::new(0.8 * (w * t).sin(), 0.4 * (2.0 * w * t).sin());
    let robot = &scenario.robot;
    let wheels = controller.command(
        &sim.robot_pose(),
        target,
        &robot.drive,
        &robot.mount,
        &robot.limits,
    );
    sim.command(wheels).expect("command");
}

/// Calls `f` with each of the first `count` frames of `preset` (seed
/// `seed`) and its ground truth, the robot driving the figure of eight.
pub fn for_each_frame(preset: &str, seed: u64, count: usize, mut f: impl FnMut(&[u8], &FrameTruth)) {
    let mut scenario = Scenario::preset(preset).expect("preset");
    scenario.seed = seed;
    let mut sim = Simulator::new(&scenario).expect("simulator");
    let mut frame = Frame::new(512, 512);
    let mut origin = None;
    for _ in 0..count {
        sim.next_frame(&mut frame).expect("frame");
        let truth = *sim.last_truth().expect("truth");
        let start = *origin.get_or_insert(truth.camera.translation());
        drive(&mut sim, &scenario, &truth, start);
        f(&frame.pixels, &truth);
    }
}
