//! The offline pipeline over a recording: one parallel pass over the frames
//! (visual odometry, detection), then the sequential, cheap parts (wheel
//! odometry, fusion, corrections, composition, judgement, comparison with
//! the truth).
//!
//! Parallelism: the frames are cut into one contiguous segment per thread,
//! consecutive segments sharing one frame. Each segment runs its own
//! `VisualOdometry` from its first frame and its own detector; the segments'
//! camera paths are then chained through the shared frames. Segments cost
//! one keyframe each where they meet, nothing in accuracy (keyframes change
//! hundreds of times a run anyway). Everything else is a few operations per
//! frame.

use std::path::Path;

use geometry::{CameraModel, Pose2, Similarity2, Vec2};
use rayon::prelude::*;
use std::sync::Arc;

use recording::{Recording, TruthRecord};
use robot::EncoderReading;
use serde::{Deserialize, Serialize};
use vision::{
    pixel_motion_to_pose, ExclusionRegion, GrayView, MotionQuality, VisualOdometry, VisualOdometryParams,
};

use crate::corrections::{Correction, Corrections};
use crate::detect::DetectionParams;
pub use crate::frame_result::{FrameResult, Judgement, Measurement, Truth, WalkerFlag};
use crate::frames::FrameStore;
use crate::fusion::{fuse, FusedPose, FusionParams, VisualStep};
use crate::judge::{judge_brief, judge_fading, judge_size, judge_speed, judge_template, SizeKind, Sizes};
use crate::lead_in::judge_lead_in;
use crate::locate::{self, locate, Anchor, Evidence, LocateInput, Located};
use crate::metrics::{camera_errors, path_length, walker_errors, CameraErrors, WalkerErrors};
use crate::motion::{self, LevelImage, Polarity};
use crate::reason::Reason;
use crate::refine::RefineParams;
use crate::refine_pass::refine_all;
use crate::wheel_odometry::{camera_poses, RobotTrack};
use crate::ReconstructError;

/// Which camera trajectory puts the walker on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraSource {
    /// Robot odometry: the encoder ticks.
    Ro,
    /// Monocular visual odometry: the frames alone.
    Mvo,
    /// Both, fused step by step.
    Fused,
}

impl CameraSource {
    /// The name used in files and options (`"ro"`, `"mvo"`, `"fused"`).
    pub fn name(self) -> &'static str {
        match self {
            CameraSource::Ro => "ro",
            CameraSource::Mvo => "mvo",
            CameraSource::Fused => "fused",
        }
    }
}

/// The reconstruction's settings (a TOML file may give any subset).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReconstructParams {
    /// Which camera trajectory puts the walker on the ground.
    pub camera: CameraSource,
    /// Visual odometry between frames.
    pub vo: VisualOdometryParams,
    /// How the walker is found.
    pub detection: DetectionParams,
    /// How RO and MVO steps are weighted.
    pub fusion: FusionParams,
    /// How the walker's pixel is refined against the aligned background.
    pub refine: RefineParams,
    /// Worker threads; 0 uses every core.
    pub threads: usize,
    /// The first pass keeps every frame's pixels for the later ones when
    /// they fit in this many mebibytes (else they are read again).
    pub memory_budget_mb: u64,
}

impl ReconstructParams {
    /// Reads a TOML file of any subset of these settings (`camera`,
    /// `threads`, `[detection]`, `[vo]`, `[fusion]`, `[refine]`), the rest
    /// default; an unknown key or a bad value is an error naming the file,
    /// the line and the key.
    pub fn load(path: &Path) -> Result<Self, ReconstructError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReconstructError::Io {
            path: path.to_path_buf(),
            action: "read the configuration",
            source,
        })?;
        Self::parse(&text, path)
    }

    /// [`ReconstructParams::load`] on text already read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ReconstructError> {
        let error = |line: usize, key: String, message: String| ReconstructError::Config {
            path: path.to_path_buf(),
            line,
            key,
            message,
        };
        let spans = toml::de::DeTable::parse(text).map_err(|e| {
            let line = e.span().map_or(1, |s| config::line_of(text, s.start));
            error(line, "syntax".to_string(), e.message().trim().to_string())
        })?;
        let params: Self = toml::from_str(text).map_err(|e| {
            let offset = e.span().map_or(0, |s| s.start);
            let key = config::dotted_key_at(spans.get_ref(), offset).unwrap_or_else(|| "(file)".to_string());
            error(config::line_of(text, offset), key, e.message().trim().to_string())
        })?;
        let key_error = |key: &str, e: ReconstructError| {
            error(
                config::key_line(spans.get_ref(), text, key),
                key.to_string(),
                e.to_string(),
            )
        };
        if let Err(e) = params.detection.validate() {
            let key = match &e {
                ReconstructError::InvalidParameter { name, .. } => name.to_string(),
                _ => "detection".to_string(),
            };
            return Err(key_error(&key, e));
        }
        params.vo.validate().map_err(|e| key_error("vo", e.into()))?;
        Ok(params)
    }
}

impl Default for ReconstructParams {
    fn default() -> Self {
        Self {
            camera: CameraSource::Fused,
            vo: VisualOdometryParams::default(),
            detection: DetectionParams::default(),
            fusion: FusionParams::default(),
            refine: RefineParams::default(),
            threads: 0,
            memory_budget_mb: 2048,
        }
    }
}

/// The reconstruction's figures (`reconstruction.json`; read back by `restore`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Frames in the input.
    pub frames: usize,
    /// Frames whose walker was detected and judged plausible.
    pub detected_frames: usize,
    /// Frames whose walker was detected but is doubtful.
    pub doubtful_frames: usize,
    /// Frames placed by the corrections file.
    pub corrected_frames: usize,
    /// Frames where the walker was not found.
    pub missing_frames: usize,
    /// Frames declared not visible by the corrections file.
    pub absent_frames: usize,
    /// Frame indices a person should look at: doubtful and missing.
    pub doubtful: Vec<u64>,
    /// Frame indices where the walker was not found.
    pub missing: Vec<u64>,
    /// The camera trajectory the walker was put on the ground with.
    pub camera: CameraSource,
    /// Length of the walker's reconstructed path, metres.
    pub walker_path_m: f64,
    /// Length of the camera's path on the chosen trajectory, metres.
    pub camera_path_m: f64,
    /// Frames whose visual registration failed.
    pub mvo_failed_frames: usize,
    /// Frames whose fused step rests on RO alone.
    pub fused_ro_only_frames: usize,
    /// Frames whose walker was measured against the aligned background.
    pub refined_frames: usize,
    /// Distance of the walker's pixel from the true one, when recorded:
    /// median and 95th percentile over the detected frames, pixels.
    pub walker_pixel_error_median_px: Option<f64>,
    /// 95th percentile of that distance, pixels.
    pub walker_pixel_error_p95_px: Option<f64>,
    /// Against the truth, when the recording has it.
    pub walker: Option<WalkerErrors>,
    /// The RO camera poses against the truth.
    pub camera_ro: Option<CameraErrors>,
    /// The MVO camera poses against the truth.
    pub camera_mvo: Option<CameraErrors>,
    /// The fused camera poses against the truth.
    pub camera_fused: Option<CameraErrors>,
    /// Darker or brighter than the floor, as found (or as told).
    pub walker_polarity: Polarity,
    /// The walker's body length in the image, pixels (from its length in
    /// millimetres and the scale).
    pub walker_length_px: f64,
    /// The frame the track started from: the start pixel's, or where the
    /// walker was first seen moving.
    pub seed_frame: u64,
    /// The errors at surveyed reference points (`--reference`), when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference: Option<crate::reference::ReferenceErrors>,
    /// `reconstruct --camera all` on a recording with truth: the walker
    /// against it under each camera source (`output::write_by_source`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walker_by_camera: Option<crate::metrics::WalkerBySource>,
    /// The run's set-up as its recording's metadata says it
    /// (`recording::RunMetadata::setup`: the source, how the run started,
    /// the `[experiment]` record, the PID gains, the tracker's settings with
    /// its arena), from the frames' store (`FrameStore::setup`: a
    /// recording's, so the command line, the Python package and the demo
    /// write the same); `None` for footage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<serde_json::Value>,
}

/// A reconstructed run.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// Everything reconstructed, one entry a frame, in input order.
    pub frames: Vec<FrameResult>,
    /// The reconstruction's figures.
    pub summary: Summary,
    /// The pixel <-> ground mapping the walker was put on the ground with.
    pub camera_model: CameraModel,
}

/// Per frame, what the parallel pass measures.
#[derive(Clone)]
pub(crate) struct Measured {
    pub(crate) frame: u64,
    pub(crate) mid_time_s: f64,
    pub(crate) encoders: Vec<EncoderReading>,
    pub(crate) truth: Option<TruthRecord>,
    /// Camera pose in the segment's first frame's pixels.
    pub(crate) vo_pose_px: Similarity2,
    pub(crate) vo_ok: bool,
    pub(crate) vo_quality: MotionQuality,
}

/// The camera's trajectories and what the frames carried, from the first
/// pass: everything a reconstruction needs before the walker is looked
/// for. Kept so that a re-run with new corrections (`review`) does not
/// redo visual odometry, the expensive part.
pub struct CameraPass {
    pub(crate) measured: Vec<Measured>,
    pub(crate) kept: Option<Kept>,
    /// The `locate` level the kept level images are at.
    pub(crate) level: u32,
    pub(crate) ro: Option<Vec<Pose2>>,
    pub(crate) mvo_poses: Vec<Pose2>,
    pub(crate) fused: Vec<FusedPose>,
    pub(crate) camera_model: CameraModel,
}

impl CameraPass {
    /// Number of frames the pass measured.
    pub fn frame_count(&self) -> usize {
        self.measured.len()
    }

    /// The source's frame index of each position.
    pub fn frame_indices(&self) -> Vec<u64> {
        self.measured.iter().map(|m| m.frame).collect()
    }

    /// The pixel <-> ground mapping of the frames.
    pub fn camera_model(&self) -> &CameraModel {
        &self.camera_model
    }
}

/// Reconstructs the frames of `store` (a recording, or footage read
/// directly). `progress` is called with the number of frames
/// just finished, from any thread.
pub fn reconstruct(
    store: &dyn FrameStore,
    params: &ReconstructParams,
    corrections: &Corrections,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Reconstruction, ReconstructError> {
    let pass = camera_pass(store, params, progress)?;
    reconstruct_with(store, &pass, params, corrections, progress)
}

/// The bytes the first pass keeps of `frames` frames of `width_px` x
/// `height_px` at `m_per_px` for the later passes (each frame's pixels and
/// its level image at `locate`'s working level, which the first pass makes
/// in parallel), or 0 when they do not fit `memory_budget_mb` and the
/// later passes read the frames again: what a reconstruction holds beyond
/// its per-frame results, for an estimate of its memory before it starts.
pub fn kept_bytes(
    params: &ReconstructParams,
    frames: usize,
    width_px: u32,
    height_px: u32,
    m_per_px: f64,
) -> u64 {
    let level = motion::working_level(params.detection.length_px(m_per_px), width_px, height_px);
    let level_bytes = 4 * u64::from(width_px >> level) * u64::from(height_px >> level);
    let frame_bytes = u64::from(width_px) * u64::from(height_px) + level_bytes;
    let bytes = (frames as u64).saturating_mul(frame_bytes);
    if bytes <= params.memory_budget_mb.saturating_mul(1 << 20) {
        bytes
    } else {
        0
    }
}

/// The first pass over `store`: visual odometry, wheel odometry, fusion.
pub fn camera_pass(
    store: &dyn FrameStore,
    params: &ReconstructParams,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<CameraPass, ReconstructError> {
    params.detection.validate()?;
    params.vo.validate()?;
    let path = store.path();
    let frames = store.frame_count();
    if frames == 0 {
        return Err(ReconstructError::NoFrames {
            path: path.to_path_buf(),
        });
    }
    let calibration = store.calibration();
    let camera_model = calibration.camera();
    // Later passes read the pixels from memory when they fit the budget.
    let level = motion::working_level(
        params.detection.length_px(calibration.m_per_px),
        calibration.width_px,
        calibration.height_px,
    );
    let keep = kept_bytes(
        params,
        frames,
        calibration.width_px,
        calibration.height_px,
        calibration.m_per_px,
    ) > 0;
    let threads = match params.threads {
        0 => rayon::current_num_threads(),
        n => n,
    };
    let segments = segments(frames);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ReconstructError::InvalidParameter {
            name: "threads",
            message: e.to_string(),
        })?;
    let measured: Vec<Segment> = pool.install(|| {
        segments
            .par_iter()
            .map(|&(first, last)| {
                measure_segment(store, params, first, last, keep.then_some(level), progress)
            })
            .collect::<Result<_, _>>()
    })?;
    let (measured, kept) = stitch(measured);
    let kept = keep.then_some(kept);

    let times: Vec<f64> = measured.iter().map(|m| m.mid_time_s).collect();
    let readings: Vec<EncoderReading> = measured.iter().flat_map(|m| m.encoders.iter().copied()).collect();
    let ro = if readings.is_empty() || calibration.wheel_radius_m <= 0.0 {
        None
    } else {
        let track = RobotTrack::integrate(&readings, calibration.drive(), calibration.counter_bits);
        camera_poses(&track, &times, calibration.mount())
    };
    let mvo_poses: Vec<Pose2> = measured
        .iter()
        .map(|m| pixel_motion_to_pose(&camera_model, &m.vo_pose_px))
        .collect();
    let visual_steps: Vec<Option<VisualStep>> = (0..measured.len())
        .map(|k| {
            let ok = k > 0 && measured[k].vo_ok && measured[k - 1].vo_ok;
            ok.then(|| VisualStep {
                step: mvo_poses[k - 1].between(&mvo_poses[k]),
                sigma_position_m: measured[k].vo_quality.sigma_position_px * camera_model.m_per_px,
                sigma_angle_rad: measured[k].vo_quality.sigma_angle_rad,
            })
        })
        .collect();
    let fused = fuse(
        ro.as_deref(),
        &visual_steps,
        camera_model.m_per_px,
        &params.fusion,
    );
    Ok(CameraPass {
        measured,
        kept,
        level,
        ro,
        mvo_poses,
        fused,
        camera_model,
    })
}

/// The passes after the first, on a [`CameraPass`] of the same `store`:
/// the walker located (from the corrections), refined, put on the ground
/// and judged. `params`' camera-pass settings (`vo`, `fusion`) are those
/// the pass was made with.
pub fn reconstruct_with(
    store: &dyn FrameStore,
    pass: &CameraPass,
    params: &ReconstructParams,
    corrections: &Corrections,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Reconstruction, ReconstructError> {
    params.detection.validate()?;
    let path = store.path();
    let CameraPass {
        measured,
        kept,
        level,
        ro,
        mvo_poses,
        fused,
        camera_model,
    } = pass;
    let camera_model = *camera_model;
    if measured.len() != store.frame_count() {
        return Err(ReconstructError::InvalidParameter {
            name: "camera pass",
            message: format!(
                "made from {} frames, {} has {}",
                measured.len(),
                path.display(),
                store.frame_count()
            ),
        });
    }
    if ro.is_none() && params.camera == CameraSource::Ro {
        return Err(ReconstructError::MissingData {
            path: path.to_path_buf(),
            camera: "ro",
            needs: "encoder readings and the wheels' calibration",
        });
    }
    let frame_indices: Vec<u64> = measured.iter().map(|m| m.frame).collect();
    corrections.check(&frame_indices, camera_model.width_px, camera_model.height_px)?;
    let times: Vec<f64> = measured.iter().map(|m| m.mid_time_s).collect();
    let threads = match params.threads {
        0 => rayon::current_num_threads(),
        n => n,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ReconstructError::InvalidParameter {
            name: "threads",
            message: e.to_string(),
        })?;
    // Level images made for another walker length are of no use.
    let level_now = motion::working_level(
        params.detection.length_px(camera_model.m_per_px),
        camera_model.width_px,
        camera_model.height_px,
    );
    let kept_levels = kept
        .as_ref()
        .filter(|_| *level == level_now)
        .map(|k| &k.levels[..]);

    let poses: Vec<Pose2> = (0..measured.len())
        .map(|k| match params.camera {
            CameraSource::Ro => ro.as_ref().map_or(fused[k].pose, |ro| ro[k]),
            CameraSource::Mvo => mvo_poses[k],
            CameraSource::Fused => fused[k].pose,
        })
        .collect();
    let anchors = anchors(
        path,
        &camera_model,
        &params.detection,
        corrections,
        &frame_indices,
    )?;
    let absent: Vec<bool> = frame_indices
        .iter()
        .map(|f| matches!(corrections.by_frame.get(f), Some(Correction::Absent)))
        .collect();
    // In the pool: whole-frame motion maps split their rows over its threads.
    let located = pool.install(|| {
        locate(
            &LocateInput {
                store,
                kept: kept.as_ref().map(|k| &k.pixels[..]),
                kept_levels,
                camera: &camera_model,
                poses: &poses,
                times_s: &times,
                anchors: &anchors,
                absent: &absent,
            },
            &params.detection,
        )
    })?;

    let t0 = times[0];
    let mut results: Vec<FrameResult> = measured
        .iter()
        .enumerate()
        .map(|(position, m)| {
            let found: Option<Located> = located.frames[position];
            let (walker_px, confidence, flag, reason) = match (corrections.by_frame.get(&m.frame), found) {
                (Some(Correction::At(p)), _) => (Some(*p), 1.0, WalkerFlag::Corrected, None),
                (Some(Correction::Absent), _) => (None, 0.0, WalkerFlag::Absent, None),
                (None, Some(l)) => {
                    let flag = if l.doubtful.is_some() {
                        WalkerFlag::Doubtful
                    } else {
                        WalkerFlag::Detected
                    };
                    (Some(l.position_px), l.confidence, flag, l.doubtful)
                }
                (None, None) => (None, 0.0, WalkerFlag::Missing, Some(Reason::NoWalkerFound)),
            };
            let axis_px_rad = match flag {
                WalkerFlag::Detected | WalkerFlag::Doubtful => found.and_then(|l| l.axis_rad),
                _ => None,
            };
            FrameResult {
                position,
                frame: m.frame,
                time_s: m.mid_time_s - t0,
                measured: Measurement {
                    walker_px,
                    axis_px_rad,
                    ..Measurement::camera_only(
                        ro.as_ref().map(|ro| ro[position]),
                        mvo_poses[position],
                        m.vo_ok,
                        m.vo_quality,
                        fused[position],
                    )
                },
                judged: Judgement {
                    flag,
                    reason,
                    confidence,
                },
                truth: Truth {
                    walker_px: m.truth.map(|t| t.walker_px()),
                    ..Truth::default()
                },
            }
        })
        .collect();
    // The walker's area as each frame's detection measured it, for the
    // size judgement.
    let mut sizes: Vec<Option<Sizes>> = located
        .frames
        .iter()
        .map(|l| {
            l.and_then(|l| {
                let kind = match l.evidence {
                    Evidence::Motion => SizeKind::Motion,
                    Evidence::Appearance => SizeKind::Appearance,
                };
                l.area_px.map(|a| Sizes {
                    found: (kind, a),
                    refined_px: None,
                    refined_length_px: None,
                    refined_shape: None,
                })
            })
        })
        .collect();
    compose(&mut results, params.camera, &camera_model);
    if params.refine.enabled {
        let refined = pool.install(|| {
            refine_all(
                store,
                kept.as_ref().map(|k| &k.pixels[..]),
                &results,
                located.length_px,
                located.polarity,
                params,
                &camera_model,
                threads,
                progress,
            )
        })?;
        for (k, refined) in refined {
            results[k].measured.walker_px = Some(refined.position_px);
            results[k].measured.refined = true;
            if let Some(sizes) = &mut sizes[k] {
                sizes.refined_px = Some(refined.area_px);
                sizes.refined_length_px = Some(refined.length_px);
                sizes.refined_shape = refined.shape;
            }
        }
        compose(&mut results, params.camera, &camera_model);
    }
    judge_size(
        &mut results,
        &sizes,
        params.detection.min_area_fraction,
        params.detection.max_area_ratio,
        params.detection.min_length_fraction,
    );
    judge_fading(&mut results, &sizes);
    judge_template(&mut results, &sizes, params.detection.min_template_score);
    judge_speed(&mut results, params.detection.max_speed_m_s);
    let fps = locate::frame_rate(&times);
    judge_brief(&mut results, fps);
    let length_m = located.length_px * camera_model.m_per_px;
    if judge_lead_in(&mut results, located.seed_position, fps, length_m) > 0 {
        // The origin is the walker's first position: it moved.
        compose(&mut results, params.camera, &camera_model);
    }
    orient(&mut results, params.camera);
    add_truth(&mut results, measured);

    let mut summary = summarise(&results, params.camera);
    summary.walker_polarity = located.polarity;
    summary.walker_length_px = located.length_px;
    summary.seed_frame = results[located.seed_position].frame;
    summary.run = store.setup();
    Ok(Reconstruction {
        frames: results,
        summary,
        camera_model,
    })
}

/// The pixels the walker is known at, by frame position: the start pixel
/// (if given) and every correction that places it.
fn anchors(
    path: &Path,
    camera: &CameraModel,
    detection: &DetectionParams,
    corrections: &Corrections,
    frame_indices: &[u64],
) -> Result<Vec<Anchor>, ReconstructError> {
    let position_of = |frame: u64| frame_indices.iter().position(|&f| f == frame);
    let mut anchors: Vec<Anchor> = corrections
        .by_frame
        .iter()
        .filter_map(|(frame, c)| match c {
            Correction::At(pixel) => position_of(*frame).map(|position| Anchor {
                position,
                pixel: *pixel,
            }),
            Correction::Absent => None,
        })
        .collect();
    if let Some([u, v]) = detection.start_pixel {
        let calibration = camera;
        if !(u >= 0.0
            && v >= 0.0
            && u <= f64::from(calibration.width_px) - 1.0
            && v <= f64::from(calibration.height_px) - 1.0)
        {
            return Err(ReconstructError::StartPixelOutside {
                path: path.to_path_buf(),
                u_px: u,
                v_px: v,
                width_px: calibration.width_px,
                height_px: calibration.height_px,
            });
        }
        let position = position_of(detection.start_frame).ok_or_else(|| ReconstructError::NoStartFrame {
            path: path.to_path_buf(),
            frame: detection.start_frame,
            first: frame_indices.first().copied().unwrap_or(0),
            last: frame_indices.last().copied().unwrap_or(0),
        })?;
        if !anchors.iter().any(|a| a.position == position) {
            anchors.push(Anchor {
                position,
                pixel: Vec2::new(u, v),
            });
        }
    }
    anchors.sort_by_key(|a| a.position);
    Ok(anchors)
}

/// Frames per segment of visual odometry, at least. Fixed rather than one
/// segment per thread: each segment starts its own keyframe chain, so the
/// segmentation decides the poses, and the output's bytes must not depend on
/// `--threads`; a few hundred frames keep the stitches rare and still give
/// every thread work on a long recording.
const SEGMENT_FRAMES: usize = 300;

/// Contiguous segments `(first, last)` (inclusive, sharing their ends),
/// `SEGMENT_FRAMES` to twice that long (a shorter input is one segment),
/// the same whatever the number of threads that runs them.
fn segments(frames: usize) -> Vec<(usize, usize)> {
    let last = frames.saturating_sub(1);
    let count = (last / SEGMENT_FRAMES).max(1);
    (0..count)
        .map(|i| (i * last / count, ((i + 1) * last / count).max(i * last / count)))
        .collect()
}

/// What the first pass keeps of each frame for the later ones, within
/// `memory_budget_mb`: its pixels and its level image for `locate`.
#[derive(Default)]
pub(crate) struct Kept {
    pub(crate) pixels: Vec<Arc<Vec<u8>>>,
    pub(crate) levels: Vec<Arc<LevelImage>>,
}

/// A segment's measurements, and what it kept.
type Segment = (Vec<Measured>, Kept);

/// Runs visual odometry over frames `first..=last`.
fn measure_segment(
    store: &dyn FrameStore,
    params: &ReconstructParams,
    first: usize,
    last: usize,
    keep_at_level: Option<u32>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Segment, ReconstructError> {
    let calibration = store.calibration();
    let (width, height) = (calibration.width_px, calibration.height_px);
    let mut vo = VisualOdometry::new(params.vo.clone(), width, height)?;
    let mut reader = store.reader()?;
    let mut out = Vec::with_capacity(last - first + 1);
    let mut kept = Kept::default();
    // The walker is not known yet; where the real-time tracker saw it, its
    // pixels are kept out of the floor's features. Elsewhere RANSAC
    // rejects it: it is a few features among hundreds.
    let mask_radius_px = 2.0 * params.detection.length_px(calibration.m_per_px);
    for position in first..=last {
        let recorded = reader.frame(position)?;
        let frame = &recorded.frame;
        if (frame.width_px, frame.height_px) != (width, height) {
            return Err(ReconstructError::FrameSize {
                path: store.path().to_path_buf(),
                position,
                width_px: frame.width_px,
                height_px: frame.height_px,
                want_width_px: width,
                want_height_px: height,
            });
        }
        let view =
            GrayView::new(width, height, &frame.pixels).ok_or_else(|| ReconstructError::FrameSize {
                path: store.path().to_path_buf(),
                position,
                width_px: width,
                height_px: height,
                want_width_px: width,
                want_height_px: height,
            })?;
        let realtime = recorded
            .tracker
            .as_ref()
            .and_then(|t| t.detection)
            .map(|d| Vec2::new(d.u_px, d.v_px));
        let mask = realtime.map(|centre_px| ExclusionRegion::Circle {
            centre_px,
            radius_px: mask_radius_px,
        });
        let step = vo.process(&view, mask.as_ref(), None)?;
        out.push(Measured {
            frame: frame.index,
            mid_time_s: frame.mid_exposure_s(),
            encoders: recorded.encoders,
            truth: recorded.truth,
            vo_pose_px: step.pose_px,
            vo_ok: step.is_ok(),
            vo_quality: step.quality,
        });
        if let Some(level) = keep_at_level {
            kept.levels.push(Arc::new(LevelImage::from_frame(
                &recorded.frame.pixels,
                width as usize,
                height as usize,
                level,
            )));
            kept.pixels.push(Arc::new(recorded.frame.pixels));
        }
        progress(if position == first && first > 0 { 0 } else { 1 });
    }
    Ok((out, kept))
}

/// Chains the segments' visual poses through their shared frames and drops
/// the duplicates (of the kept pixels too).
fn stitch(segments: Vec<Segment>) -> Segment {
    let mut all: Vec<Measured> = Vec::new();
    let mut all_kept = Kept::default();
    for (mut segment, mut kept) in segments {
        if !all.is_empty() && !kept.pixels.is_empty() {
            kept.pixels.remove(0);
            kept.levels.remove(0);
        }
        all_kept.pixels.extend(kept.pixels);
        all_kept.levels.extend(kept.levels);
        if let Some(shared) = all.last() {
            let link = shared.vo_pose_px;
            for m in &mut segment {
                m.vo_pose_px = link.compose(&m.vo_pose_px);
            }
            // The shared frame: keep the earlier segment's measurement, but
            // its visual odometry is fine in both.
            segment.remove(0);
        }
        all.extend(segment);
    }
    (all, all_kept)
}

/// The walker on the ground from its pixels and the camera poses (relative
/// to the first frame's camera): `ground_k = camera_k ∘ local(pixel_k)`,
/// then shifted so the first position is the origin. Frames without a
/// pixel stay `None`. The axes are the first camera's: x along its image
/// columns, y against its rows (docs/design.md §4, yupi's convention).
pub fn walker_on_ground(camera: &CameraModel, poses: &[Pose2], pixels: &[Option<Vec2>]) -> Vec<Option<Vec2>> {
    let mut origin: Option<Vec2> = None;
    poses
        .iter()
        .zip(pixels)
        .map(|(pose, pixel)| {
            let ground = camera.pixel_to_ground(pose, (*pixel)?);
            Some(ground - *origin.get_or_insert(ground))
        })
        .collect()
}

/// Puts each positioned walker on the ground with the chosen camera.
fn compose(results: &mut [FrameResult], source: CameraSource, camera: &CameraModel) {
    let poses: Vec<Pose2> = results.iter().map(|r| chosen_camera(r, source)).collect();
    let pixels: Vec<Option<Vec2>> = results.iter().map(|r| r.measured.walker_px).collect();
    for (r, walker) in results.iter_mut().zip(walker_on_ground(camera, &poses, &pixels)) {
        r.measured.walker_m = walker;
    }
}

pub(crate) fn chosen_camera(r: &FrameResult, source: CameraSource) -> Pose2 {
    match source {
        CameraSource::Ro => r.measured.camera_ro.unwrap_or(r.measured.camera_fused.pose),
        CameraSource::Mvo => r.measured.camera_mvo,
        CameraSource::Fused => r.measured.camera_fused.pose,
    }
}

/// Turns each body axis into a heading: on the ground the axis is
/// `camera θ - axis_px` (rows run against y), modulo π; of its two
/// directions the one closer to the walker's motion over the surrounding
/// `HALF_WINDOW` frames on each side, or, when the walker barely moves, the
/// one closer to the previous heading.
fn orient(results: &mut [FrameResult], source: CameraSource) {
    const HALF_WINDOW: usize = 5;
    // Less motion than this over the window says nothing of direction.
    const MIN_MOTION_M: f64 = 0.5e-3;
    let mut previous: Option<f64> = None;
    for k in 0..results.len() {
        let Some(axis_px) = results[k].measured.axis_px_rad else {
            continue;
        };
        let axis = geometry::wrap_angle(chosen_camera(&results[k], source).theta - axis_px);
        let before = results[k.saturating_sub(HALF_WINDOW)..k]
            .iter()
            .find_map(|r| r.measured.walker_m);
        let after = results[k + 1..(k + 1 + HALF_WINDOW).min(results.len())]
            .iter()
            .rev()
            .find_map(|r| r.measured.walker_m);
        let motion = match (before, after, results[k].measured.walker_m) {
            (Some(a), Some(b), _) => Some(b - a),
            (Some(a), None, Some(here)) => Some(here - a),
            (None, Some(b), Some(here)) => Some(b - here),
            _ => None,
        };
        let reference = motion
            .filter(|m| m.norm() >= MIN_MOTION_M)
            .map(|m| m.y.atan2(m.x))
            .or(previous);
        let heading = match reference {
            Some(r) if geometry::wrap_angle(axis - r).abs() > std::f64::consts::FRAC_PI_2 => {
                geometry::wrap_angle(axis + std::f64::consts::PI)
            }
            _ => axis,
        };
        results[k].measured.heading_rad = Some(heading);
        previous = Some(heading);
    }
}

/// The truth in the reconstruction's frame: relative to the first frame's
/// true camera, the walker's origin at its true position in the first
/// positioned frame.
pub(crate) fn add_truth(results: &mut [FrameResult], measured: &[Measured]) {
    let Some(first_camera) = measured
        .first()
        .and_then(|m| m.truth)
        .map(|t| Pose2::from(t.camera))
    else {
        return;
    };
    let inverse = first_camera.inverse();
    let origin_position = results.iter().position(|r| r.measured.walker_m.is_some());
    let origin = origin_position
        .and_then(|p| measured[p].truth)
        .map(|t| inverse.transform_point(Vec2::new(t.walker.x, t.walker.y)));
    for (r, m) in results.iter_mut().zip(measured) {
        let Some(truth) = m.truth else { continue };
        r.truth.camera = Some(inverse.compose(&Pose2::from(truth.camera)));
        r.truth.heading_rad = Some(geometry::wrap_angle(truth.walker.theta - first_camera.theta));
        r.truth.moving = Some(truth.walker_moving);
        if let Some(origin) = origin {
            r.truth.walker_m =
                Some(inverse.transform_point(Vec2::new(truth.walker.x, truth.walker.y)) - origin);
        }
    }
}

fn summarise(results: &[FrameResult], camera: CameraSource) -> Summary {
    let count = |flag: WalkerFlag| results.iter().filter(|r| r.judged.flag == flag).count();
    let has_truth = results.iter().all(|r| r.truth.camera.is_some());
    let errors = |pick: &dyn Fn(&FrameResult) -> Option<Pose2>| {
        if !has_truth {
            return None;
        }
        let pairs: Option<Vec<(Pose2, Pose2)>> = results
            .iter()
            .map(|r| Some((pick(r)?, r.truth.camera?)))
            .collect();
        pairs.map(|pairs| camera_errors(&pairs))
    };
    Summary {
        frames: results.len(),
        detected_frames: results
            .iter()
            .filter(|r| matches!(r.judged.flag, WalkerFlag::Detected | WalkerFlag::Doubtful))
            .count(),
        doubtful_frames: count(WalkerFlag::Doubtful),
        corrected_frames: count(WalkerFlag::Corrected),
        missing_frames: count(WalkerFlag::Missing),
        absent_frames: count(WalkerFlag::Absent),
        doubtful: results
            .iter()
            .filter(|r| matches!(r.judged.flag, WalkerFlag::Doubtful | WalkerFlag::Missing))
            .map(|r| r.frame)
            .collect(),
        missing: results
            .iter()
            .filter(|r| r.judged.flag == WalkerFlag::Missing)
            .map(|r| r.frame)
            .collect(),
        camera,
        walker_path_m: path_length(results.iter().filter_map(|r| r.measured.walker_m)),
        camera_path_m: path_length(results.iter().map(|r| chosen_camera(r, camera).translation())),
        mvo_failed_frames: results.iter().filter(|r| !r.measured.mvo_ok).count(),
        refined_frames: results.iter().filter(|r| r.measured.refined).count(),
        walker_pixel_error_median_px: pixel_error(results, 0.5),
        walker_pixel_error_p95_px: pixel_error(results, 0.95),
        fused_ro_only_frames: results
            .iter()
            .filter(|r| r.measured.camera_fused.source == crate::fusion::StepSource::Ro)
            .count(),
        walker: has_truth.then(|| walker_errors(results)).flatten(),
        camera_ro: errors(&|r| r.measured.camera_ro),
        camera_mvo: errors(&|r| Some(r.measured.camera_mvo)),
        camera_fused: errors(&|r| Some(r.measured.camera_fused.pose)),
        walker_polarity: Polarity::Dark,
        walker_length_px: 0.0,
        seed_frame: 0,
        reference: None,
        walker_by_camera: None,
        run: None,
    }
}

/// A quantile of the detected frames' pixel errors against the truth.
fn pixel_error(results: &[FrameResult], quantile: f64) -> Option<f64> {
    let mut errors: Vec<f64> = results
        .iter()
        .filter(|r| matches!(r.judged.flag, WalkerFlag::Detected | WalkerFlag::Doubtful))
        .filter_map(|r| Some(r.measured.walker_px?.distance(r.truth.walker_px?)))
        .collect();
    if errors.is_empty() {
        return None;
    }
    errors.sort_by(f64::total_cmp);
    Some(errors[((errors.len() - 1) as f64 * quantile).round() as usize])
}

/// Opens the recording at `path` and reconstructs it.
pub fn reconstruct_file(
    path: &Path,
    params: &ReconstructParams,
    corrections: &Corrections,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Reconstruction, ReconstructError> {
    // Verified: a damaged chunk costs its own frames (missing, as dropped
    // frames are), not the whole reconstruction.
    let recording = Recording::open_verified(path)?;
    reconstruct(&recording, params, corrections, progress)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_cover_every_frame_and_share_their_ends() {
        for frames in [1, 59, 121, 600, 601, 899, 18_000] {
            let s = segments(frames);
            assert_eq!(s.first().unwrap().0, 0);
            assert_eq!(s.last().unwrap().1, frames - 1);
            for pair in s.windows(2) {
                assert_eq!(pair[0].1, pair[1].0);
            }
            if s.len() > 1 {
                assert!(s
                    .iter()
                    .all(|&(a, b)| b - a >= SEGMENT_FRAMES && b - a < 2 * SEGMENT_FRAMES));
            }
        }
        assert_eq!(segments(18_000).len(), 59);
    }
}
