//! `walkertrack inspect FILE...`: what a recording holds, whether it was cut
//! off or damaged and how much of it was recovered, as text or `--json`.
//! Every chunk is read and checked against its CRC (a pass over the file), so
//! "complete" is said only of a file that is whole and undamaged. One file
//! that cannot be read does not stop the others; it sets the exit code, and
//! `--json` lists it with its error (`{"path", "error"}`) rather than
//! leaving it out.

use std::path::{Path, PathBuf};

use anyhow::Context;
use recording::{Inspection, Recording};

use crate::output::print_stdout;

#[derive(clap::Args)]
pub struct Args {
    /// Recordings (`recording.mcap`) to describe.
    #[arg(required = true, value_name = "FILE")]
    files: Vec<PathBuf>,
    /// --json (one object per file; an array for several files), --quiet
    /// (the description on standard output is what was asked for and stays).
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inspections = Vec::new();
    let mut entries = Vec::new();
    let mut failures = 0;
    for path in &args.files {
        match open(path) {
            Ok(recording) => {
                let inspection = Inspection::of(&recording);
                entries.push(serde_json::to_value(&inspection).context("cannot write JSON")?);
                inspections.push(inspection);
            }
            Err(e) => {
                let message = crate::output::error_message(&e);
                eprintln!("walkertrack: error: {message}");
                entries.push(serde_json::json!({
                    "path": path.display().to_string(),
                    "error": message,
                }));
                failures += 1;
            }
        }
    }
    if args.summary.json {
        let text = match entries.as_slice() {
            [one] => serde_json::to_string_pretty(one),
            many => serde_json::to_string_pretty(many),
        }
        .context("cannot write JSON")?;
        print_stdout(&format!("{text}\n"))?;
    } else {
        let text: String = inspections.iter().map(describe).collect();
        print_stdout(&text)?;
    }
    anyhow::ensure!(
        failures == 0,
        "{failures} of {} files could not be read",
        args.files.len()
    );
    Ok(())
}

/// The recording at `path`; a folder is named as one (with the recording
/// it probably holds), not blamed for its magic bytes.
fn open(path: &Path) -> anyhow::Result<Recording> {
    if path.is_dir() {
        let inside = path.join(experiment::RECORDING_FILE);
        if inside.is_file() {
            anyhow::bail!(
                "{} is a folder, not a recording; its recording is {}",
                path.display(),
                inside.display()
            );
        }
        anyhow::bail!(
            "{} is a folder, not a recording; give a recording file (recording.mcap)",
            path.display()
        );
    }
    Ok(Recording::open_verified(path)?)
}

fn describe(i: &Inspection) -> String {
    let c = &i.calibration;
    let mut text = format!(
        "{}\n  written by walkertrack {} ({}{})\n  {} frames over {:.2} s, {:.2} fps ({}x{} px)\n",
        i.path,
        i.software_version,
        i.source,
        i.seed.map(|s| format!(", seed {s}")).unwrap_or_default(),
        i.frames,
        i.duration_s,
        i.fps,
        c.width_px,
        c.height_px,
    );
    text += &format!(
        "  calibration: {:.4} mm/px, camera offset {:.3} m, wheels r = {:.4} m, separation {:.4} m, {} ticks/rev ({}-bit counters)\n",
        c.m_per_px * 1e3,
        c.camera_offset_m,
        c.wheel_radius_m,
        c.wheel_separation_m,
        c.ticks_per_rev,
        c.counter_bits
    );
    text += "  channels:\n";
    for channel in &i.channels {
        text += &format!(
            "    {:<20} {:>8} messages  {} ({})\n",
            channel.topic, channel.messages, channel.schema_name, channel.message_encoding
        );
    }
    if i.gaps.is_empty() {
        text += "  gaps: none\n";
    } else {
        let missing: u64 = i.gaps.iter().map(|g| g.missing_frames).sum();
        text += &format!("  gaps: {} (about {missing} frames dropped)\n", i.gaps.len());
        for gap in i.gaps.iter().take(10) {
            text += &format!(
                "    after frame {} : {:.3} s -> {:.3} s, {} missing\n",
                gap.after_position, gap.from_s, gap.to_s, gap.missing_frames
            );
        }
    }
    if i.truncated {
        text += &format!(
            "  CUT OFF: recovered {} frames in {} chunks, {} of {} bytes\n",
            i.recovered_frames, i.recovered_chunks, i.recovered_bytes, i.file_bytes
        );
    }
    if i.damaged {
        text += &format!(
            "  DAMAGED: recovered {} frames in {} chunks; `walkertrack recover` writes a clean copy\n",
            i.recovered_frames, i.recovered_chunks
        );
        for line in crate::recover::describe_damaged(&i.damaged_frames) {
            text += &format!("    lost {line}\n");
        }
    }
    if i.complete {
        text += "  complete (every chunk checked)\n";
    } else if !i.verified && !i.truncated && !i.damaged {
        text += "  whole (chunks not checked)\n";
    }
    if let Some(problem) = &i.problem {
        text += &format!("  note: {problem}\n");
    }
    text
}
