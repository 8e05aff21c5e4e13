//! The second pass over the frames: each walker found by `locate` measured
//! again against the floor seen in its clear neighbours (`refine`), in
//! parallel over blocks of frames that each read their frames forward once.
//! Costs one ROI-sized aligned background per frame (`refine`'s
//! documentation) and holds at most `max_offset_frames` frames per thread.

use std::sync::Arc;

use geometry::CameraModel;
use rayon::prelude::*;

use crate::frames::{FrameStore, Pixels};
use crate::motion::Polarity;
use crate::pipeline::{chosen_camera, FrameResult, ReconstructParams, WalkerFlag};
use crate::refine::{RefineParams, Refined, Refiner, View};
use crate::ReconstructError;

/// Frames read forward once, kept while they may serve as another frame's
/// background.
struct FrameWindow<'r> {
    reader: Pixels<'r>,
    frames: std::collections::VecDeque<(usize, Arc<Vec<u8>>)>,
}

impl FrameWindow<'_> {
    /// Makes sure frames `first..=last` are loaded, reading forward.
    fn ensure(&mut self, first: usize, last: usize) -> Result<(), ReconstructError> {
        if self.frames.front().is_none_or(|(p, _)| *p > first) {
            self.frames.clear();
        }
        let next = self.frames.back().map_or(first, |(p, _)| p + 1);
        for p in next..=last {
            self.frames.push_back((p, self.reader.get(p)?));
        }
        Ok(())
    }

    /// The pixels of a loaded frame.
    fn pixels(&self, position: usize) -> Option<&[u8]> {
        let front = self.frames.front()?.0;
        self.frames
            .get(position.checked_sub(front)?)
            .map(|(_, pixels)| &pixels[..])
    }

    fn forget_before(&mut self, position: usize) {
        while self.frames.front().is_some_and(|(p, _)| *p < position) {
            self.frames.pop_front();
        }
    }
}

/// The nearest `per_side` frames before and after `k` (within the search)
/// where the walker stood at least `clearance_m` away from where it is in `k`.
fn clear_neighbours(
    results: &[FrameResult],
    k: usize,
    clearance_m: f64,
    reach: usize,
    per_side: usize,
) -> Vec<usize> {
    let Some(here) = results[k].measured.walker_m else {
        return Vec::new();
    };
    let clear = |j: &usize| {
        results[*j]
            .measured
            .walker_m
            .is_some_and(|p| p.distance(here) >= clearance_m)
    };
    let before = (k.saturating_sub(reach)..k).rev().filter(clear).take(per_side);
    let after = (k + 1..(k + 1 + reach).min(results.len()))
        .filter(clear)
        .take(per_side);
    before.chain(after).collect()
}

/// Frames of trusted grey levels on each side that give the walker's usual
/// grey at a frame (about 10 s at 30 fps: slow gain drift is followed).
const LEVEL_WINDOW: usize = 150;

/// Second pass: every detected walker measured against the background of
/// its clear neighbours (`refine`), in parallel over blocks of frames.
///
/// The walker's grey `L` that the coverage rests on is first each frame's
/// own (the median of its fully covered pixels). Where a frame has too few
/// of those (the walker overlaps where it was in the neighbours, or is
/// partly over floor of its own grey) or its own `L` is off the walker's
/// usual grey (the median of the trusted frames' within `LEVEL_WINDOW` on
/// each side) by more than 15 % of its contrast, the frame is measured again
/// with the usual grey, and dropped (the first detection stays) if that
/// fails. A measurement of under a quarter of the walker's expected area
/// is dropped too. Returns the refined measurements by frame position.
#[allow(clippy::too_many_arguments)]
pub(crate) fn refine_all(
    store: &dyn FrameStore,
    kept: Option<&[Arc<Vec<u8>>]>,
    results: &[FrameResult],
    length_px: f64,
    polarity: Polarity,
    params: &ReconstructParams,
    camera: &CameraModel,
    threads: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<(usize, Refined)>, ReconstructError> {
    let pass = Pass {
        store,
        kept,
        results,
        length_px,
        polarity,
        params,
        camera,
        threads,
    };
    let n = results.len();
    let all: Vec<Option<Option<f32>>> = vec![Some(None); n];
    let mut refined: Vec<Option<Refined>> = vec![None; n];
    for (k, r) in pass.run(&all, progress)? {
        refined[k] = Some(r);
    }
    // Trusted: enough fully covered pixels for a median, a tenth of the
    // walker's expected area.
    let min_strong = (0.1 * 0.24 * length_px * length_px).max(8.0) as usize;
    let trusted: Vec<(usize, f32)> = refined
        .iter()
        .enumerate()
        .filter_map(|(k, r)| {
            r.filter(|r| r.strong_px >= min_strong)
                .map(|r| (k, r.walker_level))
        })
        .collect();
    if trusted.is_empty() {
        return Ok(refined
            .into_iter()
            .enumerate()
            .filter_map(|(k, r)| r.map(|r| (k, r)))
            .collect());
    }
    let mut again: Vec<Option<Option<f32>>> = vec![None; n];
    let mut window = Vec::with_capacity(2 * LEVEL_WINDOW + 1);
    for (k, r) in refined.iter().enumerate() {
        let Some(r) = r else { continue };
        let i = trusted.partition_point(|(j, _)| *j < k);
        let (first, end) = (
            i.saturating_sub(LEVEL_WINDOW),
            (i + LEVEL_WINDOW).min(trusted.len()),
        );
        window.clear();
        window.extend(
            trusted[first.min(end.saturating_sub(1))..end]
                .iter()
                .map(|(_, l)| *l),
        );
        let mid = window.len() / 2;
        window.select_nth_unstable_by(mid, f32::total_cmp);
        let usual = window[mid];
        if r.strong_px < min_strong || (r.walker_level - usual).abs() > 0.15 * r.peak {
            again[k] = Some(Some(usual));
        }
    }
    let mut second: Vec<Option<Refined>> = vec![None; n];
    for (k, r) in pass.run(&again, &|_| {})? {
        second[k] = Some(r);
    }
    for (k, wanted) in again.iter().enumerate() {
        if wanted.is_some() {
            refined[k] = second[k];
        }
    }
    // A measurement of a quarter of the walker or less (it overlaps where
    // it was in the neighbours) says less than the first detection did.
    let min_area_px = 0.25 * 0.24 * length_px * length_px;
    Ok(refined
        .into_iter()
        .enumerate()
        .filter_map(|(k, r)| r.filter(|r| r.area_px >= min_area_px).map(|r| (k, r)))
        .collect())
}

/// What one refinement pass over the frames needs.
struct Pass<'a> {
    store: &'a dyn FrameStore,
    kept: Option<&'a [Arc<Vec<u8>>]>,
    results: &'a [FrameResult],
    length_px: f64,
    polarity: Polarity,
    params: &'a ReconstructParams,
    camera: &'a CameraModel,
    threads: usize,
}

impl Pass<'_> {
    /// Refines the frames `k` with `which[k]` set (to the walker's known
    /// grey, or `None` for each frame's own), in parallel over blocks.
    fn run(
        &self,
        which: &[Option<Option<f32>>],
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Vec<(usize, Refined)>, ReconstructError> {
        let (results, params, camera) = (self.results, self.params, self.camera);
        let body_length_m = self.length_px * camera.m_per_px;
        // The measured square and the largest shift grow with the walker.
        let refine = RefineParams {
            roi_half_px: params
                .refine
                .roi_half_px
                .max((1.4 * self.length_px).ceil() as u32),
            max_shift_px: params.refine.max_shift_px.max(0.2 * self.length_px),
            shape_length_px: self.length_px,
            ..params.refine
        };
        let clearance_m = params.refine.clearance_body_lengths * body_length_m;
        let reach = params.refine.max_offset_frames;
        let n = results.len();
        let threads = self.threads.max(1);
        let blocks: Vec<(usize, usize)> = (0..threads)
            .map(|i| (i * n / threads, (i + 1) * n / threads))
            .filter(|(a, b)| a < b)
            .collect();
        let per_block: Vec<Vec<(usize, Refined)>> = blocks
            .par_iter()
            .map(
                |&(first, end)| -> Result<Vec<(usize, Refined)>, ReconstructError> {
                    let mut window = FrameWindow {
                        reader: Pixels::new(self.store, self.kept)?,
                        frames: Default::default(),
                    };
                    let mut refiner = Refiner::default();
                    let mut out = Vec::new();
                    for k in first..end {
                        progress(1);
                        let Some(known_level) = which[k] else { continue };
                        let r = &results[k];
                        let Some(estimate) = r
                            .measured
                            .walker_px
                            .filter(|_| matches!(r.judged.flag, WalkerFlag::Detected | WalkerFlag::Doubtful))
                        else {
                            continue;
                        };
                        let neighbours =
                            clear_neighbours(results, k, clearance_m, reach, refine.views_per_side.max(1));
                        if neighbours.is_empty() {
                            continue;
                        }
                        window.forget_before(k.saturating_sub(reach));
                        let first_needed = neighbours.iter().copied().min().unwrap_or(k).min(k);
                        let last_needed = neighbours.iter().copied().max().unwrap_or(k).max(k);
                        window.ensure(first_needed, last_needed)?;
                        let pose = |j: usize| chosen_camera(&results[j], params.camera);
                        let views: Option<Vec<View<'_>>> = neighbours
                            .iter()
                            .map(|&j| {
                                Some(View {
                                    pixels: window.pixels(j)?,
                                    pose: pose(j),
                                })
                            })
                            .collect();
                        let (Some(views), Some(pixels)) = (views, window.pixels(k)) else {
                            continue;
                        };
                        let current = View {
                            pixels,
                            pose: pose(k),
                        };
                        if let Some(refined) = refiner.refine(
                            camera,
                            current,
                            &views,
                            estimate,
                            self.polarity,
                            known_level,
                            &refine,
                        ) {
                            out.push((k, refined));
                        }
                    }
                    Ok(out)
                },
            )
            .collect::<Result<_, _>>()?;
        Ok(per_block.into_iter().flatten().collect())
    }
}
