//! A reconstruction rebuilt from the files it wrote: the walker's rows of
//! `trajectory.csv`, the summary of `reconstruction.json`, and the camera
//! pass rebuilt from `camera.csv` ([`CameraPass::from_track`]). A folder
//! opened from its files then re-runs only the frames a correction reaches
//! (`rerun`), from its first re-run on, instead of reconstructing every
//! frame again.
//!
//! The files round what they keep (pixels to 0.001 px, confidence to 0.001,
//! headings to 0.0001 rad, poses to 0.1 µm): a restored run differs from the
//! one in memory by that much, far below what a re-run compares (0.5 px).
//! Which frames were corrected, or declared absent, the files tell too: a
//! `corrected` row, a frame with no row that the summary does not list as
//! missing. Those are the corrections the files were made with, which
//! `rerun` compares with the new ones to find what changed.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Mutex, OnceLock};

use geometry::Vec2;

use crate::corrections::{Correction, Corrections};
use crate::pipeline::{
    add_truth, walker_on_ground, CameraPass, FrameResult, Reconstruction, Summary, WalkerFlag,
    NO_WALKER_FOUND,
};
use crate::ReconstructError;

/// One row of `trajectory.csv`: what the walker's detection gave in a frame
/// with a position.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkerRow {
    pub flag: WalkerFlag,
    pub pixel: Vec2,
    pub confidence: f64,
    pub axis_px_rad: Option<f64>,
    pub heading_rad: Option<f64>,
    pub refined: bool,
    pub reason: Option<&'static str>,
}

/// A file's pixel this close to a correction's is that correction (the file
/// keeps 3 decimals).
const SAME_PIXEL_PX: f64 = 6e-4;

/// Distinct reasons kept at most; a file with more (not one walkertrack
/// wrote: it has a handful) gets the rest as one generic text.
const MAX_REASONS: usize = 256;

/// A reason read back from a file, as the `&'static str` the pipeline's
/// reasons are. Each distinct text is stored once for the process (the
/// pipeline has fewer than a dozen), so reading a folder again costs nothing.
pub fn reason_from_text(text: &str) -> &'static str {
    static REASONS: OnceLock<Mutex<BTreeSet<&'static str>>> = OnceLock::new();
    let mut reasons = REASONS
        .get_or_init(|| Mutex::new(BTreeSet::new()))
        .lock()
        // The set only grows by whole entries: a panic elsewhere leaves it usable.
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(&known) = reasons.get(text) {
        return known;
    }
    if reasons.len() >= MAX_REASONS {
        return "doubtful (the file's reason was not kept: too many distinct reasons)";
    }
    let stored: &'static str = Box::leak(text.to_string().into_boxed_str());
    reasons.insert(stored);
    stored
}

/// Rebuilds the reconstruction that wrote `rows` (by frame index) and
/// `summary`, on the camera pass rebuilt from the same folder, and the
/// corrections it was made with. `current` are the corrections as they
/// are now: a corrected frame whose pixel the file rounded is given its
/// exact correction, so that only what really changed is re-run.
pub fn restore(
    pass: &CameraPass,
    rows: &BTreeMap<u64, WalkerRow>,
    summary: Summary,
    current: &Corrections,
) -> Result<(Reconstruction, Corrections), ReconstructError> {
    let mismatch = |message: String| ReconstructError::InvalidParameter {
        name: "the reconstruction's files",
        message,
    };
    let n = pass.frame_count();
    if summary.frames != n {
        return Err(mismatch(format!(
            "reconstruction.json counts {} frames, camera.csv has {n}",
            summary.frames
        )));
    }
    let frames = pass.frame_indices();
    if let Some(frame) = rows.keys().find(|f| frames.binary_search(f).is_err()) {
        return Err(mismatch(format!(
            "trajectory.csv has frame {frame}, which camera.csv does not"
        )));
    }
    let missing: BTreeSet<u64> = summary.missing.iter().copied().collect();
    let mut before = Corrections::default();
    let mut results = Vec::with_capacity(n);
    for (position, m) in pass.measured.iter().enumerate() {
        let mut result = FrameResult {
            position,
            frame: m.frame,
            time_s: m.mid_time_s - pass.measured[0].mid_time_s,
            flag: WalkerFlag::Missing,
            reason: None,
            walker_px: None,
            confidence: 0.0,
            axis_px_rad: None,
            heading_rad: None,
            walker_m: None,
            camera_ro: pass.ro.as_ref().map(|ro| ro[position]),
            camera_mvo: pass.mvo_poses[position],
            mvo_ok: m.vo_ok,
            mvo_quality: m.vo_quality,
            refined: false,
            truth_px: m.truth.map(|t| t.walker_px()),
            camera_fused: pass.fused[position],
            truth_walker_m: None,
            truth_heading_rad: None,
            truth_moving: None,
            truth_camera: None,
        };
        match rows.get(&m.frame) {
            Some(row) => {
                let mut pixel = row.pixel;
                if row.flag == WalkerFlag::Corrected {
                    if let Some(Correction::At(exact)) = current.by_frame.get(&m.frame) {
                        if exact.distance(pixel) <= SAME_PIXEL_PX {
                            pixel = *exact;
                        }
                    }
                    before.by_frame.insert(m.frame, Correction::At(pixel));
                }
                result.flag = row.flag;
                result.reason = row.reason;
                result.walker_px = Some(pixel);
                result.confidence = row.confidence;
                result.axis_px_rad = row.axis_px_rad;
                result.heading_rad = row.heading_rad;
                result.refined = row.refined;
            }
            None if missing.contains(&m.frame) => result.reason = Some(NO_WALKER_FOUND),
            None => {
                result.flag = WalkerFlag::Absent;
                before.by_frame.insert(m.frame, Correction::Absent);
            }
        }
        results.push(result);
    }
    let poses: Vec<_> = results
        .iter()
        .map(|r| crate::pipeline::chosen_camera(r, summary.camera))
        .collect();
    let pixels: Vec<Option<Vec2>> = results.iter().map(|r| r.walker_px).collect();
    for (r, w) in results
        .iter_mut()
        .zip(walker_on_ground(&pass.camera_model, &poses, &pixels))
    {
        r.walker_m = w;
    }
    add_truth(&mut results, &pass.measured);
    let absent = results.iter().filter(|r| r.flag == WalkerFlag::Absent).count();
    if absent != summary.absent_frames {
        return Err(mismatch(format!(
            "{absent} frames are neither in trajectory.csv nor missing in reconstruction.json, which \
             counts {} absent",
            summary.absent_frames
        )));
    }
    Ok((
        Reconstruction {
            frames: results,
            summary,
            camera_model: pass.camera_model,
        },
        before,
    ))
}
