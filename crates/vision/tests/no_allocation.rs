//! Once warmed up, no detector allocates per frame: a counting global
//! allocator (counting only this thread's allocations) watches them run on
//! simulated frames. One test in this binary, so nothing else allocates on
//! its thread meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use geometry::Vec2;
use hal::{Drive, Frame, FrameSource};
use robot::CameraPointController;
use sim::{Scenario, Simulator};
use vision::{
    Acquisition, AcquisitionParams, AcquisitionResult, BackgroundParams, BackgroundSubtraction, Detector,
    DifferencingParams, FrameDifferencing, GrayView, Roi, TemplateMatcher, TemplateParams, ThresholdDetector,
};

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct Counting;

// SAFETY: every call is forwarded unchanged to the system allocator; the
// counter is a const-initialised thread-local, which never allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// 40 frames of `atta`, with the camera driving (see `sim_frames.rs`) or
/// standing, and the walker's true pixel position in each.
fn frames(driving: bool) -> Vec<(Vec<u8>, Vec2)> {
    let scenario = Scenario::preset("atta").expect("preset");
    let mut sim = Simulator::new(&scenario).expect("simulator");
    let controller = CameraPointController {
        gain_per_s: 3.0,
        max_camera_speed_m_s: 0.08,
        arrive_radius_m: 0.0,
    };
    let robot = &scenario.robot;
    let mut frame = Frame::new(512, 512);
    (0..40)
        .map(|_| {
            sim.next_frame(&mut frame).expect("frame");
            let truth = *sim.last_truth().expect("truth");
            if driving {
                let t = truth.time_s;
                let target = truth.walker.position + Vec2::new((2.1 * t).cos(), (2.1 * t).sin()) * 0.03;
                let wheels = controller.command(
                    &sim.robot_pose(),
                    target,
                    &robot.drive,
                    &robot.mount,
                    &robot.limits,
                );
                sim.command(wheels).expect("command");
            }
            (frame.pixels.clone(), truth.walker_px)
        })
        .collect()
}

fn view(pixels: &[u8]) -> GrayView<'_> {
    GrayView::new(512, 512, pixels).expect("frame")
}

#[test]
fn detectors_do_not_allocate_per_frame() {
    let driving = frames(true);
    let (warm_up, measured) = driving.split_at(10);
    let mut detectors: Vec<Box<dyn Detector>> = vec![
        Box::new(ThresholdDetector::default()),
        Box::new(FrameDifferencing::new(DifferencingParams::default()).expect("params")),
        Box::new(BackgroundSubtraction::new(BackgroundParams::default()).expect("params")),
        Box::new(TemplateMatcher::new(TemplateParams::default()).expect("params")),
    ];
    for detector in &mut detectors {
        // Warm-up: buffers grow to the largest ROI they will see.
        for (pixels, truth) in warm_up {
            let roi = Roi::around(*truth, 47.5, 512, 512).expect("in view");
            detector.detect(&view(pixels), &roi, Some(*truth), None);
        }
        let before = allocations();
        for (k, (pixels, truth)) in measured.iter().enumerate() {
            let roi = Roi::around(*truth, 31.5 + (k % 3) as f64 * 8.0, 512, 512).expect("in view");
            detector.detect(&view(pixels), &roi, Some(*truth), None);
        }
        assert_eq!(allocations() - before, 0, "{} allocated", detector.name());
    }
    // Acquisition, robot standing: the walker is found in every frame.
    let standing = frames(false);
    let (warm_up, measured) = standing.split_at(4);
    let mut acquisition = Acquisition::new(AcquisitionParams::default()).expect("params");
    for (pixels, truth) in warm_up {
        acquisition.update(&view(pixels));
        acquisition.from_user_pixel(&view(pixels), *truth);
    }
    let before = allocations();
    let mut found = 0;
    for (pixels, truth) in measured {
        if let AcquisitionResult::Found { .. } = acquisition.update(&view(pixels)) {
            found += 1;
        }
        acquisition.from_user_pixel(&view(pixels), *truth);
    }
    assert_eq!(allocations() - before, 0, "acquisition allocated");
    assert!(found > 30, "the full path ran: found in {found} frames");
}
