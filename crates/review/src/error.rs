//! What can stop a review or a report, said so the user knows what to fix.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReviewError {
    #[error(transparent)]
    Reconstruct(#[from] reconstruct::ReconstructError),
    #[error(transparent)]
    Recording(#[from] recording::RecordingError),
    #[error(transparent)]
    Experiment(#[from] experiment::ExperimentError),
    #[error("analysing the trajectory: {0}")]
    Analysis(#[from] analysis::AnalysisError),
    #[error("{path}: {action}: {source}")]
    Io {
        path: PathBuf,
        action: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {message}")]
    Parse {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error(
        "{dir}: not a reconstruction folder ({missing} is missing); make one with \
         `walkertrack review INPUT --out {dir}` or `walkertrack reconstruct INPUT --out {dir}`"
    )]
    NotAReconstruction { dir: PathBuf, missing: &'static str },
    #[error(
        "{dir}: cannot tell which recording or footage it was reconstructed from (no source.json, \
         no recording.mcap beside it); give it with --input"
    )]
    NoInput { dir: PathBuf },
    #[error("{address}: cannot listen there: {message}")]
    Listen { address: String, message: String },
    #[error("{what}: {message}")]
    Invalid { what: &'static str, message: String },
}

impl ReviewError {
    pub(crate) fn io(path: impl Into<PathBuf>, action: &'static str) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| ReviewError::Io { path, action, source }
    }
}
