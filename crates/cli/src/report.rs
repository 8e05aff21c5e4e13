//! `walkertrack report DIR`: `DIR/report.html` for any reconstruction
//! folder (analysed first when it has no analysis), with the floor's mosaic
//! and the frames to look at.

use std::path::PathBuf;

use anyhow::Context;
use reconstruct::mosaic::MosaicParams;

#[derive(clap::Args)]
pub struct Args {
    /// A reconstruction folder (trajectory.csv, camera.csv, reconstruction.json).
    #[arg(value_name = "DIR")]
    dir: PathBuf,
    /// The mosaic's longer side, pixels.
    #[arg(long, value_name = "PX", default_value_t = 2048)]
    mosaic_size: u32,
    /// Make the mosaic again even if DIR/mosaic.png exists.
    #[arg(long)]
    new_mosaic: bool,
    /// No mosaic (it needs the recording's frames).
    #[arg(long, conflicts_with = "new_mosaic")]
    no_mosaic: bool,
    /// --json (the page written, whether it analysed first, its notes), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let existing = args.dir.join(review::session::MOSAIC_PNG);
    let mosaic = if args.no_mosaic {
        None
    } else if existing.is_file() && !args.new_mosaic {
        Some(std::fs::read(&existing).with_context(|| format!("cannot read {}", existing.display()))?)
    } else {
        let params = MosaicParams {
            max_side_px: args.mosaic_size,
            ..Default::default()
        };
        match review::report::make_mosaic(&args.dir, &params) {
            Ok(png) => Some(png),
            Err(e) => {
                eprintln!("walkertrack: note: no mosaic: {e}");
                None
            }
        }
    };
    let written = review::report::write_report(&args.dir, mosaic.as_deref())
        .with_context(|| format!("cannot write the report of {}", args.dir.display()))?;
    for note in &written.notes {
        eprintln!("walkertrack: note: {note}");
    }
    args.summary.say(&format!(
        "wrote {}{}{}",
        written.path.display(),
        if written.analysed {
            " (analysed first: analysis.json)"
        } else {
            ""
        },
        if written.with_mosaic {
            ", with the mosaic"
        } else {
            ""
        }
    ));
    args.summary.json(&serde_json::json!({
        "report": written.path.display().to_string(),
        "analysed": written.analysed,
        "with_mosaic": written.with_mosaic,
        "notes": written.notes,
    }))
}
