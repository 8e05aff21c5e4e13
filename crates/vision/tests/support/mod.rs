//! Simulated frames for the vision tests and benchmarks: the camera either
//! stands, or chases a point circling 3 cm around the walker (speed capped
//! at 8 cm/s), so the walker stays in view and every frame is blurred.

use geometry::Vec2;
use hal::{Drive, Frame, FrameSource};
use robot::CameraPointController;
use sim::{FrameTruth, Scenario, Simulator};

/// Steers the robot towards the point circling the walker at `truth`'s time.
pub fn chase_circling_point(sim: &mut Simulator, scenario: &Scenario, truth: &FrameTruth) {
    let controller = CameraPointController {
        gain_per_s: 3.0,
        max_camera_speed_m_s: 0.08,
        arrive_radius_m: 0.0,
    };
    let t = truth.time_s;
    let target = truth.walker.position + Vec2::new((2.1 * t).cos(), (2.1 * t).sin()) * 0.03;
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

/// `count` frames of `preset` after skipping `skip`, each with the walker's
/// true pixel position; the camera chasing the circling point when `driving`.
pub fn record(preset: &str, skip: usize, count: usize, driving: bool) -> Vec<(Vec<u8>, Vec2)> {
    let scenario = Scenario::preset(preset).expect("preset");
    let mut sim = Simulator::new(&scenario).expect("simulator");
    let mut frame = Frame::new(512, 512);
    let mut out = Vec::with_capacity(count);
    for k in 0..skip + count {
        sim.next_frame(&mut frame).expect("frame");
        let truth = *sim.last_truth().expect("truth");
        if driving {
            chase_circling_point(&mut sim, &scenario, &truth);
        }
        if k >= skip {
            out.push((frame.pixels.clone(), truth.walker_px));
        }
    }
    out
}
