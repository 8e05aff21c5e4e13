//! The run's set-up in every output (issue 16, item 5): a recording whose
//! metadata carries an `[experiment]` record (a simulated run's recording
//! copied with one added, as robot.toml's `[experiment]` puts it there)
//! is reconstructed, analysed and reported; `reconstruction.json`'s `run`
//! is the recording's `RunMetadata::setup()`, `analysis.json`'s `runs`
//! carries it with the trajectory's path, and the report shows the record.

mod common;

use std::path::Path;

use common::{ok, s, scratch, walkertrack};

/// `from` copied to `to` with `experiment_json` in its metadata.
fn with_experiment(from: &Path, to: &Path, experiment_json: &str) {
    let recording = recording::Recording::open(from).unwrap();
    let mut metadata = recording.metadata().clone();
    metadata.experiment_json = experiment_json.to_string();
    let mut writer = recording::RecordingWriter::create(to, &metadata, Default::default()).unwrap();
    for frame in recording.frames().unwrap() {
        let frame = frame.unwrap();
        writer.write_frame(&frame.frame).unwrap();
        for reading in &frame.encoders {
            writer.write_encoders(*reading).unwrap();
        }
        for command in &frame.commands {
            writer.write_command(*command).unwrap();
        }
        if let Some(state) = &frame.tracker {
            writer.write_tracker(state).unwrap();
        }
        if let Some(truth) = &frame.truth {
            writer.write_truth(truth).unwrap();
        }
    }
    writer.finish().unwrap();
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_recordings_set_up_is_in_the_reconstruction_the_analysis_and_the_report() {
    let dir = scratch("setup");
    ok(&common::simulate(&dir.join("sim"), 4, "4"));
    let path = dir.join("recording.mcap");
    let record = r#"{"species":"Atta insularis","individual":"A7","site":"plot 3","temperature_c":27.5}"#;
    with_experiment(&dir.join("sim").join("recording.mcap"), &path, record);
    let expected = recording::Recording::open(&path).unwrap().metadata().setup();
    assert_eq!(expected["experiment"]["individual"], "A7");

    let rec = dir.join("rec");
    ok(&walkertrack(&["reconstruct", s(&path), "--quiet", "-o", s(&rec)]));
    let reconstruction = json(&rec.join("reconstruction.json"));
    assert_eq!(reconstruction["run"], expected);
    assert_eq!(reconstruction["run"]["source"], "simulator");
    assert_eq!(reconstruction["run"]["start"]["kind"], "centre");

    let trajectory = rec.join("trajectory.csv");
    let analysis_dir = dir.join("analysis");
    ok(&walkertrack(&[
        "analyze",
        s(&trajectory),
        "--no-plots",
        "-o",
        s(&analysis_dir),
    ]));
    let analysis = json(&analysis_dir.join("analysis.json"));
    assert_eq!(analysis["runs"][0]["run"], expected, "{analysis}");
    assert_eq!(analysis["runs"][0]["trajectory"], s(&trajectory));

    ok(&walkertrack(&["report", s(&rec)]));
    let page = std::fs::read_to_string(rec.join("report.html")).unwrap();
    assert!(page.contains("<h2>The run</h2>"), "no set-up in the report");
    for shown in ["Atta insularis", "A7", "plot 3", "27.5", "simulator"] {
        assert!(page.contains(shown), "{shown} not in the report");
    }
    // The report's own analysis.json carries the same runs.
    assert_eq!(json(&rec.join("analysis.json"))["runs"][0]["run"], expected);
    let _ = std::fs::remove_dir_all(&dir);
}
