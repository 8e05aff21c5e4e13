//! `walkertrack recover IN OUT` (or `IN -o OUT`): a clean, whole recording
//! written from what a cut or damaged one still holds
//! (`recording::recover`), and what was recovered and lost said; also the
//! words `inspect` and `reconstruct` use for the frames damage cost.

use std::path::PathBuf;

use recording::DamagedFrames;

#[derive(clap::Args)]
pub struct Args {
    /// The cut or damaged recording (left as it is).
    #[arg(value_name = "IN")]
    input: PathBuf,
    /// The clean recording to write (a new file; never IN, never through a
    /// symbolic link); or give it as --out.
    #[arg(value_name = "OUT", required_unless_present = "out", conflicts_with = "out")]
    output: Option<PathBuf>,
    /// The clean recording to write (as OUT).
    #[arg(long, short = 'o', value_name = "FILE")]
    out: Option<PathBuf>,
    /// Replace OUT (or --out) if it is an existing file.
    #[arg(long)]
    overwrite: bool,
    /// --json (what was written and lost), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let Some(output) = args.output.as_ref().or(args.out.as_ref()) else {
        anyhow::bail!("give the clean recording to write: OUT, or --out FILE");
    };
    let report = recording::recover(&args.input, output, args.overwrite)?;
    let say = |text: String| args.summary.say(&text);
    say(format!(
        "wrote {} ({} frames in {} chunks, {} bytes), whole and indexed",
        report.output.display(),
        report.frames,
        report.chunks,
        report.bytes
    ));
    match &report.problem {
        None => say(format!("{} was sound: nothing was lost", args.input.display())),
        Some(problem) => {
            say(format!("{}: {problem}", args.input.display()));
            for line in describe_damaged(&report.damaged_frames) {
                say(format!("lost {line}"));
            }
            if report.truncated {
                say(format!(
                    "{} was cut off: what came after its last whole chunk is lost",
                    args.input.display()
                ));
            }
        }
    }
    args.summary.json(&serde_json::json!({
        "input": args.input.display().to_string(),
        "output": report.output.display().to_string(),
        "frames": report.frames,
        "chunks": report.chunks,
        "bytes": report.bytes,
        "truncated": report.truncated,
        "problem": report.problem,
        "damaged_frames": report.damaged_frames,
    }))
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
