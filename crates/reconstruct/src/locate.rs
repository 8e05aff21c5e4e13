//! Finding and keeping the walker in every frame, offline, on images of any
//! origin: the walker is what moves against the floor (`motion`), found
//! first where the whole run shows it moving, then followed frame by frame
//! on the ground, forwards and backwards, re-seeded by every correction.
//!
//! 1. **Sizes** follow from the body length (`walker_length_mm`) and the
//!    camera's metres per pixel: the search regions, the size model, the
//!    working level of `motion`, the fallback detector's areas.
//! 2. **Acquisition** (no start pixel, no correction): frames sampled every
//!    0.2 s over a window (10 s by default, then the next window, up to the
//!    whole input) give the candidates that moved against the floor, of
//!    either polarity; a dynamic programme links them into the chain of
//!    highest total strength whose steps on the ground a walker could make
//!    (`gate_speed_m_s`) and keep one polarity. The chain must have at least
//!    five links and move at least one body length on the ground; its first
//!    link seeds the track and its polarity is the walker's. Nothing moving
//!    in the whole input is an error (`NothingMoved`), not a trajectory.
//! 3. **Following**: the walker's last position on the ground, seen from
//!    frame k's camera, is the prediction; the gate around it grows with the
//!    time since the last trusted position at `gate_speed_m_s`, plus half a
//!    body length. The strongest motion candidate in the gate, penalised by
//!    its distance, is the walker (`Evidence::Motion`). With none (the
//!    walker paused: it is in its own background), the threshold detector
//!    looks at the pixels themselves near the prediction, with the learned
//!    polarity and contrast (`Evidence::Appearance`); a detection further
//!    than 0.35 body lengths from where the walker stood is doubtful and
//!    does not move the track; so is any such detection before the track
//!    has been seen moving (a start pixel or correction on a spot of floor
//!    that looks like a walker is not confirmed by its looks). When the
//!    gate outgrows a third of the frame the walker is searched for in the
//!    whole aligned difference and re-acquired, doubtful for that frame;
//!    where nothing moves in the whole frame, the threshold detector looks
//!    where the walker was last seen (it may have paused there), and what
//!    it finds is the walker, doubtful until seen moving again.
//!    A candidate further from the prediction than half a body length plus
//!    what a walker covers at a usual pace (4 cm/s) since the last trusted
//!    frame is a *challenger*: doubtful until three motion detections in a
//!    row continue it, and only then the track (a blob of noise or floor
//!    that wins a few frames' gate does not become the walker). Until then
//!    the track stays; where the threshold detector still finds the walker
//!    where it stood, that is the frame's walker. A faint motion (under 1.5
//!    `k_noise`) or a faint blob (confidence under 0.5) moves or holds the
//!    track but does not renew its trust: in a floor that hides the walker
//!    such things are found near any prediction, and a track carried on by
//!    them would never grow into the whole-frame search that finds the
//!    walker again.
//! 4. **The appearance model** learned from the run: the median area and
//!    contrast of the motion detections; a detection whose area is off by
//!    more than `max_area_ratio` is doubtful, and a motion candidate fainter
//!    than `min_contrast_fraction` of the contrast is not the walker at all
//!    (where nothing moves, the noise of the differences all but vanishes
//!    and a few grey levels of re-coding would otherwise stand out).
//! 5. **Anchors** (the start pixel, each correction) reset the track to the
//!    given pixel; the frames before an anchor are followed backwards from
//!    it until they agree with the forward pass for five frames running, or
//!    reach the previous anchor.
//!
//! Cost per frame: one frame read and reduced, one aligned difference over
//! the gate (a few thousand level pixels times the views); acquisition
//! reads about five frames a second of input twice.

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use crate::frames::{FrameStore, Pixels};
use geometry::{CameraModel, Pose2, Vec2};
use vision::{GrayView, Roi, ThresholdDetector, ThresholdMode, ThresholdParams};

use crate::detect::{DetectionParams, PolarityChoice};
use crate::motion::{
    working_level, Candidate, LevelImage, LevelRect, MotionMapper, Polarity, SizeModel, View,
};
use crate::reason::Reason;
use crate::ReconstructError;

/// A pixel the walker is known to be at: a start pixel or a correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    /// Zero-based position of the frame in the input.
    pub position: usize,
    /// Where the walker is in that frame, level-0 pixels.
    pub pixel: Vec2,
}

/// What a located walker rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evidence {
    /// It moved against the aligned floor.
    Motion,
    /// It looks like the walker where the walker stood (paused).
    Appearance,
}

/// The walker in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Located {
    /// The walker's position, level-0 pixels.
    pub position_px: Vec2,
    /// How sure the location is, 0 to 1.
    pub confidence: f64,
    /// Long axis in the image, radians modulo π.
    pub axis_rad: Option<f64>,
    /// What the location rests on.
    pub evidence: Evidence,
    /// The walker's area as the evidence measured it, level-0 pixels.
    pub area_px: Option<f64>,
    /// Why a person should look at this frame.
    pub doubtful: Option<Reason>,
}

/// The frames and the camera's trajectory the walker is searched in.
pub struct LocateInput<'a> {
    /// The frames to search.
    pub store: &'a dyn FrameStore,
    /// The frames' pixels, when the first pass kept them.
    pub kept: Option<&'a [Arc<Vec<u8>>]>,
    /// Their level images at the working level, when it kept them.
    pub kept_levels: Option<&'a [Arc<LevelImage>]>,
    /// The pixel <-> ground mapping of the frames.
    pub camera: &'a CameraModel,
    /// Camera pose of each frame, relative to the first frame's.
    pub poses: &'a [Pose2],
    /// Mid-exposure time of each frame, seconds from the first frame's.
    pub times_s: &'a [f64],
    /// Sorted by position.
    pub anchors: &'a [Anchor],
    /// Frames declared absent: nothing is searched there.
    pub absent: &'a [bool],
}

/// Everything located, and what was learned.
#[derive(Debug, Clone)]
pub struct LocateOutcome {
    /// The walker in each frame by position, `None` where it was not found.
    pub frames: Vec<Option<Located>>,
    /// Whether the walker is darker or brighter than the floor, as found.
    pub polarity: Polarity,
    /// The walker's body length as measured, level-0 pixels.
    pub length_px: f64,
    /// Where the track started: an anchor, or the acquisition's first link.
    pub seed_position: usize,
}

/// Finds the walker in every frame; see the module documentation.
pub fn locate(input: &LocateInput<'_>, params: &DetectionParams) -> Result<LocateOutcome, ReconstructError> {
    let mut locator = Locator::new(input, params)?;
    let (seeds, polarity) = match input.anchors.first() {
        Some(first) => {
            let polarity = match params.polarity {
                PolarityChoice::Dark => Polarity::Dark,
                PolarityChoice::Bright => Polarity::Bright,
                PolarityChoice::Auto => locator.polarity_at(first.position, first.pixel)?,
            };
            (input.anchors.to_vec(), polarity)
        }
        None => {
            let (anchor, polarity) = locator.acquire()?.ok_or_else(|| ReconstructError::NothingMoved {
                path: input.store.path().to_path_buf(),
                frames: input.poses.len(),
            })?;
            (vec![anchor], polarity)
        }
    };
    locator.polarity = polarity;
    let n = input.poses.len();
    let mut frames: Vec<Option<Located>> = vec![None; n];
    // Forward over the whole run from the first seed, reset at each later one.
    let first = seeds[0].position;
    let mut next_seed = 0;
    let mut track = Track::at(&locator, seeds[0]);
    for (k, frame) in frames.iter_mut().enumerate().skip(first) {
        if next_seed < seeds.len() && seeds[next_seed].position == k {
            track = Track::at(&locator, seeds[next_seed]);
            next_seed += 1;
        }
        *frame = locator.step(k, &mut track)?;
    }
    // Backwards from each seed to the one before it (or to frame 0).
    for (i, seed) in seeds.iter().enumerate() {
        let stop = if i == 0 { 0 } else { seeds[i - 1].position + 1 };
        let mut track = Track::at(&locator, *seed);
        let mut agreeing = 0;
        for k in (stop..seed.position).rev() {
            let found = locator.step(k, &mut track)?;
            if i > 0 {
                let agree = match (found, frames[k]) {
                    (Some(a), Some(b)) => {
                        a.position_px.distance(b.position_px) <= 0.3 * locator.size.length_px
                    }
                    (None, None) => true,
                    _ => false,
                };
                agreeing = if agree { agreeing + 1 } else { 0 };
                if agreeing >= 5 {
                    break;
                }
            }
            frames[k] = found;
        }
    }
    Ok(LocateOutcome {
        frames,
        polarity,
        length_px: locator.size.length_px,
        seed_position: first,
    })
}

/// Where the walker was last trusted, on the ground.
#[derive(Debug, Clone, Copy)]
struct Track {
    ground_m: Vec2,
    time_s: f64,
    /// The walker was seen moving from this track (not only placed by an
    /// anchor or held by its looks): what the threshold detector then
    /// finds where it stood is the walker, paused.
    confirmed: bool,
    /// Motion detections in a row that continued the track.
    streak: u32,
    /// Motion detections away from the track that continue one another:
    /// where the walker may have gone, trusted after `CONFIRM_FRAMES`.
    challenger: Option<Challenger>,
}

/// A run of motion detections away from the track.
#[derive(Debug, Clone, Copy)]
struct Challenger {
    ground_m: Vec2,
    time_s: f64,
    streak: u32,
}

/// A track that jumps is trusted again after this many motion detections
/// in a row that continue it.
const CONFIRM_FRAMES: u32 = 3;

/// A motion candidate or a blob found by its looks with a confidence under
/// this is faint (a motion under 1.5 `k_noise`; the judgement's bound too).
const FAINT_CONFIDENCE: f64 = 0.5;

/// A walker's usual pace, for what continues a track, m/s (Atta: 1.7 cm/s,
/// an isopod 2.9 cm/s); the gate allows `gate_speed_m_s`.
pub(crate) const USUAL_SPEED_M_S: f64 = 0.04;

impl Track {
    fn at(locator: &Locator<'_>, anchor: Anchor) -> Self {
        Self {
            ground_m: locator
                .input
                .camera
                .pixel_to_ground(&locator.input.poses[anchor.position], anchor.pixel),
            time_s: locator.input.times_s[anchor.position],
            confirmed: false,
            streak: CONFIRM_FRAMES,
            challenger: None,
        }
    }
}

/// The walker's learned appearance: running medians of the motion
/// detections' area and contrast.
#[derive(Default)]
struct Appearance {
    areas_px: VecDeque<f64>,
    contrasts: VecDeque<f64>,
}

const APPEARANCE_MEMORY: usize = 61;

impl Appearance {
    fn learn(&mut self, area_px: f64, contrast: f64) {
        if self.areas_px.len() == APPEARANCE_MEMORY {
            self.areas_px.pop_front();
            self.contrasts.pop_front();
        }
        self.areas_px.push_back(area_px);
        self.contrasts.push_back(contrast);
    }

    fn median(values: &VecDeque<f64>) -> Option<f64> {
        if values.len() < 5 {
            return None;
        }
        let mut sorted: Vec<f64> = values.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        Some(sorted[sorted.len() / 2])
    }
}

struct Locator<'a> {
    input: &'a LocateInput<'a>,
    params: &'a DetectionParams,
    size: SizeModel,
    polarity: Polarity,
    /// Frames of the views: multiples of this.
    grid: usize,
    view_offsets: Vec<usize>,
    store: FrameCache<'a>,
    mapper: MotionMapper,
    candidates: Vec<Candidate>,
    appearance: Appearance,
    inverted: Vec<u8>,
}

impl<'a> Locator<'a> {
    fn new(input: &'a LocateInput<'a>, params: &'a DetectionParams) -> Result<Self, ReconstructError> {
        let camera = input.camera;
        let length_px = params.walker_length_mm * 1e-3 / camera.m_per_px;
        let size = SizeModel::from_length(length_px);
        let level = working_level(length_px, camera.width_px, camera.height_px);
        let fps = frame_rate(input.times_s);
        let grid = ((0.25 * fps).round() as usize).max(1);
        let mut view_offsets: Vec<usize> = params
            .view_offsets_s
            .iter()
            .map(|s| ((s * fps).round() as usize).max(1))
            .collect();
        view_offsets.sort_unstable();
        view_offsets.dedup();
        Ok(Self {
            input,
            params,
            size,
            polarity: Polarity::Dark,
            grid,
            store: FrameCache::new(
                input,
                level,
                grid,
                2 * view_offsets.last().copied().unwrap_or(1) / grid + 8,
            )?,
            view_offsets,
            mapper: MotionMapper::default(),
            candidates: Vec::new(),
            appearance: Appearance::default(),
            inverted: Vec::new(),
        })
    }

    fn frames(&self) -> usize {
        self.input.poses.len()
    }

    /// The frames seen from frame `k`: about each offset before and after,
    /// snapped to the grid so that consecutive frames share their views.
    /// Near the ends of the input, where one side runs out, longer offsets
    /// on the other side make up the number (clamping to the first or last
    /// frame would give views too close in time, the walker still in them).
    fn view_positions(&self, k: usize) -> Vec<usize> {
        let n = self.frames() as i64;
        let grid = self.grid as i64;
        let shortest = self.view_offsets[0] as i64;
        let longest = self.view_offsets.last().copied().unwrap_or(1) as i64;
        let wanted = 2 * self.view_offsets.len();
        let mut out: Vec<usize> = Vec::with_capacity(wanted);
        let add = |offset: i64, out: &mut Vec<usize>| {
            for sign in [-1i64, 1] {
                let target = k as i64 + sign * offset;
                let snapped = (target as f64 / grid as f64).round() as i64 * grid;
                if !(0..n).contains(&snapped) || 2 * (snapped - k as i64).abs() < shortest {
                    continue;
                }
                if !out.contains(&(snapped as usize)) {
                    out.push(snapped as usize);
                }
            }
        };
        for &offset in &self.view_offsets {
            add(offset as i64, &mut out);
        }
        let mut extra = longest + shortest.max(grid);
        while out.len() < wanted && extra <= 4 * longest {
            add(extra, &mut out);
            extra += shortest.max(grid);
        }
        out
    }

    /// Motion candidates of frame `k` within `rect` (the whole frame if
    /// `None`), strongest first, in `self.candidates`.
    fn motion(
        &mut self,
        k: usize,
        centre: Option<(Vec2, f64)>,
        polarities: &[Polarity],
        coarse: bool,
    ) -> Result<Option<f64>, ReconstructError> {
        self.candidates.clear();
        // Through the reader that goes frame by frame: the views' reader
        // jumps between the views' chunks.
        self.store.full(k)?;
        let current = self.store.image(k, coarse)?;
        let positions = self.view_positions(k);
        let images: Vec<Arc<LevelImage>> = positions
            .iter()
            .map(|&j| self.store.image(j, coarse))
            .collect::<Result<_, _>>()?;
        let camera = self.input.camera;
        let views: Vec<View<'_>> = positions
            .iter()
            .zip(&images)
            .map(|(&j, image)| View::new(camera, image, &self.input.poses[j], &self.input.poses[k]))
            .collect();
        let rect = match centre {
            Some((centre, half)) => match LevelRect::around(&current, centre, half) {
                Some(rect) => rect,
                None => return Ok(None),
            },
            None => LevelRect::whole(&current),
        };
        Ok(self.mapper.candidates(
            &current,
            &views,
            rect,
            polarities,
            &self.size,
            &self.params.motion,
            &mut self.candidates,
        ))
    }

    /// Whether the walker at `pixel` in frame `k` is darker or brighter
    /// than the floor around it: the mean of a disc of a quarter body
    /// length against the median of the ring one to one and a half body
    /// lengths out.
    fn polarity_at(&mut self, k: usize, pixel: Vec2) -> Result<Polarity, ReconstructError> {
        let frame = self.store.full(k)?;
        let (w, h) = (
            self.input.camera.width_px as i64,
            self.input.camera.height_px as i64,
        );
        let l = self.size.length_px;
        let (mut inner, mut count) = (0.0, 0.0);
        let mut ring = Vec::new();
        let reach = (1.5 * l).ceil() as i64;
        for dv in -reach..=reach {
            for du in -reach..=reach {
                let (u, v) = (pixel.x.round() as i64 + du, pixel.y.round() as i64 + dv);
                if u < 0 || v < 0 || u >= w || v >= h {
                    continue;
                }
                let d = ((du * du + dv * dv) as f64).sqrt();
                let value = f64::from(frame[(v * w + u) as usize]);
                if d <= (0.25 * l).max(1.0) {
                    inner += value;
                    count += 1.0;
                } else if d >= l && d <= 1.5 * l {
                    ring.push(value);
                }
            }
        }
        if count == 0.0 || ring.is_empty() {
            return Err(ReconstructError::InvalidParameter {
                name: "start pixel",
                message: format!("({}, {}) is outside frame {k}", pixel.x, pixel.y),
            });
        }
        ring.sort_by(f64::total_cmp);
        let floor = ring[ring.len() / 2];
        Ok(if inner / count <= floor {
            Polarity::Dark
        } else {
            Polarity::Bright
        })
    }

    /// Step 2 of the module documentation: the seed and the polarity.
    fn acquire(&mut self) -> Result<Option<(Anchor, Polarity)>, ReconstructError> {
        let n = self.frames();
        let fps = frame_rate(self.input.times_s);
        let step = ((0.2 * fps).round() as usize).max(1);
        let window = ((self.params.acquire_window_s * fps).round() as usize).max(5 * step);
        let polarities: &[Polarity] = match self.params.polarity {
            PolarityChoice::Auto => &[Polarity::Dark, Polarity::Bright],
            PolarityChoice::Dark => &[Polarity::Dark],
            PolarityChoice::Bright => &[Polarity::Bright],
        };
        let mut start = 0;
        while start < n {
            let end = (start + window).min(n);
            let mut layers: Vec<(usize, Vec<Candidate>)> = Vec::new();
            for k in (start..end).step_by(step) {
                // One level coarser: the walker only has to be found, not
                // measured, and the whole frame costs a quarter.
                self.motion(k, None, polarities, true)?;
                let mut found = self.candidates.clone();
                found.truncate(8);
                layers.push((k, found));
            }
            if let Some(found) = self.best_chain(&layers) {
                return Ok(Some(found));
            }
            start = end;
        }
        Ok(None)
    }

    /// The dynamic programme of step 2 over the sampled frames' candidates.
    fn best_chain(&self, layers: &[(usize, Vec<Candidate>)]) -> Option<(Anchor, Polarity)> {
        const MAX_GAP: usize = 3;
        let k_noise = self.params.motion.k_noise;
        let camera = self.input.camera;
        let ground = |k: usize, c: &Candidate| camera.pixel_to_ground(&self.input.poses[k], c.position_px);
        // (score, links, previous (layer, index)) per candidate.
        let mut best: Vec<Vec<Link>> = Vec::with_capacity(layers.len());
        for (s, (k, candidates)) in layers.iter().enumerate() {
            let mut row = Vec::with_capacity(candidates.len());
            for c in candidates {
                let own = (c.strength / k_noise).min(4.0);
                let here = ground(*k, c);
                let mut choice = (own, 1usize, None);
                for back in 1..=MAX_GAP.min(s) {
                    let (pk, previous) = &layers[s - back];
                    let dt = (self.input.times_s[*k] - self.input.times_s[*pk]).abs();
                    let reach_m = self.params.gate_speed_m_s * dt + 0.5 * self.params.walker_length_mm * 1e-3;
                    for (pi, p) in previous.iter().enumerate() {
                        if p.polarity != c.polarity || ground(*pk, p).distance(here) > reach_m {
                            continue;
                        }
                        let (score, links, _) = best[s - back][pi];
                        let total = score + own - (back - 1) as f64;
                        if total > choice.0 {
                            choice = (total, links + 1, Some((s - back, pi)));
                        }
                    }
                }
                row.push(choice);
            }
            best.push(row);
        }
        let length_m = self.params.walker_length_mm * 1e-3;
        let mut ends: Vec<(usize, usize)> = best
            .iter()
            .enumerate()
            .flat_map(|(s, row)| (0..row.len()).map(move |i| (s, i)))
            .filter(|&(s, i)| best[s][i].1 >= 5)
            .collect();
        ends.sort_by(|a, b| best[b.0][b.1].0.total_cmp(&best[a.0][a.1].0));
        for (s, i) in ends {
            let mut chain = vec![(s, i)];
            while let Some(previous) = best[chain[chain.len() - 1].0][chain[chain.len() - 1].1].2 {
                chain.push(previous);
            }
            chain.reverse();
            let (s0, i0) = chain[0];
            let origin = ground(layers[s0].0, &layers[s0].1[i0]);
            let moved = chain
                .iter()
                .map(|&(s, i)| ground(layers[s].0, &layers[s].1[i]).distance(origin))
                .fold(0.0, f64::max);
            if moved >= length_m {
                let c = layers[s0].1[i0];
                return Some((
                    Anchor {
                        position: layers[s0].0,
                        pixel: c.position_px,
                    },
                    c.polarity,
                ));
            }
        }
        None
    }

    /// Step 3 of the module documentation for frame `k`.
    fn step(&mut self, k: usize, track: &mut Track) -> Result<Option<Located>, ReconstructError> {
        if self.input.absent[k] {
            return Ok(None);
        }
        let camera = self.input.camera;
        let length_px = self.size.length_px;
        let dt = (self.input.times_s[k] - track.time_s).abs();
        let gate_px =
            (0.5 * self.params.walker_length_mm * 1e-3 + self.params.gate_speed_m_s * dt) / camera.m_per_px;
        let predicted = camera.ground_to_pixel(&self.input.poses[k], track.ground_m);
        let max_gate_px = f64::from(camera.width_px.min(camera.height_px)) / 3.0;
        let polarity = [self.polarity];
        let lost = gate_px > max_gate_px;
        let sigma = if lost {
            self.motion(k, None, &polarity, true)?
        } else {
            self.motion(k, Some((predicted, gate_px + length_px)), &polarity, false)?
        };
        let k_noise = self.params.motion.k_noise;
        if let (Some(sigma), Some(contrast)) = (sigma, Appearance::median(&self.appearance.contrasts)) {
            let faintest = self.params.min_contrast_fraction * contrast;
            self.candidates.retain(|c| c.strength * sigma >= faintest);
        }
        let chosen = if lost {
            self.candidates
                .iter()
                .find(|c| c.strength >= 1.5 * k_noise && self.area_fits(c.area_px))
                .copied()
        } else {
            self.candidates
                .iter()
                .filter(|c| c.position_px.distance(predicted) <= gate_px)
                .map(|c| {
                    (
                        c,
                        c.strength * (1.0 - 0.5 * c.position_px.distance(predicted) / gate_px),
                    )
                })
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(c, _)| *c)
        };
        if let (Some(c), Some(sigma)) = (chosen, sigma) {
            let area_ok = self.area_fits(c.area_px);
            let confidence = ((c.strength - k_noise) / k_noise).clamp(0.0, 1.0);
            if area_ok {
                self.appearance.learn(c.area_px, c.strength * sigma);
            }
            // Where a walker at a usual pace could be by now: nearer than
            // this, the candidate continues the track; further, it starts
            // or continues a challenger, which becomes the track once it
            // has held for `CONFIRM_FRAMES`. Until then the track stays
            // where it was: a blob of noise, floor or compression that
            // wins a few frames' gate beside a paused walker does not
            // carry the track away from it.
            let here_m = camera.pixel_to_ground(&self.input.poses[k], c.position_px);
            let time_s = self.input.times_s[k];
            let near = |ground_m: Vec2, since_s: f64| {
                let near_px = 0.5 * length_px + USUAL_SPEED_M_S * (time_s - since_s).abs() / camera.m_per_px;
                camera
                    .ground_to_pixel(&self.input.poses[k], ground_m)
                    .distance(c.position_px)
                    <= near_px
            };
            let continues = near(track.ground_m, track.time_s);
            let challenger = if continues || lost || !area_ok {
                None
            } else {
                let streak = match track.challenger {
                    Some(ch) if near(ch.ground_m, ch.time_s) => ch.streak + 1,
                    _ => 1,
                };
                Some(Challenger {
                    ground_m: here_m,
                    time_s,
                    streak,
                })
            };
            let promoted = challenger.is_some_and(|ch| ch.streak >= CONFIRM_FRAMES);
            if challenger.is_some() && !promoted && track.confirmed {
                track.challenger = challenger;
                let radius_px = 0.35 * length_px;
                if let Some(found) = self.appearance_at(k, predicted, radius_px)? {
                    track.time_s = time_s;
                    return Ok(Some(found));
                }
                return Ok(Some(Located {
                    position_px: c.position_px,
                    confidence,
                    axis_rad: Some(c.axis_rad),
                    evidence: Evidence::Motion,
                    area_px: Some(c.area_px),
                    doubtful: Some(Reason::AwayUnconfirmed),
                }));
            }
            let streak = if continues {
                track.streak + 1
            } else {
                challenger.map_or(1, |ch| ch.streak)
            };
            let doubtful = if lost {
                Some(Reason::Reacquired)
            } else if !area_ok {
                Some(Reason::SizeMismatch)
            } else if streak < CONFIRM_FRAMES {
                Some(Reason::AwayUnconfirmed)
            } else {
                None
            };
            if area_ok || lost {
                // A faint motion moves the track but does not renew its
                // trust: the gate keeps growing from the last clear one, so
                // a track carried on by noise in a floor that hides the
                // walker ends in a search of the whole frame.
                let faint = !lost && confidence < FAINT_CONFIDENCE;
                *track = Track {
                    ground_m: here_m,
                    time_s: if faint { track.time_s } else { time_s },
                    confirmed: doubtful.is_none(),
                    streak,
                    challenger: None,
                };
            }
            return Ok(Some(Located {
                position_px: c.position_px,
                confidence,
                axis_rad: Some(c.axis_rad),
                evidence: Evidence::Motion,
                area_px: Some(c.area_px),
                doubtful,
            }));
        }
        let reach_px = gate_px.min(1.5 * length_px) + 0.5 * length_px;
        if lost {
            // Nothing moves anywhere: the walker may have paused where it
            // was last seen, since long enough to be in its own
            // background. Taken there by its looks, unconfirmed (a spot of
            // floor may look like it) until it moves again.
            let Some(found) = self.appearance_at(k, predicted, reach_px)? else {
                return Ok(None);
            };
            *track = Track {
                ground_m: camera.pixel_to_ground(&self.input.poses[k], found.position_px),
                time_s: self.input.times_s[k],
                confirmed: false,
                streak: CONFIRM_FRAMES,
                challenger: None,
            };
            return Ok(Some(Located {
                doubtful: Some(Reason::StillUnconfirmed),
                ..found
            }));
        }
        let found = self.appearance_at(k, predicted, reach_px)?;
        let Some(found) = found else { return Ok(None) };
        let still = found.position_px.distance(predicted) <= 0.35 * length_px;
        // A faint blob where the walker stood holds the track but does not
        // renew its trust (see the faint motion above): in a floor that
        // hides the walker one is found near any prediction.
        if still && found.confidence >= FAINT_CONFIDENCE {
            track.time_s = self.input.times_s[k];
        }
        let doubtful = if !still {
            Some(Reason::StillAway)
        } else if !track.confirmed {
            Some(Reason::StillUnconfirmed)
        } else {
            None
        };
        Ok(Some(Located { doubtful, ..found }))
    }

    fn area_fits(&self, area_px: f64) -> bool {
        let ratio = self.params.max_area_ratio;
        match Appearance::median(&self.appearance.areas_px) {
            Some(median) => area_px <= median * ratio && area_px >= median / ratio,
            None => self.size.fits_area(area_px),
        }
    }

    /// The threshold detector on the pixels near `predicted`, with the
    /// walker's polarity and learned contrast.
    fn appearance_at(
        &mut self,
        k: usize,
        predicted: Vec2,
        radius_px: f64,
    ) -> Result<Option<Located>, ReconstructError> {
        let frame = self.store.full(k)?;
        let camera = self.input.camera;
        let pixels: &[u8] = match self.polarity {
            Polarity::Dark => &frame,
            Polarity::Bright => {
                self.inverted.clear();
                self.inverted.extend(frame.iter().map(|&p| 255 - p));
                &self.inverted
            }
        };
        let Some(view) = GrayView::new(camera.width_px, camera.height_px, pixels) else {
            return Ok(None);
        };
        let Some(roi) = Roi::around(
            predicted,
            radius_px + 0.5 * self.size.length_px,
            camera.width_px,
            camera.height_px,
        ) else {
            return Ok(None);
        };
        let contrast = Appearance::median(&self.appearance.contrasts).unwrap_or(20.0);
        let area = self.size.area_px;
        let params = ThresholdParams {
            mode: ThresholdMode::Otsu,
            min_area_px: (0.2 * area).max(4.0) as u32,
            max_area_px: (5.0 * area).max(16.0) as u32,
            min_contrast_level: (0.5 * contrast).clamp(6.0, 60.0),
            reach_px: ((0.5 * self.size.length_px).round() as u32).clamp(2, 16),
            ring_px: ((0.2 * self.size.length_px).round() as u32).max(3),
            ..self.params.threshold
        };
        let mut detector = ThresholdDetector::new(params)?;
        use vision::Detector;
        let found = detector
            .detect(&view, &roi, Some(predicted), Some(area))
            .filter(|d| d.position_px.distance(predicted) <= radius_px);
        Ok(found.map(|d| Located {
            position_px: d.position_px,
            confidence: d.confidence,
            axis_rad: Some(d.orientation_rad),
            evidence: Evidence::Appearance,
            area_px: Some(d.area_px),
            doubtful: None,
        }))
    }
}

/// A chain's end in the dynamic programme: its total score, its number of
/// links, and the (layer, candidate) before it.
type Link = (f64, usize, Option<(usize, usize)>);

/// Frames per second from the frame times (the median interval).
pub(crate) fn frame_rate(times_s: &[f64]) -> f64 {
    let mut steps: Vec<f64> = times_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    if steps.is_empty() {
        return 30.0;
    }
    steps.sort_by(f64::total_cmp);
    1.0 / steps[steps.len() / 2]
}

/// Frames of the input, reduced and kept while they serve as views.
struct FrameCache<'r> {
    /// Only frames on this grid (and the last) are kept: the views.
    grid: usize,
    last: usize,
    /// Frame by frame (the frame being located)...
    current: Pixels<'r>,
    /// ...and the views, which jump ahead.
    views: Pixels<'r>,
    width: usize,
    height: usize,
    level: u32,
    levels: Fifo,
    kept_levels: Option<&'r [Arc<LevelImage>]>,
    /// The same one level coarser, for whole-frame searches.
    coarse: Fifo,
    full: Option<(usize, Arc<Vec<u8>>)>,
}

/// Level images by frame position, the oldest forgotten past `capacity`
/// (the views enter in the order the frames are visited, forwards or
/// backwards, so the oldest is the one furthest behind).
struct Fifo {
    capacity: usize,
    images: HashMap<usize, Arc<LevelImage>>,
    order: VecDeque<usize>,
}

impl Fifo {
    fn new(capacity: usize) -> Self {
        Self {
            capacity,
            images: HashMap::new(),
            order: VecDeque::new(),
        }
    }

    fn get(&self, k: usize) -> Option<Arc<LevelImage>> {
        self.images.get(&k).cloned()
    }

    fn insert(&mut self, k: usize, image: Arc<LevelImage>) {
        if self.order.len() >= self.capacity {
            if let Some(old) = self.order.pop_front() {
                self.images.remove(&old);
            }
        }
        self.order.push_back(k);
        self.images.insert(k, image);
    }
}

impl<'r> FrameCache<'r> {
    fn new(
        input: &LocateInput<'r>,
        level: u32,
        grid: usize,
        capacity: usize,
    ) -> Result<Self, ReconstructError> {
        let calibration = input.store.calibration();
        Ok(Self {
            grid,
            last: input.store.frame_count().saturating_sub(1),
            current: Pixels::new(input.store, input.kept)?,
            views: Pixels::new(input.store, input.kept)?,
            width: calibration.width_px as usize,
            height: calibration.height_px as usize,
            level,
            levels: Fifo::new(capacity),
            kept_levels: input.kept_levels,
            coarse: Fifo::new(capacity),
            full: None,
        })
    }

    /// Whether frame `k` can serve as a view, and so is worth keeping.
    fn is_view(&self, k: usize) -> bool {
        k % self.grid == 0 || k == self.last
    }

    /// The pixels of frame `k` (the frame being located).
    fn full(&mut self, k: usize) -> Result<Arc<Vec<u8>>, ReconstructError> {
        if let Some((position, pixels)) = &self.full {
            if *position == k {
                return Ok(pixels.clone());
            }
        }
        let pixels = self.current.get(k)?;
        self.full = Some((k, pixels.clone()));
        Ok(pixels)
    }

    /// Frame `k` at the working level, or one coarser (where the image
    /// stays at least 32 pixels on each side).
    fn image(&mut self, k: usize, coarse: bool) -> Result<Arc<LevelImage>, ReconstructError> {
        if !coarse || (self.width.min(self.height) >> (self.level + 1)) < 32 {
            return self.level(k);
        }
        if let Some(image) = self.coarse.get(k) {
            return Ok(image);
        }
        let image = Arc::new(self.level(k)?.halved());
        if self.is_view(k) {
            self.coarse.insert(k, image.clone());
        }
        Ok(image)
    }

    /// Frame `k` reduced to the working level.
    fn level(&mut self, k: usize) -> Result<Arc<LevelImage>, ReconstructError> {
        if let Some(image) = self.kept_levels.and_then(|levels| levels.get(k)) {
            return Ok(image.clone());
        }
        if let Some(image) = self.levels.get(k) {
            return Ok(image);
        }
        let pixels = match &self.full {
            Some((position, pixels)) if *position == k => pixels.clone(),
            _ => self.views.get(k)?,
        };
        let image = Arc::new(LevelImage::from_frame(
            &pixels,
            self.width,
            self.height,
            self.level,
        ));
        if self.is_view(k) {
            self.levels.insert(k, image.clone());
        }
        Ok(image)
    }
}
