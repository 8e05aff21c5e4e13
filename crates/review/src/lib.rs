//! Review and correct a reconstruction in a browser: the human-assisted
//! offline tracking (`walkertrack review`), the floor's mosaic, and the
//! report of any reconstruction folder (`walkertrack report`).
//!
//! - `source`: which recording or footage a folder was reconstructed from,
//!   and with what settings (`source.json`), so a folder can be reopened.
//! - `run`: the per-frame view of a reconstruction the page shows, from a
//!   [`reconstruct::Reconstruction`] or from the folder's files.
//! - `edits`: the corrections a person makes, saved at once and atomically
//!   to `corrections.csv`, with an undo.
//! - `frames`: frames decoded on demand, encoded as PNG, cached and
//!   prefetched so stepping does not wait.
//! - `session`: all of it for one folder, and the re-run that reuses the
//!   camera trajectory.
//! - `api`: the HTTP routes (a pure function of a request, so tests call
//!   it without a socket); `server`: the small HTTP server around it.
//! - `report`: `report.html` for any reconstruction folder, with the mosaic.

pub mod api;
pub mod edits;
mod error;
pub mod frames;
pub mod report;
pub mod run;
pub mod server;
pub mod session;
pub mod source;

pub use error::ReviewError;
pub use session::Session;
pub use source::Source;

/// An RGB (3 bytes a pixel) or grey image as PNG bytes.
pub fn encode_png(width_px: u32, height_px: u32, rgb: bool, pixels: &[u8]) -> Result<Vec<u8>, ReviewError> {
    let mut bytes = Vec::with_capacity(pixels.len() / 2);
    let mut encoder = png::Encoder::new(&mut bytes, width_px, height_px);
    encoder.set_color(if rgb {
        png::ColorType::Rgb
    } else {
        png::ColorType::Grayscale
    });
    encoder.set_depth(png::BitDepth::Eight);
    // Speed over size: a frame travels over the loopback, not the internet.
    encoder.set_compression(png::Compression::Fast);
    let error = |e: png::EncodingError| ReviewError::Invalid {
        what: "PNG encoding",
        message: e.to_string(),
    };
    let mut writer = encoder.write_header().map_err(error)?;
    writer.write_image_data(pixels).map_err(error)?;
    writer.finish().map_err(error)?;
    Ok(bytes)
}
