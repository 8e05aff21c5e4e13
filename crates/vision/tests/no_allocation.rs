//! Once warmed up, no detector allocates per frame: a counting global
//! allocator (counting only this thread's allocations) watches them run on
//! simulated frames. One test in this binary, so nothing else allocates on
//! its thread meanwhile.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use geometry::Vec2;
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

mod support;

/// 40 frames of `atta`, the camera driving or standing (see `support`).
fn frames(driving: bool) -> Vec<(Vec<u8>, Vec2)> {
    support::record("atta", 0, 40, driving)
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
