//! Re-running a reconstruction after a person changed its corrections,
//! recomputing only the frames the change can reach.
//!
//! A correction at frame k re-seeds the walker forwards and backwards from
//! k (`locate`), until the track agrees again with what it was. So each
//! cluster of changed frames `[a, b]` is reconstructed alone, in a window of
//! frames `[a - back - M, b + forward + M]` cut out of the run (its frames,
//! its part of the kept [`CameraPass`]: visual odometry is never redone),
//! `M` the margin the detection's views and the refinement's neighbours
//! reach (4.5 s and 90 frames). The window's inner part `[a - back, b +
//! forward]` replaces the run's frames when, at each of its ends that is not
//! the run's, the new track agrees with the old one for `AGREE` frames (same
//! presence, within `AGREE_PX`); else the side that disagrees grows four
//! times, up to the whole run. Then the walker is put on the ground again,
//! and the summary (and the errors against the truth) recomputed, for the
//! whole run.
//!
//! Cost: `O(window)` frames for a local fix (a correction that the old track
//! rejoins within seconds: a few hundred frames instead of the run), at
//! worst about 4/3 of a whole re-run (windows 4^i wide) when the fix changes
//! everything after it.

use std::path::Path;

use geometry::Vec2;
use recording::{Calibration, RecordedFrame};

use crate::corrections::Corrections;
use crate::frames::{FrameRead, FrameStore};
use crate::metrics::{path_length, walker_errors};
use crate::pipeline::{
    reconstruct_with, walker_on_ground, CameraPass, CameraSource, FrameResult, ReconstructParams,
    Reconstruction, WalkerFlag,
};
use crate::ReconstructError;

/// Frames each side of a change reconstructed first.
const INITIAL_FRAMES: usize = 150;
/// Agreement needed at an inner end: this many frames...
const AGREE: usize = 5;
/// ... each within this many pixels of the old position (or both without one).
const AGREE_PX: f64 = 0.5;

/// What a re-run recomputed.
#[derive(Debug, Clone)]
pub struct Rerun {
    /// The reconstruction with the new corrections applied.
    pub reconstruction: Reconstruction,
    /// Frames reconstructed again, windows' margins included.
    pub recomputed_frames: usize,
    /// Windows tried (one per cluster of changes, more where one grew).
    pub windows: usize,
    /// The whole run was reconstructed (a window grew to it).
    pub whole: bool,
}

/// Reconstructs `previous` (made from `store` and `pass` with the
/// corrections `before`) again with the corrections `after`.
pub fn rerun(
    store: &dyn FrameStore,
    pass: &CameraPass,
    params: &ReconstructParams,
    previous: &Reconstruction,
    before: &Corrections,
    after: &Corrections,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Rerun, ReconstructError> {
    let n = previous.frames.len();
    let whole = || -> Result<Rerun, ReconstructError> {
        Ok(Rerun {
            reconstruction: reconstruct_with(store, pass, params, after, progress)?,
            recomputed_frames: n,
            windows: 1,
            whole: true,
        })
    };
    if n != pass.frame_count() || n != store.frame_count() || n == 0 {
        return whole();
    }
    let frames: Vec<u64> = previous.frames.iter().map(|f| f.frame).collect();
    let changed: Option<Vec<usize>> = before
        .by_frame
        .keys()
        .chain(after.by_frame.keys())
        .filter(|f| before.by_frame.get(f) != after.by_frame.get(f))
        .map(|f| frames.binary_search(f).ok())
        .collect();
    // A changed frame not in the run: the whole run says so, as an error.
    let Some(mut changed) = changed else {
        return whole();
    };
    changed.sort_unstable();
    changed.dedup();
    let fps = match (previous.frames.first(), previous.frames.last()) {
        (Some(a), Some(b)) if n > 1 && b.time_s > a.time_s => (n - 1) as f64 / (b.time_s - a.time_s),
        _ => 30.0,
    };
    let margin = ((4.5 * fps).ceil() as usize).max(params.refine.max_offset_frames) + AGREE;
    // Changes closer than two initial windows are one cluster.
    let mut clusters: Vec<(usize, usize)> = Vec::new();
    for &k in &changed {
        match clusters.last_mut() {
            Some((_, b)) if k <= *b + 2 * INITIAL_FRAMES => *b = k,
            _ => clusters.push((k, k)),
        }
    }
    let mut current = previous.clone();
    let mut recomputed = 0;
    let mut windows = 0;
    for (a, b) in clusters {
        let (mut back, mut forward) = (INITIAL_FRAMES, INITIAL_FRAMES);
        loop {
            let inner = (a.saturating_sub(back), (b + forward).min(n - 1));
            let outer = (inner.0.saturating_sub(margin), (inner.1 + margin).min(n - 1));
            if outer == (0, n - 1) {
                return whole();
            }
            windows += 1;
            recomputed += outer.1 - outer.0 + 1;
            let window = window_run(store, pass, params, after, &frames, outer, progress)?;
            let new = |k: usize| &window.frames[k - outer.0];
            let agrees = |range: std::ops::RangeInclusive<usize>| {
                range.into_iter().all(|k| same(new(k), &current.frames[k]))
            };
            let low_ok = inner.0 == 0 || agrees(inner.0..=(inner.0 + AGREE - 1).min(inner.1));
            let high_ok =
                inner.1 == n - 1 || agrees(inner.1.saturating_sub(AGREE - 1).max(inner.0)..=inner.1);
            if low_ok && high_ok {
                for k in inner.0..=inner.1 {
                    splice(&mut current.frames[k], new(k));
                }
                break;
            }
            if !low_ok {
                back *= 4;
            }
            if !high_ok {
                forward *= 4;
            }
        }
    }
    finish(&mut current, previous);
    Ok(Rerun {
        reconstruction: current,
        recomputed_frames: recomputed,
        windows,
        whole: false,
    })
}

/// Whether two results place the walker alike.
fn same(a: &FrameResult, b: &FrameResult) -> bool {
    match (a.measured.walker_px, b.measured.walker_px) {
        (Some(p), Some(q)) => p.distance(q) <= AGREE_PX,
        (None, None) => true,
        _ => false,
    }
}

/// Positions `outer` of the run reconstructed alone.
fn window_run(
    store: &dyn FrameStore,
    pass: &CameraPass,
    params: &ReconstructParams,
    after: &Corrections,
    frames: &[u64],
    outer: (usize, usize),
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Reconstruction, ReconstructError> {
    let (first, last) = (frames[outer.0], frames[outer.1]);
    let mut corrections = after.clone();
    corrections.by_frame.retain(|f, _| (first..=last).contains(f));
    let mut params = params.clone();
    if !(first..=last).contains(&params.detection.start_frame) {
        params.detection.start_pixel = None;
    }
    let window = Window {
        store,
        first: outer.0,
        count: outer.1 - outer.0 + 1,
    };
    reconstruct_with(
        &window,
        &pass.window(outer.0, outer.1),
        &params,
        &corrections,
        progress,
    )
}

/// The walker's part of a frame's result, from a window's.
fn splice(into: &mut FrameResult, from: &FrameResult) {
    into.judged.flag = from.judged.flag;
    into.judged.reason = from.judged.reason;
    into.measured.walker_px = from.measured.walker_px;
    into.judged.confidence = from.judged.confidence;
    into.measured.axis_px_rad = from.measured.axis_px_rad;
    into.measured.heading_rad = from.measured.heading_rad;
    into.measured.refined = from.measured.refined;
}

/// The walker on the ground again, the truth's origin with it, the summary.
fn finish(r: &mut Reconstruction, previous: &Reconstruction) {
    let source = r.summary.camera;
    let pose = |f: &FrameResult| match source {
        CameraSource::Ro => f.measured.camera_ro.unwrap_or(f.measured.camera_fused.pose),
        CameraSource::Mvo => f.measured.camera_mvo,
        CameraSource::Fused => f.measured.camera_fused.pose,
    };
    let poses: Vec<_> = r.frames.iter().map(pose).collect();
    let pixels: Vec<Option<Vec2>> = r.frames.iter().map(|f| f.measured.walker_px).collect();
    for (f, w) in r
        .frames
        .iter_mut()
        .zip(walker_on_ground(&r.camera_model, &poses, &pixels))
    {
        f.measured.walker_m = w;
    }
    // The truth's origin is the walker's true position in the first frame
    // with a position: it moves when that frame does.
    let first = |rec: &Reconstruction| rec.frames.iter().position(|f| f.measured.walker_m.is_some());
    if let (Some(old), Some(new)) = (first(previous), first(r)) {
        if old != new {
            if let Some(shift) = r.frames[new].truth.walker_m {
                for f in &mut r.frames {
                    if let Some(t) = f.truth.walker_m.as_mut() {
                        *t -= shift;
                    }
                }
            }
        }
    }
    let count = |flag: WalkerFlag| r.frames.iter().filter(|f| f.judged.flag == flag).count();
    let s = &mut r.summary;
    s.detected_frames = count(WalkerFlag::Detected) + count(WalkerFlag::Doubtful);
    s.doubtful_frames = count(WalkerFlag::Doubtful);
    s.corrected_frames = count(WalkerFlag::Corrected);
    s.missing_frames = count(WalkerFlag::Missing);
    s.absent_frames = count(WalkerFlag::Absent);
    s.doubtful = r
        .frames
        .iter()
        .filter(|f| matches!(f.judged.flag, WalkerFlag::Doubtful | WalkerFlag::Missing))
        .map(|f| f.frame)
        .collect();
    s.missing = r
        .frames
        .iter()
        .filter(|f| f.judged.flag == WalkerFlag::Missing)
        .map(|f| f.frame)
        .collect();
    s.walker_path_m = path_length(r.frames.iter().filter_map(|f| f.measured.walker_m));
    s.refined_frames = r.frames.iter().filter(|f| f.measured.refined).count();
    let mut errors: Vec<f64> = r
        .frames
        .iter()
        .filter(|f| matches!(f.judged.flag, WalkerFlag::Detected | WalkerFlag::Doubtful))
        .filter_map(|f| Some(f.measured.walker_px?.distance(f.truth.walker_px?)))
        .collect();
    errors.sort_by(f64::total_cmp);
    let quantile =
        |q: f64| (!errors.is_empty()).then(|| errors[((errors.len() - 1) as f64 * q).round() as usize]);
    s.walker_pixel_error_median_px = quantile(0.5);
    s.walker_pixel_error_p95_px = quantile(0.95);
    if s.walker.is_some() {
        s.walker = walker_errors(&r.frames);
    }
}

/// Positions `first..first + count` of a store, as a store of their own.
struct Window<'a> {
    store: &'a dyn FrameStore,
    first: usize,
    count: usize,
}

impl FrameStore for Window<'_> {
    fn path(&self) -> &Path {
        self.store.path()
    }

    fn calibration(&self) -> Calibration {
        self.store.calibration()
    }

    fn frame_count(&self) -> usize {
        self.count
    }

    fn reader(&self) -> Result<Box<dyn FrameRead + '_>, ReconstructError> {
        Ok(Box::new(WindowReader {
            reader: self.store.reader()?,
            first: self.first,
            count: self.count,
        }))
    }
    fn setup(&self) -> Option<serde_json::Value> {
        self.store.setup()
    }
}

struct WindowReader<'a> {
    reader: Box<dyn FrameRead + 'a>,
    first: usize,
    count: usize,
}

impl FrameRead for WindowReader<'_> {
    fn frame(&mut self, position: usize) -> Result<RecordedFrame, ReconstructError> {
        if position >= self.count {
            return Err(ReconstructError::InvalidParameter {
                name: "frame position",
                message: format!("{position} is past the window's {} frames", self.count),
            });
        }
        let mut frame = self.reader.frame(self.first + position)?;
        frame.position = position;
        Ok(frame)
    }
}
