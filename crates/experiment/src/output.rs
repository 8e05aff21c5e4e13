//! Output folders: created if absent, and never written into when they
//! already hold files unless the user asked for it, so that nothing recorded
//! is overwritten by accident; and even when asked, never through a
//! symbolic link (the files themselves go through `recording::files`:
//! temporary name, rename, no links).

use std::path::Path;

use crate::ExperimentError;

/// How deep `prepare_dir` looks for links in a folder it may overwrite:
/// walkertrack's outputs nest two levels at most (`run-03/figures/`).
const LINK_SEARCH_DEPTH: usize = 4;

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
        if occupied {
            // Libraries write some files (plots, reports) by name: a link
            // among them would have its target replaced.
            if let Some(link) = find_link(dir, LINK_SEARCH_DEPTH) {
                return Err(ExperimentError::OutputLink { path: link });
            }
        }
    } else {
        std::fs::create_dir_all(dir).map_err(|e| io("creating the output folder", e))?;
    }
    Ok(())
}

/// The first symbolic link under `dir`, not following any.
fn find_link(dir: &Path, depth: usize) -> Option<std::path::PathBuf> {
    let entries = std::fs::read_dir(dir).ok()?;
    for entry in entries.flatten() {
        let Ok(kind) = entry.file_type() else { continue };
        if kind.is_symlink() {
            return Some(entry.path());
        }
        if kind.is_dir() && depth > 1 {
            if let Some(link) = find_link(&entry.path(), depth - 1) {
                return Some(link);
            }
        }
    }
    None
}

/// Writes one of a run's files (`recording::files::write_atomic`).
pub fn write_file(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), ExperimentError> {
    Ok(recording::files::write_atomic(path, bytes, overwrite)?)
}
