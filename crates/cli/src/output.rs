//! Output folders: created if absent, and never written into when they
//! already hold files unless the user asked for it, so that nothing recorded
//! is overwritten by accident.

use std::path::Path;

use anyhow::Context;

/// Makes `dir` ready to receive a run's files (`experiment::prepare_dir`).
pub fn prepare_dir(dir: &Path, overwrite: bool) -> anyhow::Result<()> {
    Ok(experiment::prepare_dir(dir, overwrite)?)
}

/// Writes an 8-bit grey image as PNG.
pub fn write_grey_png(path: &Path, width: u32, height: u32, pixels: &[u8]) -> anyhow::Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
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
