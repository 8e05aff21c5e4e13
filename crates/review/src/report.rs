//! `report.html` for any reconstruction folder (`walkertrack report DIR`):
//! the self-contained page the demo writes, made from the folder's files
//! alone. What was reconstructed, how precisely where the simulator's truth
//! is there (and nothing about truth where it is not), the floor's mosaic
//! with the path, MSD and gamma, turns, speeds, and the frames a person
//! should look at (doubtful, missing) or did (corrected, absent).
//!
//! The page is written with the demo's page writer (`experiment::report`);
//! the analysis is the one `walkertrack analyze` makes, run first when the
//! folder has none (or one older than its trajectory).

use std::path::{Path, PathBuf};

use analysis::{plot, AnalysisParams, Report, Trajectory};
use experiment::report::Page;
use geometry::Vec2;
use reconstruct::mosaic::{self, MosaicParams};
use reconstruct::output;
use serde_json::Value;

use crate::edits::Edits;
use crate::run::RunView;
use crate::session::MOSAIC_PNG;
use crate::source::Source;
use crate::{encode_png, ReviewError};

/// The report's file in the folder.
pub const REPORT_HTML: &str = "report.html";
/// The analysis's figures in the folder, written again when missing or
/// older than the trajectory.
pub const ANALYSIS_JSON: &str = "analysis.json";

/// What the report was made of.
#[derive(Debug, Clone, PartialEq)]
pub struct Written {
    /// The report written.
    pub path: PathBuf,
    /// The analysis was computed now (and `analysis.json` written).
    pub analysed: bool,
    /// Whether the report shows the floor's mosaic.
    pub with_mosaic: bool,
    /// Why a part is missing, for the command to say.
    pub notes: Vec<String>,
}

/// Makes `DIR/mosaic.png` from the folder's camera trajectory and the
/// frames of its input, the walker's path drawn over it; its PNG bytes.
pub fn make_mosaic(dir: &Path, params: &MosaicParams) -> Result<Vec<u8>, ReviewError> {
    crate::source::check_folder(dir)?;
    let store = Source::find(dir)?.open()?;
    let edits = Edits::open(dir)?;
    let view = RunView::load(dir, store.calibration().camera(), &edits.absent())?;
    if view.frames.len() != store.frame_count() {
        return Err(ReviewError::Invalid {
            what: "input",
            message: format!(
                "{} frames in the input, {} in the reconstruction: not the same run",
                store.frame_count(),
                view.frames.len()
            ),
        });
    }
    let poses: Vec<_> = view.frames.iter().map(|f| f.camera).collect();
    let walker: Vec<Option<Vec2>> = view.frames.iter().map(|f| f.walker).collect();
    let mut reader = store.reader()?;
    let image = mosaic::build(reader.as_mut(), &view.camera_model, &poses, &walker, params)?;
    let png = encode_png(image.width_px, image.height_px, true, &image.rgb)?;
    crate::edits::write_atomically(&dir.join(MOSAIC_PNG), &png)?;
    Ok(png)
}

/// Writes `DIR/report.html`; `mosaic_png` is shown when given.
pub fn write_report(dir: &Path, mosaic_png: Option<&[u8]>) -> Result<Written, ReviewError> {
    crate::source::check_folder(dir)?;
    let summary_path = dir.join(output::SUMMARY_JSON);
    let text = std::fs::read_to_string(&summary_path).map_err(ReviewError::io(&summary_path, "reading"))?;
    let summary: Value = serde_json::from_str(&text).map_err(|e| ReviewError::Parse {
        path: summary_path.clone(),
        line: e.line(),
        message: e.to_string(),
    })?;
    let trajectory_path = dir.join(output::TRAJECTORY_CSV);
    let mut trajectories = analysis::io::read_trajectories(&trajectory_path)?;
    // The plots' legends: the folder says which run it is.
    for t in &mut trajectories {
        t.name = "walker".to_string();
    }
    let flags = frames_by_flag(&trajectory_path)?;
    let mut notes = Vec::new();
    let (report, analysed) = match analyse(dir, &trajectories, &trajectory_path) {
        Ok(done) => (Some(done.0), done.1),
        Err(e) => {
            notes.push(format!("no analysis: {e}"));
            (None, false)
        }
    };
    let figures = std::env::temp_dir().join(format!("walkertrack-report-{}", std::process::id()));
    std::fs::create_dir_all(&figures).map_err(ReviewError::io(&figures, "creating"))?;
    let page = page(
        dir,
        &summary,
        &flags,
        &trajectories,
        report.as_ref(),
        mosaic_png,
        &figures,
    );
    let _ = std::fs::remove_dir_all(&figures);
    let path = dir.join(REPORT_HTML);
    page?.write(&path)?;
    Ok(Written {
        path,
        analysed,
        with_mosaic: mosaic_png.is_some(),
        notes,
    })
}

/// The folder's analysis, computed; `analysis.json` written when there is
/// none or it is older than the trajectory (a re-run made it stale).
fn analyse(
    dir: &Path,
    trajectories: &[Trajectory],
    trajectory: &Path,
) -> Result<(Report, bool), ReviewError> {
    let report = analysis::analyze(trajectories, &AnalysisParams::default())?;
    let json = dir.join(ANALYSIS_JSON);
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let stale = match (modified(&json), modified(trajectory)) {
        (Some(a), Some(t)) => a < t,
        _ => true,
    };
    if stale {
        let runs: Vec<Value> = analysis::io::run_of(trajectory).into_iter().collect();
        experiment::output::write_json(
            &json,
            &analysis::report::AnalysisFile {
                report: &report,
                runs: &runs,
            },
        )?;
    }
    Ok((report, stale))
}

/// Frame indices by flag, from `trajectory.csv` and `reconstruction.json`.
#[derive(Debug, Default)]
struct Flags {
    corrected: Vec<u64>,
}

fn frames_by_flag(trajectory: &Path) -> Result<Flags, ReviewError> {
    let table = trajectory::Table::read(trajectory)?;
    let (frame, flag) = (table.column("frame")?, table.column("flag")?);
    let mut flags = Flags::default();
    for row in table.rows() {
        if row.text(flag) == "corrected" {
            flags.corrected.push(table.number(row, frame)?);
        }
    }
    Ok(flags)
}

/// Frame indices as ranges: `3-7, 12, 40-41`.
pub fn ranges(frames: &[u64]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < frames.len() {
        let start = frames[i];
        let mut end = start;
        while i + 1 < frames.len() && frames[i + 1] == end + 1 {
            i += 1;
            end = frames[i];
        }
        parts.push(if end == start {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    parts.join(", ")
}

fn number(v: &Value, key: &str) -> Option<f64> {
    v.get(key).and_then(Value::as_f64)
}

fn frames_list(v: &Value, key: &str) -> Vec<u64> {
    v.get(key)
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_u64).collect())
        .unwrap_or_default()
}

fn page(
    dir: &Path,
    s: &Value,
    flags: &Flags,
    trajectories: &[Trajectory],
    report: Option<&Report>,
    mosaic_png: Option<&[u8]>,
    figures: &Path,
) -> Result<Page, ReviewError> {
    let name = dir
        .canonicalize()
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()))
        .unwrap_or_else(|| dir.display().to_string());
    let frames = number(s, "frames").unwrap_or(0.0);
    let duration_s = trajectories
        .first()
        .and_then(|t| Some(t.t_s.last()? - t.t_s.first()?))
        .unwrap_or(0.0);
    let walker_path = number(s, "walker_path_m").unwrap_or(0.0);
    let doubtful = frames_list(s, "doubtful");
    let missing = frames_list(s, "missing");
    let has_truth = s.get("walker").is_some_and(|w| !w.is_null());
    let mut lead = format!(
        "The walker's path on the floor, rebuilt offline from {frames:.0} frames ({:.1} minutes): it walked {walker_path:.2} m.",
        duration_s / 60.0
    );
    if let Some(r) = report {
        lead += &format!(
            " Its mean squared displacement grows as t^{:.2}: {} motion.",
            r.gamma,
            r.regime.label()
        );
    }
    let mut page = Page::new(&format!("walkertrack report: {name}"), &lead);

    if let Some(run) = s.get("run").filter(|r| !r.is_null()) {
        experiment::report::setup_section(&mut page, run);
    }
    page.heading("What was reconstructed");
    let count = |key: &str| number(s, key).map_or("-".to_string(), |n| format!("{n:.0}"));
    let mut rows = vec![
        vec!["frames".into(), count("frames")],
        vec!["duration".into(), format!("{duration_s:.1} s")],
        vec![
            "walker found in".into(),
            format!("{} frames", count("detected_frames")),
        ],
        vec!["doubtful".into(), count("doubtful_frames")],
        vec!["missing (no walker found)".into(), count("missing_frames")],
        vec!["corrected by hand".into(), count("corrected_frames")],
        vec!["absent (marked out of view)".into(), count("absent_frames")],
        vec!["walker path".into(), format!("{walker_path:.3} m")],
        vec![
            "camera path".into(),
            format!("{:.3} m", number(s, "camera_path_m").unwrap_or(0.0)),
        ],
        vec![
            "camera trajectory from".into(),
            s.get("camera")
                .and_then(Value::as_str)
                .unwrap_or("fused")
                .to_string(),
        ],
    ];
    if let Some(px) = number(s, "walker_length_px") {
        rows.push(vec!["walker's length in the image".into(), format!("{px:.1} px")]);
    }
    page.table(&[], &rows);

    if has_truth {
        page.heading("How precisely (against the simulator's truth)");
        let mm = |key: &str| {
            s.get("walker")
                .and_then(|w| number(w, key))
                .map_or("-".to_string(), |m| format!("{:.3}", m * 1e3))
        };
        page.table(
            &["walker error (mm)", "RMS", "final", "largest"],
            &[vec![
                "fused".into(),
                mm("ate_m"),
                mm("final_error_m"),
                mm("max_error_m"),
            ]],
        );
        let drift = |key: &str| {
            s.get(key)
                .and_then(|c| number(c, "drift_percent"))
                .map_or("-".to_string(), |d| format!("{d:.3}"))
        };
        page.table(
            &["camera drift (% of path)", "RO", "MVO", "fused"],
            &[vec![
                "end point".into(),
                drift("camera_ro"),
                drift("camera_mvo"),
                drift("camera_fused"),
            ]],
        );
    }

    if let Some(reference) = s.get("reference").filter(|r| !r.is_null()) {
        reference_section(&mut page, reference);
    }

    page.heading("Where it went");
    if let Some(png) = mosaic_png {
        page.image(
            png,
            "The floor the camera saw, its frames pasted by the camera trajectory, and the walker's path (red, \
             its start green). Axes as on a map: the first camera's x to the right, y up.",
        );
    }
    let tracks: Vec<(String, Vec<[f64; 2]>)> = trajectories
        .iter()
        .map(|t| (t.name.clone(), t.xy_m.clone()))
        .collect();
    let named: Vec<(&str, &[[f64; 2]])> = tracks.iter().map(|(n, p)| (n.as_str(), p.as_slice())).collect();
    let stem = figures.join("trajectory");
    plot::trajectories(&stem, "The walker on the ground", &named)?;
    page.figures(&[(
        &stem.with_extension("png"),
        "The walker's path from its first position (x along the first image's columns, y up in it).",
    )])?;

    if let Some(r) = report {
        page.heading("How it moves: MSD and gamma");
        page.paragraph(&format!(
            "On log-log axes the mean squared displacement is a line of slope gamma: 1 is a random walk, 2 straight-line \
             motion. Fitted over lags {:.2} s to {:.1} s: gamma = {:.3} ± {:.3}, {}.",
            r.gamma_fit.lag_range_s[0],
            r.gamma_fit.lag_range_s[1],
            r.gamma,
            r.gamma_stderr,
            r.regime.label()
        ));
        let msd = figures.join("msd");
        plot::msd(&msd, &[("reconstructed", &r.msd)], Some(&r.gamma_fit))?;
        page.figures(&[(&msd.with_extension("png"), "Time-averaged MSD with the fit")])?;
        page.heading("How it turns and how fast");
        page.paragraph(&format!(
            "{} turns, {:.1} % to the left, mean turn {:.3} rad, sign test p = {:.2}; mean speed {:.1} mm/s, \
             net displacement {:.3} m.",
            r.turn_symmetry.n,
            100.0 * r.turn_symmetry.left_fraction,
            r.mean_turn_rad,
            r.turn_symmetry.sign_test_p,
            r.speed_mean_m_s * 1e3,
            r.net_displacement_m
        ));
        let turns = figures.join("turn_angles");
        let speed = figures.join("speed");
        plot::turn_histogram_with_models(&turns, &r.turn_angles.histogram(), r.turn_models.as_ref())?;
        plot::distribution(&speed, "Speed", "speed (m/s)", &r.speed)?;
        page.figures(&[
            (
                &turns.with_extension("png"),
                "Turning angles (positive = left), the fitted von Mises and wrapped normal over them",
            ),
            (&speed.with_extension("png"), "Speed between consecutive frames"),
        ])?;
    }

    page.heading("Frames to look at");
    let doubtful_only: Vec<u64> = doubtful
        .iter()
        .copied()
        .filter(|f| !missing.contains(f))
        .collect();
    let list = |frames: &[u64]| {
        if frames.is_empty() {
            "none".to_string()
        } else {
            ranges(frames)
        }
    };
    page.table(
        &["frames", "which (indices, as Foxglove numbers the images)"],
        &[
            vec![
                format!("doubtful ({})", doubtful_only.len()),
                list(&doubtful_only),
            ],
            vec![format!("missing ({})", missing.len()), list(&missing)],
            vec![
                format!("corrected ({})", flags.corrected.len()),
                list(&flags.corrected),
            ],
        ],
    );
    page.small(
        "Look at them and correct them with `walkertrack review DIR`; corrections go to DIR/corrections.csv, which \
         `walkertrack reconstruct --corrections` reads.",
    );
    page.heading("What the numbers rest on");
    page.small(&format!(
        "walkertrack {}. Files beside this page: trajectory.csv / trajectory.json, camera.csv, reconstruction.json, \
         analysis.json{}.",
        env!("CARGO_PKG_VERSION"),
        if mosaic_png.is_some() { ", mosaic.png" } else { "" }
    ));
    Ok(page)
}

/// The errors at the surveyed reference points (`reconstruct --reference`,
/// the paper's Fig. 7): each point's, per camera source, and each source's
/// RMS after its rigid fit onto the survey.
fn reference_section(page: &mut Page, reference: &Value) {
    page.heading("Against the surveyed reference points (Fig. 7)");
    let errors: reconstruct::reference::ReferenceErrors = match serde_json::from_value(reference.clone()) {
        Ok(errors) => errors,
        Err(e) => {
            page.paragraph(&format!("reconstruction.json's `reference` cannot be read: {e}"));
            return;
        }
    };
    let mm = |m: Option<f64>| m.map_or("-".to_string(), |m| format!("{:.3}", m * 1e3));
    let mut rows: Vec<Vec<String>> = errors
        .points
        .iter()
        .map(|p| {
            let of = match p.of {
                reconstruct::reference::Passer::Walker => "walker",
                reconstruct::reference::Passer::Camera => "camera",
            };
            vec![
                p.name.clone(),
                p.frame.to_string(),
                of.to_string(),
                format!("{:.4}, {:.4}", p.surveyed_m[0], p.surveyed_m[1]),
                mm(p.ro_m),
                mm(p.mvo_m),
                mm(p.fused_m),
            ]
        })
        .collect();
    let rms = |fit: &Option<reconstruct::reference::SourceFit>| mm(fit.as_ref().map(|f| f.rms_m));
    rows.push(vec![
        "RMS".into(),
        String::new(),
        String::new(),
        String::new(),
        rms(&errors.ro),
        rms(&errors.mvo),
        rms(&errors.fused),
    ]);
    page.table(
        &[
            "point",
            "frame",
            "passed by",
            "surveyed x, y (m)",
            "RO (mm)",
            "MVO (mm)",
            "fused (mm)",
        ],
        &rows,
    );
    page.small(
        "Each camera source's reconstruction is put on the surveyor's frame by the best rigid motion (rotation and \
         translation) of its positions at the points' frames onto the surveyed ones; what remains at each point is \
         how far that source has drifted from the floor as it is. With two points the errors are equal and opposite.",
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_points_are_tabled_with_each_sources_error() {
        let html = |value: Value| {
            let mut page = Page::new("report", "lead");
            reference_section(&mut page, &value);
            let path = std::env::temp_dir().join(format!(
                "walkertrack-report-reference-{}.html",
                std::process::id()
            ));
            page.write(&path).unwrap();
            let text = std::fs::read_to_string(&path).unwrap();
            let _ = std::fs::remove_file(&path);
            text
        };
        let text = html(serde_json::json!({
            "points": [
                {"name": "start", "frame": 0, "of": "walker", "surveyed_m": [1.0, 2.0],
                 "ro_m": 0.004, "mvo_m": 0.0005, "fused_m": 0.0004},
                {"name": "corner", "frame": 90, "of": "camera", "surveyed_m": [3.25, 2.0],
                 "ro_m": null, "mvo_m": 0.0007, "fused_m": 0.0006}
            ],
            "ro": null,
            "mvo": {"to_survey": [0.0, 0.0, 0.1], "rms_m": 0.00061},
            "fused": {"to_survey": [0.0, 0.0, 0.1], "rms_m": 0.00052}
        }));
        for words in [
            "Fig. 7",
            "start",
            "corner",
            "camera",
            "3.2500, 2.0000",
            "4.000",
            "0.500",
            "0.700",
            "0.610",
            "0.520",
        ] {
            assert!(text.contains(words), "{words} not in the section");
        }
        let text = html(serde_json::json!({"points": 3}));
        assert!(text.contains("cannot be read"), "{text}");
    }

    #[test]
    fn frames_read_as_ranges() {
        assert_eq!(ranges(&[3, 4, 5, 7, 12, 13]), "3-5, 7, 12-13");
        assert_eq!(ranges(&[]), "");
    }
}
