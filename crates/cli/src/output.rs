//! What a command gives back and where: output folders, created if absent
//! and never written into when they already hold files unless the user
//! asked for it, so that nothing recorded is overwritten by accident, and a
//! failed run leaves no new empty folder behind ([`NewFolders`]); and the
//! one grammar of its summary ([`Summary`]): human text on standard error
//! (none with `-q`), the figures as one JSON value on standard output with
//! `--json`, so standard output carries only what the user asked for.

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::progress::Bars;

/// `--json` and `--quiet`, the flags of a command's summary, flattened into
/// every command that has one (`grammar.rs` checks that each does).
#[derive(clap::Args, Debug, Clone, Copy, Default)]
pub struct Summary {
    /// Print the summary on standard output as JSON (one object; an array
    /// of one object per input for several inputs); the human text stays on
    /// standard error.
    #[arg(long)]
    pub json: bool,
    /// No progress bars and no summary on standard error (warnings and
    /// errors are still said).
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

impl Summary {
    /// The progress bars of the command (none with `--quiet`).
    pub fn bars(&self) -> Bars {
        Bars::new(!self.quiet)
    }

    /// Says a line of the human summary on standard error, unless `--quiet`.
    pub fn say(&self, text: &str) {
        if !self.quiet {
            eprintln!("walkertrack: {text}");
        }
    }

    /// With `--json`, prints `value` (the summary's figures) on standard
    /// output; without it, prints nothing.
    pub fn json<T: serde::Serialize + ?Sized>(&self, value: &T) -> anyhow::Result<()> {
        if self.json {
            print_json(value)?;
        }
        Ok(())
    }

    /// With `--json`, prints the JSON file at `path` (the summary the
    /// command has just written, e.g. `summary.json`) on standard output as
    /// it is, so the two never differ.
    pub fn json_file(&self, path: &Path) -> anyhow::Result<()> {
        if !self.json {
            return Ok(());
        }
        let text =
            std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        print_stdout(&format!("{}\n", text.trim_end()))
    }
}

/// `value` as pretty JSON on standard output, one value and a newline.
pub fn print_json<T: serde::Serialize + ?Sized>(value: &T) -> anyhow::Result<()> {
    let text = serde_json::to_string_pretty(value).context("cannot write the summary as JSON")?;
    print_stdout(&(text + "\n"))
}

/// Makes `dir` ready to receive a run's files (`experiment::prepare_dir`).
pub fn prepare_dir(dir: &Path, overwrite: bool) -> anyhow::Result<()> {
    Ok(experiment::prepare_dir(dir, overwrite)?)
}

/// The folders a command is about to create for its `--out` (the folder
/// and those of its parents that do not exist yet), removed again when the
/// command ends if they are still empty, so a refused or failed run leaves
/// nothing behind. Only empty folders go (a folder with anything in it is
/// kept, whatever it holds), so nothing written is ever lost.
pub struct NewFolders {
    created: Vec<PathBuf>,
}

impl NewFolders {
    /// Notes which of `dir` and its parents do not exist yet.
    pub fn note(dir: &Path) -> Self {
        let mut created = vec![];
        let mut current = Some(dir);
        while let Some(d) = current.filter(|d| !d.as_os_str().is_empty()) {
            if std::fs::symlink_metadata(d).is_ok() {
                break;
            }
            created.push(d.to_path_buf());
            current = d.parent();
        }
        Self { created }
    }
}

impl NewFolders {
    /// Keeps every folder noted, empty or not: the command succeeded and
    /// its empty folders are part of what it made (a Slurm batch's `logs/`).
    pub fn keep(mut self) {
        self.created.clear();
    }
}

impl Drop for NewFolders {
    fn drop(&mut self) {
        // Deepest first: a parent empties only once its child has gone.
        for dir in &self.created {
            remove_empty_tree(dir);
        }
    }
}

/// Removes `dir` if it holds nothing but empty folders.
fn remove_empty_tree(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            remove_empty_tree(&entry.path());
        }
    }
    let _ = std::fs::remove_dir(dir);
}

/// An error and its causes on one line, each cause said once: the
/// libraries' errors already print their source (`path: reading: No such
/// file`), and `{:#}` would print it again.
pub fn error_message(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let part = cause.to_string();
        if !text.contains(&part) {
            if !text.is_empty() {
                text += ": ";
            }
            text += &part;
        }
    }
    text
}

/// Writes an 8-bit grey image as PNG.
pub fn write_grey_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> anyhow::Result<()> {
    // Never through a link; the folder was checked for --overwrite already.
    let file = recording::files::create_new(path, true)?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Grayscale);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder
        .write_header()
        .with_context(|| format!("cannot write {}", path.display()))?;
    writer
        .write_image_data(pixels)
        .with_context(|| format!("cannot write {}", path.display()))?;
    writer
        .finish()
        .with_context(|| format!("cannot finish {}", path.display()))?;
    Ok(())
}

/// Writes `text` to standard output. A reader that went away (`| head`)
/// ends the output quietly instead of failing the command.
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(e).context("cannot write to standard output")
        }
        _ => Ok(()),
    }
}
