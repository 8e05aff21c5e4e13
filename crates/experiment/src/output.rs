//! Output folders: created if absent, and never written into when they
//! already hold files unless the user asked for it, so that nothing recorded
//! is overwritten by accident.

use std::path::Path;

use crate::ExperimentError;

/// Makes `dir` ready to receive a run's files.
pub fn prepare_dir(dir: &Path, overwrite: bool) -> Result<(), ExperimentError> {
    let io = |action, source| ExperimentError::Io {
        path: dir.to_path_buf(),
        action,
        source,
    };
    if dir.exists() {
        if !dir.is_dir() {
            return Err(io(
                "preparing the output folder",
                std::io::Error::other("it exists and is not a folder"),
            ));
        }
        let occupied = std::fs::read_dir(dir)
            .map_err(|e| io("reading the output folder", e))?
            .next()
            .is_some();
        if occupied && !overwrite {
            return Err(ExperimentError::OutputOccupied {
                path: dir.to_path_buf(),
            });
        }
    } else {
        std::fs::create_dir_all(dir).map_err(|e| io("creating the output folder", e))?;
    }
    Ok(())
}
