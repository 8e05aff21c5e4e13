//! The flags every run of the real-time loop takes, whether its world is the
//! simulator (`simulate`) or a recording played back (`replay`): the file
//! laid over the tracker's settings, how the walker is first found, and the
//! output folder. One `clap::Args` group flattened into both, so the two
//! commands spell and parse them alike; each words its own help where the
//! meaning differs (`replay`'s `mut_arg`s).

use std::path::PathBuf;

use experiment::Start;
use geometry::Vec2;

/// `--config`, `--acquire`, `--start-pixel`, `--out`, `--overwrite`.
#[derive(clap::Args)]
pub struct LoopArgs {
    /// TOML file overriding the scenario's keys, and the tracker's under [tracker].
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Find the walker by frame differencing when it first moves, instead of
    /// starting from the centre of the first frame (where it was put down).
    #[arg(long, conflicts_with = "start_pixel")]
    acquire: bool,
    /// Start from this pixel of the first frame (column,row) instead of its centre.
    #[arg(long, value_name = "U,V", value_parser = parse_pixel)]
    start_pixel: Option<(f64, f64)>,
    /// Output folder: recording.mcap, summary.json, log.csv.
    #[arg(long, short = 'o', value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the files of an existing, non-empty --out folder.
    #[arg(long)]
    pub overwrite: bool,
}

impl LoopArgs {
    /// How the loop finds the walker first: the pixel given, by frame
    /// differencing, or at the first frame's centre.
    pub fn start(&self) -> Start {
        match (&self.start_pixel, self.acquire) {
            (Some((u, v)), _) => Start::Pixel(Vec2::new(*u, *v)),
            (None, true) => Start::Acquire,
            (None, false) => Start::Centre,
        }
    }

    /// The start the flags give (`--start-pixel`, `--acquire`), `None`
    /// without either (`replay` then takes the recording's own).
    pub fn start_given(&self) -> Option<Start> {
        (self.start_pixel.is_some() || self.acquire).then(|| self.start())
    }
}

/// `U,V` as two numbers.
fn parse_pixel(text: &str) -> Result<(f64, f64), String> {
    let parse = |part: &str| {
        part.trim()
            .parse::<f64>()
            .map_err(|_| format!("`{part}` is not a number"))
    };
    match text.split_once(',') {
        Some((u, v)) => Ok((parse(u)?, parse(v)?)),
        None => Err(format!("`{text}` is not a pixel: write column,row, e.g. 256,256")),
    }
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use super::*;
    use crate::{Cli, Command};

    fn parsed(line: &[&str]) -> Result<LoopArgs, clap::Error> {
        let cli = Cli::try_parse_from(line)?;
        match cli.command {
            Command::Simulate(args) => Ok(args.run),
            Command::Replay(args) => Ok(args.run),
            _ => panic!("{line:?} is neither simulate nor replay"),
        }
    }

    #[test]
    fn simulate_and_replay_read_the_shared_flags_alike() {
        for head in [
            &["walkertrack", "simulate", "--scenario", "atta"][..],
            &["walkertrack", "replay", "run/recording.mcap"][..],
        ] {
            let line = |tail: &[&'static str]| [head, tail].concat();
            let args = parsed(&line(&["--out", "o", "--start-pixel", "10, 20.5"])).unwrap();
            assert_eq!(args.start(), Start::Pixel(Vec2::new(10.0, 20.5)), "{head:?}");
            assert_eq!(args.out, PathBuf::from("o"));
            assert!(!args.overwrite && args.config.is_none());
            let args = parsed(&line(&[
                "--out",
                "o",
                "--acquire",
                "--overwrite",
                "--config",
                "t.toml",
            ]))
            .unwrap();
            assert_eq!(args.start(), Start::Acquire);
            assert!(args.overwrite);
            assert_eq!(args.config, Some(PathBuf::from("t.toml")));
            assert_eq!(parsed(&line(&["--out", "o"])).unwrap().start(), Start::Centre);
            let both = parsed(&line(&["--out", "o", "--acquire", "--start-pixel", "1,2"]));
            assert_eq!(
                both.err().map(|e| e.kind()),
                Some(clap::error::ErrorKind::ArgumentConflict)
            );
            let bad = parsed(&line(&["--out", "o", "--start-pixel", "12"]))
                .err()
                .unwrap();
            assert!(bad.to_string().contains("write column,row"), "{bad}");
            assert!(parsed(&line(&["--acquire"])).is_err(), "--out is required");
        }
    }

    #[test]
    fn each_command_keeps_its_own_help_for_the_shared_flags() {
        let mut cli = Cli::command();
        cli.build();
        let help = |command: &str, flag: &str| {
            let sub = cli.find_subcommand(command).unwrap();
            let arg = sub.get_arguments().find(|a| a.get_id() == flag).unwrap();
            arg.get_help().map(|h| h.to_string()).unwrap_or_default()
        };
        assert!(help("simulate", "config").contains("overriding the scenario's keys"));
        assert!(help("replay", "config").contains("laid over the recording's settings"));
        assert!(help("simulate", "acquire").contains("when it first moves"));
        assert!(help("replay", "acquire").contains("as the recording says its run started"));
        assert!(help("simulate", "start_pixel").contains("instead of its centre"));
        assert!(help("replay", "start_pixel").contains("as the recording says its run started"));
        assert!(help("replay", "out").contains("replay.json"));
        assert_eq!(help("simulate", "overwrite"), help("replay", "overwrite"));
    }
}
