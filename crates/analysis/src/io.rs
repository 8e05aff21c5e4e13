//! The trajectories of a file, for the analysis: read by the `trajectory`
//! crate (walkertrack's `trajectory.csv`, plain CSV, yupi's CSV and JSON,
//! one trajectory or an ensemble), whose errors name the file, the line,
//! the column and the field. yupi tracking data is refused: it needs an
//! image scale to become metres, which `walkertrack analyze` supplies.

use std::path::Path;

use trajectory::ReadOptions;

use crate::error::AnalysisError;
use crate::trajectory::Trajectory;

/// Reads every trajectory in a file (`.json` as yupi JSON, `.csv` as CSV,
/// anything else by its content).
pub fn read_trajectories(path: &Path) -> Result<Vec<Trajectory>, AnalysisError> {
    into_trajectories(trajectory::read(path, &ReadOptions::default())?)
}

/// Parses the text of a trajectory file; `path` chooses the format by its
/// extension and names the file.
pub fn parse_trajectories(text: &str, path: &Path) -> Result<Vec<Trajectory>, AnalysisError> {
    into_trajectories(trajectory::parse(text, path, &ReadOptions::default())?)
}

/// The set-up of the run a trajectory file was reconstructed from: the
/// `run` of the `reconstruction.json` beside it (the recording's set-up,
/// `recording::RunMetadata::setup`, which `reconstruct` puts there), with
/// the file's path as given; `None` where there is none (footage, a file
/// of another origin, an unreadable summary: the analysis needs none).
pub fn run_of(file: &Path) -> Option<serde_json::Value> {
    let summary = file.parent()?.join(RECONSTRUCTION_JSON);
    let text = std::fs::read_to_string(summary).ok()?;
    let value: serde_json::Value = serde_json::from_str(&text).ok()?;
    let run = value.get("run")?.clone();
    Some(serde_json::json!({"trajectory": file.display().to_string(), "run": run}))
}

/// The reconstruction's summary beside its `trajectory.csv`
/// (`reconstruct::output::SUMMARY_JSON`, which this crate does not depend on).
const RECONSTRUCTION_JSON: &str = "reconstruction.json";

fn into_trajectories(tracks: Vec<trajectory::Track>) -> Result<Vec<Trajectory>, AnalysisError> {
    tracks
        .into_iter()
        .map(|t| Trajectory::new(t.name, t.t_s, t.xy_m))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reconstructions_csv_and_yupi_json_are_analysed_as_read() {
        let text = "t,x,y,flags,quality\n0,0,0,1,0.9\n0.5,0.1,0.2,0,0.8\n\n1.0,0.2,0.1,0,0.7\n";
        let t = parse_trajectories(text, Path::new("in.csv")).unwrap();
        assert_eq!(t[0].t_s, vec![0.0, 0.5, 1.0]);
        assert_eq!((t[0].xy_m[1], t[0].name.as_str()), ([0.1, 0.2], "in.csv"));
        let ensemble = r#"[{"axes": [[0, 1], [0, 1]], "dt": 1}, {"axes": [[0, 1, 2], [0, 0, 0]], "dt": 2}]"#;
        let t = parse_trajectories(ensemble, Path::new("e.json")).unwrap();
        assert_eq!(t.iter().map(|t| t.len()).collect::<Vec<_>>(), vec![2, 3]);
        assert_eq!(t[1].name, "e.json[1]");
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = parse_trajectories("t,x,y\n0,0,0\n1,abc,1\n", Path::new("in.csv")).unwrap_err();
        assert_eq!(e.to_string(), "in.csv:3:2: field `x`: `abc` is not a number");
        let e = parse_trajectories("0,0,0\n1,1,1\n", Path::new("in.csv")).unwrap_err();
        assert!(
            e.to_string().starts_with("in.csv:1: field `header`: no header"),
            "{e}"
        );
        let e = parse_trajectories(r#"{"r_ac": [], "fps": 30}"#, Path::new("r.json")).unwrap_err();
        assert!(e.to_string().contains("reconstruct it first"), "{e}");
        let e = read_trajectories(Path::new("/nonexistent/in.csv")).unwrap_err();
        assert!(
            e.to_string().starts_with("cannot read /nonexistent/in.csv"),
            "{e}"
        );
    }
}
