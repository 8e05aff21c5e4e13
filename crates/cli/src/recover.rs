//! `walkertrack recover IN OUT`: a clean, whole recording written from what
//! a cut or damaged one still holds (`recording::recover`), and what was
//! recovered and lost said; also the words `inspect` and `reconstruct` use
//! for the frames damage cost.

use std::path::PathBuf;

use recording::DamagedFrames;

#[derive(clap::Args)]
pub struct Args {
    /// The cut or damaged recording (left as it is).
    #[arg(value_name = "IN")]
    input: PathBuf,
    /// The clean recording to write (a new file; never IN, never through a symbolic link).
    #[arg(value_name = "OUT")]
    output: PathBuf,
    /// Replace OUT if it is an existing file.
    #[arg(long)]
    overwrite: bool,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let report = recording::recover(&args.input, &args.output, args.overwrite)?;
    eprintln!(
        "walkertrack: wrote {} ({} frames in {} chunks, {} bytes), whole and indexed",
        report.output.display(),
        report.frames,
        report.chunks,
        report.bytes
    );
    match &report.problem {
        None => eprintln!(
            "walkertrack: {} was sound: nothing was lost",
            args.input.display()
        ),
        Some(problem) => {
            eprintln!("walkertrack: {}: {problem}", args.input.display());
            for line in describe_damaged(&report.damaged_frames) {
                eprintln!("walkertrack: lost {line}");
            }
            if report.truncated {
                eprintln!(
                    "walkertrack: {} was cut off: what came after its last whole chunk is lost",
                    args.input.display()
                );
            }
        }
    }
    Ok(())
}

/// One line per damaged stretch: which frames, how many, why.
pub fn describe_damaged(damaged: &[DamagedFrames]) -> Vec<String> {
    damaged
        .iter()
        .map(|d| {
            let which = match (d.first_frame, d.last_frame) {
                (Some(first), Some(last)) if first == last => format!("frame {first}"),
                (Some(first), Some(last)) => format!("frames {first} to {last}"),
                (Some(first), None) => format!("frames from {first} to the end"),
                _ => format!("frames before position {}", d.before_position),
            };
            let how_many = match d.frames {
                Some(n) => format!("{n} frames"),
                None => "how many is not known".to_string(),
            };
            format!("{which} ({how_many}): {}", d.reason)
        })
        .collect()
}
