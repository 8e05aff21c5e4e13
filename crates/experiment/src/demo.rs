//! The demo: one whole simulated experiment, end to end, and the one-page
//! report a biologist reads (`walkertrack demo`). The closed loop tracks
//! and records the ant; the recording is reconstructed (the walker put on
//! the ground with wheel odometry, visual odometry and both fused); the
//! fused trajectory is analysed; the figures, the floor's mosaic
//! (`mosaic.png`, as `walkertrack report` makes it) and `report.html` are
//! written.

use std::path::{Path, PathBuf};

use analysis::{plot, AnalysisParams, Report};
use geometry::{Pose2, Vec2};
use reconstruct::mosaic::{self, MosaicParams};
use reconstruct::{output, CameraSource, FrameStore, Reconstruction};
use serde::Serialize;

use crate::output::write_json;
use crate::progress::Progress;
use crate::report::Page;
use crate::track::{points, track, trajectory, BySource, TrackOptions, Tracked};
use crate::{ExperimentError, PipelineError, Stop, RECORDING_FILE};

/// The demo's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoParams {
    /// A scenario preset name (or `replay:FILE`).
    pub scenario: String,
    /// Seed of every random draw of the run (walker, noise), so a demo repeats exactly.
    pub seed: u64,
    /// Simulated seconds: five minutes, about 5 m of track and a gamma
    /// fitted over two decades of lag, done in about 25 s (release, two
    /// cores) with a 1.5 GB recording; 600 s is the paper's whole run.
    pub duration_s: f64,
    /// Turns are measured between steps of this length (m), so that pixel
    /// jitter and pauses make no turns: half an ant's body.
    pub turn_step_m: f64,
    /// Reconstruction threads; 0: every core.
    pub threads: usize,
    /// Replace the output folder's earlier run if there is one (else refused).
    pub overwrite: bool,
    /// Ends the run early, cleanly (Ctrl-C, SIGTERM).
    pub stop: Stop,
}

impl Default for DemoParams {
    fn default() -> Self {
        Self {
            scenario: "atta".to_string(),
            seed: 1,
            duration_s: 300.0,
            turn_step_m: 0.005,
            threads: 0,
            overwrite: false,
            stop: Stop::new(),
        }
    }
}

/// The demo's figures (`demo.json`).
#[derive(Debug, Clone, Serialize)]
pub struct DemoSummary {
    /// The scenario preset (or `replay:FILE`) the demo ran.
    pub scenario: String,
    /// The walker model of the scenario.
    pub walker_model: String,
    /// The run's seed.
    pub seed: u64,
    /// `walkertrack` version that ran it.
    pub software_version: String,
    /// Simulated seconds.
    pub duration_s: f64,
    /// Camera frame rate, frames per second.
    pub fps: f64,
    /// Frames recorded.
    pub frames: u64,
    /// Frames where the walker was out of view or the tracker did not see it.
    pub lost_frames: u64,
    /// Frames the reconstruction found no walker in.
    pub missing_frames: usize,
    /// Frames the reconstruction flagged doubtful.
    pub doubtful_frames: usize,
    /// The true walker's path, metres.
    pub walker_path_m: f64,
    /// The reconstructed (fused) walker's path, metres.
    pub reconstructed_path_m: f64,
    /// Straight-line distance from the reconstructed walker's first position to its last, metres.
    pub net_displacement_m: f64,
    /// The true robot's path, metres.
    pub robot_path_m: f64,
    /// Largest distance of the true walker from the frame's centre, pixels.
    pub max_offcentre_px: f64,
    /// Walker RMS error against the truth, metres.
    pub ate_m: BySource,
    /// Camera drift against the truth: final position error over the true path, percent, per camera source.
    pub camera_drift_percent: BySource,
    /// MSD exponent of the reconstructed (fused) walker: `<r²> ∝ t^gamma`.
    pub gamma: f64,
    /// Standard error of `gamma`.
    pub gamma_stderr: f64,
    /// The diffusion regime `gamma` falls in (`normal`, `super-diffusive`, ...).
    pub regime: String,
    /// Lags the MSD was fitted over, seconds.
    pub gamma_lag_range_s: [f64; 2],
    /// Gamma of the true trajectory, same analysis.
    pub gamma_true: f64,
    /// The reconstructed walker's mean speed, m/s.
    pub speed_mean_m_s: f64,
    /// Step length the turns were measured between, metres.
    pub turn_step_m: f64,
    /// Turns measured.
    pub turns: usize,
    /// Arithmetic mean of the signed turn angles, radians (positive counter-clockwise).
    pub mean_turn_rad: f64,
    /// `left / (left + right)` of the turns; 0.5 is balanced.
    pub left_fraction: f64,
    /// Exact two-sided sign test of left turns against right.
    pub turn_sign_test_p: f64,
}

/// Runs the demo into `out` and returns its figures. Writes the run's
/// files (`recording.mcap`, `log.csv`, the reconstruction's four files,
/// `analysis.json`, `demo.json`), `figures/`, `mosaic.png` and
/// `report.html`. The tracking and the reconstruction are told to
/// `progress`.
pub fn demo(params: &DemoParams, out: &Path, progress: &dyn Progress) -> Result<DemoSummary, PipelineError> {
    let mut scenario = sim::Scenario::named(&params.scenario)?;
    scenario.seed = params.seed;
    scenario.duration_s = params.duration_s;
    scenario.validate()?;
    let tracker = crate::tracker_params(&scenario, None)?;
    let options = TrackOptions {
        overwrite: params.overwrite,
        threads: params.threads,
        stop: params.stop.clone(),
    };
    let tracked = track(&scenario, &tracker, out, &options, progress)?;
    let r = &tracked.reconstruction;
    output::write_all(r, out, &scenario.name)?;

    let analysis_params = AnalysisParams {
        turn_step_m: Some(params.turn_step_m),
        ..AnalysisParams::default()
    };
    let fused = trajectory("reconstructed", &r.frames, &tracked.walker.fused)?;
    let report = analysis::analyze(std::slice::from_ref(&fused), &analysis_params)?;
    let truth = trajectory("truth", &r.frames, &tracked.truth)?;
    let truth_report = analysis::analyze(std::slice::from_ref(&truth), &analysis_params)?;
    // As `walkertrack analyze` of the trajectory.csv just written would.
    let runs: Vec<serde_json::Value> = analysis::io::run_of(&out.join(reconstruct::output::TRAJECTORY_CSV))
        .into_iter()
        .collect();
    write_json(
        &out.join("analysis.json"),
        &analysis::report::AnalysisFile {
            report: &report,
            runs: &runs,
        },
    )?;

    let sim = &tracked.simulation;
    let summary = DemoSummary {
        scenario: scenario.name.clone(),
        walker_model: scenario.walker.model_name().to_string(),
        seed: scenario.seed,
        software_version: env!("CARGO_PKG_VERSION").to_string(),
        duration_s: scenario.duration_s,
        fps: scenario.fps,
        frames: sim.frames,
        lost_frames: sim.lost_frames,
        missing_frames: r.summary.missing_frames,
        doubtful_frames: r.summary.doubtful_frames,
        walker_path_m: sim.walker_path_m,
        reconstructed_path_m: r.summary.walker_path_m,
        net_displacement_m: report.net_displacement_m,
        robot_path_m: sim.robot_path_m,
        max_offcentre_px: sim.max_offcentre_px,
        ate_m: tracked.ate_m,
        camera_drift_percent: tracked.drift_percent,
        gamma: report.gamma,
        gamma_stderr: report.gamma_stderr,
        regime: report.regime.label().to_string(),
        gamma_lag_range_s: report.gamma_fit.lag_range_s,
        gamma_true: truth_report.gamma,
        speed_mean_m_s: report.speed_mean_m_s,
        turn_step_m: params.turn_step_m,
        turns: report.turn_symmetry.n,
        mean_turn_rad: report.mean_turn_rad,
        left_fraction: report.turn_symmetry.left_fraction,
        turn_sign_test_p: report.turn_symmetry.sign_test_p,
    };
    write_json(&out.join("demo.json"), &summary)?;
    let figures = demo_figures(&out.join("figures"), &tracked, &report, &truth_report)?;
    let mosaic_png = demo_mosaic(out, r)?;
    demo_page(&summary, &figures, &mosaic_png, r.summary.run.as_ref())?.write(&out.join("report.html"))?;
    Ok(summary)
}

/// The name of the floor's mosaic in the output folder (as `walkertrack
/// review` and `walkertrack report` name it).
pub const MOSAIC_FILE: &str = "mosaic.png";

/// `out/mosaic.png`: the frames of the recording pasted by the chosen
/// camera trajectory, the walker's path over them (`reconstruct::mosaic`,
/// as `walkertrack report` draws it); its PNG bytes, for the report. Only
/// the frames the camera moved a quarter view between are read again: a
/// second or two on top of the run.
fn demo_mosaic(out: &Path, r: &Reconstruction) -> Result<Vec<u8>, PipelineError> {
    let poses: Vec<Pose2> = r
        .frames
        .iter()
        .map(|f| match r.summary.camera {
            CameraSource::Ro => f.measured.camera_ro.unwrap_or(f.measured.camera_fused.pose),
            CameraSource::Mvo => f.measured.camera_mvo,
            CameraSource::Fused => f.measured.camera_fused.pose,
        })
        .collect();
    // The walker in the camera trajectory's frame (not trajectory.csv's,
    // whose origin is the walker's first position): the mosaic's frame.
    let walker: Vec<Option<Vec2>> = r
        .frames
        .iter()
        .zip(&poses)
        .map(|(f, pose)| {
            f.measured
                .walker_px
                .map(|p| r.camera_model.pixel_to_ground(pose, p))
        })
        .collect();
    let store = recording::Recording::open(&out.join(RECORDING_FILE)).map_err(ExperimentError::from)?;
    // The reconstruction's reader (its frame type), not the recording's own.
    let mut reader = FrameStore::reader(&store)?;
    let image = mosaic::build(
        reader.as_mut(),
        &r.camera_model,
        &poses,
        &walker,
        &MosaicParams::default(),
    )?;
    let png = encode_rgb_png(image.width_px, image.height_px, &image.rgb)?;
    crate::output::write_file(&out.join(MOSAIC_FILE), &png, true)?;
    Ok(png)
}

/// RGB pixels as PNG bytes.
fn encode_rgb_png(width_px: u32, height_px: u32, rgb: &[u8]) -> Result<Vec<u8>, PipelineError> {
    let mut bytes = Vec::with_capacity(rgb.len() / 2);
    let mut encoder = png::Encoder::new(&mut bytes, width_px, height_px);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let error = |e: png::EncodingError| PipelineError::Invalid {
        what: "the mosaic's PNG",
        message: e.to_string(),
    };
    let mut writer = encoder.write_header().map_err(error)?;
    writer.write_image_data(rgb).map_err(error)?;
    writer.finish().map_err(error)?;
    Ok(bytes)
}

/// The PNG files of the demo's figures.
struct DemoFigures {
    trajectories: PathBuf,
    msd: PathBuf,
    turns: PathBuf,
    speed: PathBuf,
}

fn demo_figures(
    dir: &Path,
    tracked: &Tracked,
    report: &Report,
    truth_report: &Report,
) -> Result<DemoFigures, PipelineError> {
    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::Io {
        path: dir.to_path_buf(),
        action: "creating the figures folder",
        source,
    })?;
    let (truth, ro, mvo, fused) = (
        points(&tracked.truth),
        points(&tracked.walker.ro),
        points(&tracked.walker.mvo),
        points(&tracked.walker.fused),
    );
    let png = |stem: &str| dir.join(stem).with_extension("png");
    plot::trajectories(
        &dir.join("trajectories"),
        "The walker on the ground",
        &[
            ("truth", truth.as_slice()),
            ("wheel odometry (RO)", ro.as_slice()),
            ("visual odometry (MVO)", mvo.as_slice()),
            ("fused", fused.as_slice()),
        ],
    )?;
    plot::msd(
        &dir.join("msd"),
        &[("reconstructed", &report.msd), ("truth", &truth_report.msd)],
        Some(&report.gamma_fit),
    )?;
    plot::turn_histogram_with_models(
        &dir.join("turn_angles"),
        &report.turn_angles.histogram(),
        report.turn_models.as_ref(),
    )?;
    plot::distribution(&dir.join("speed"), "Speed", "speed (m/s)", &report.speed)?;
    Ok(DemoFigures {
        trajectories: png("trajectories"),
        msd: png("msd"),
        turns: png("turn_angles"),
        speed: png("speed"),
    })
}

/// The walker model in words.
fn walker_description(model: &str) -> &'static str {
    match model {
        "virtual" => "the virtual walker drawn on an LCD screen: Gaussian turns, constant steps",
        "crw" => "a correlated random walk with pauses, like an ant",
        "levy" => "a Lévy walk",
        "replay" => "a recorded trajectory replayed",
        _ => "simulated",
    }
}

fn mm(m: f64) -> String {
    format!("{:.3}", m * 1e3)
}

fn demo_page(
    s: &DemoSummary,
    f: &DemoFigures,
    mosaic_png: &[u8],
    run: Option<&serde_json::Value>,
) -> Result<Page, PipelineError> {
    let minutes = s.duration_s / 60.0;
    let mut page = Page::new(
        "walkertrack demo: a simulated ant, tracked and measured",
        &format!(
            "A robot followed a simulated ant (scenario {}: {}) for {:.1} minutes with a camera looking down at the floor, \
             recorded every frame, then rebuilt the ant's path on the ground offline and analysed it. \
             The ant walked {:.2} m and was seen in {} of {} frames; the rebuilt path is within {} mm of the true one (RMS). \
             Its mean squared displacement grows as t^{:.2}: {} motion.",
            s.scenario,
            walker_description(&s.walker_model),
            minutes,
            s.walker_path_m,
            s.frames - s.lost_frames,
            s.frames,
            mm(s.ate_m.fused),
            s.gamma,
            s.regime
        ),
    );
    if let Some(run) = run {
        crate::report::setup_section(&mut page, run);
    }
    page.heading("What was tracked");
    let rows = vec![
        vec!["scenario".into(), s.scenario.clone()],
        vec!["walker model".into(), s.walker_model.clone()],
        vec![
            "duration".into(),
            format!("{:.1} s ({} frames at {} fps)", s.duration_s, s.frames, s.fps),
        ],
        vec!["true path length".into(), format!("{:.3} m", s.walker_path_m)],
        vec![
            "reconstructed path length".into(),
            format!("{:.3} m", s.reconstructed_path_m),
        ],
        vec![
            "net displacement".into(),
            format!("{:.3} m", s.net_displacement_m),
        ],
        vec!["mean speed".into(), format!("{:.1} mm/s", s.speed_mean_m_s * 1e3)],
        vec!["robot path length".into(), format!("{:.2} m", s.robot_path_m)],
        vec![
            "frames lost while tracking".into(),
            format!(
                "{} of {} (walker out of view or not seen)",
                s.lost_frames, s.frames
            ),
        ],
        vec![
            "frames without a walker offline".into(),
            format!("{} missing, {} doubtful", s.missing_frames, s.doubtful_frames),
        ],
        vec![
            "farthest from the image centre".into(),
            format!("{:.0} px (the image is 512 px wide)", s.max_offcentre_px),
        ],
    ];
    page.table(&[], &rows);

    page.heading("How precisely");
    page.paragraph(
        "The ant's position on the floor is the camera's position plus where the ant is in the image. \
         The camera's position comes from the wheels (robot odometry, RO: wheels slip, so it drifts), \
         from the floor's texture moving through the images (visual odometry, MVO), or from both fused. \
         In a simulation the true path is known, so the error is measured, not estimated.",
    );
    page.table(
        &[
            "camera trajectory from",
            "walker error (RMS, mm)",
            "camera drift (% of path)",
        ],
        &[
            vec![
                "wheel odometry (RO)".into(),
                mm(s.ate_m.ro),
                format!("{:.3}", s.camera_drift_percent.ro),
            ],
            vec![
                "visual odometry (MVO)".into(),
                mm(s.ate_m.mvo),
                format!("{:.3}", s.camera_drift_percent.mvo),
            ],
            vec![
                "fused (used below)".into(),
                mm(s.ate_m.fused),
                format!("{:.3}", s.camera_drift_percent.fused),
            ],
        ],
    );
    page.figures(&[(
        &f.trajectories,
        "The walker's path on the ground, from its first position: the truth and the three reconstructions \
         (they overlap at this scale). Axes: x along the first image's columns, y up in the first image.",
    )])?;

    page.heading("Where it went");
    page.image(
        mosaic_png,
        "The floor the camera saw, its frames pasted by the camera trajectory, and the walker's path (red, \
         its start green). Axes as on a map: the first camera's x to the right, y up. mosaic.png beside this page.",
    );

    page.heading("How it moves: MSD and gamma");
    page.paragraph(&format!(
        "The mean squared displacement (MSD) says how far the walker gets, on average, in a given time. \
         On log-log axes it is a line of slope gamma: gamma = 1 is normal diffusion (a random walk), \
         2 is ballistic (straight-line motion), in between super-diffusive. \
         Fitted over lags {:.2} s to {:.1} s: gamma = {:.3} ± {:.3}, regime: {} (the true path gives {:.3}).",
        s.gamma_lag_range_s[0], s.gamma_lag_range_s[1], s.gamma, s.gamma_stderr, s.regime, s.gamma_true
    ));
    page.figures(&[(
        &f.msd,
        "Time-averaged MSD of the reconstructed and the true path, with the fit",
    )])?;

    page.heading("How it turns");
    page.paragraph(&format!(
        "Turning angles between consecutive {} mm steps along the path (so that pauses and pixel jitter make no turns). \
         A histogram symmetric about 0 means the walker turns left as often as right: {} turns, {:.1} % to the left, \
         mean turn {:.3} rad, sign test p = {:.2} (a small p, below 0.05, would say it prefers one side).",
        s.turn_step_m * 1e3,
        s.turns,
        100.0 * s.left_fraction,
        s.mean_turn_rad,
        s.turn_sign_test_p
    ));
    page.figures(&[(&f.turns, "Turning angles (positive = left)")])?;
    page.heading("How fast");
    page.paragraph(&format!(
        "Mean speed {:.1} mm/s over the whole run, pauses included. The speed between consecutive frames \
         includes the position noise of each frame (a fraction of a millimetre), which widens the distribution a little.",
        s.speed_mean_m_s * 1e3
    ));
    page.figures(&[(&f.speed, "Speed between consecutive frames")])?;

    page.heading("What the numbers rest on");
    page.small(&format!(
        "walkertrack {}, scenario {}, seed {}. Everything random is seeded: the same command gives the same numbers. \
         Files beside this page: recording.mcap (every frame, encoder tick and decision), trajectory.csv / trajectory.json \
         (the reconstructed path, yupi's format), camera.csv, reconstruction.json, analysis.json (every statistic), demo.json, \
         mosaic.png (the floor, the path over it), figures/.",
        s.software_version, s.scenario, s.seed
    ));
    Ok(page)
}
