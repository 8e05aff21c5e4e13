//! The command line's one grammar, checked over every subcommand's clap
//! definition (issue 17, item 4): help on every flag; `--out` is `-o` and
//! `--quiet` is `-q` wherever they are, and those letters mean nothing
//! else; a command that writes into `--out` takes `--overwrite`, and one
//! that takes `--overwrite` writes into `--out`; every command has `--out`
//! and a summary (`--json` and `--quiet`, `output::Summary`) unless it is
//! named below with the reason it has none; one name per concept (the names
//! other tools give our concepts are refused). `tests/grammar.rs` runs every
//! command with `--json` and `-q` through the binary.

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    use crate::Cli;

    /// Names that mean one of our concepts under another name, and ours.
    const OTHER_NAMES: &[(&str, &str)] = &[
        ("step", "turn-step"),
        ("output", "out"),
        ("outdir", "out"),
        ("output-dir", "out"),
        ("force", "overwrite"),
        ("silent", "quiet"),
        ("nthreads", "threads"),
    ];

    /// The commands with no summary for `--json`, and why. A new command
    /// is not here: it has a summary, or is added with its reason.
    const NO_SUMMARY: &[(&str, &str)] = &[
        (
            "completions",
            "its output is the script asked for, on standard output",
        ),
        (
            "scenarios",
            "its output is the list or the TOML asked for, on standard output",
        ),
        (
            "review",
            "serves the review page until stopped; the corrections are saved in DIR",
        ),
        (
            "lcd",
            "serves the screen's page until stopped; what it showed is DIR/shown.csv",
        ),
    ];

    /// The commands that write no files, or not into a folder of their
    /// choosing, so have no `--out`, and why.
    const NO_OUT: &[(&str, &str)] = &[
        ("inspect", "reads recordings and writes nothing"),
        (
            "station",
            "serves the robots' pages and relays their commands; records nothing (each robot records its own run)",
        ),
        (
            "calibrate radius",
            "prints the robot.toml lines to paste; writes nothing",
        ),
        (
            "calibrate separation",
            "prints the robot.toml lines to paste; writes nothing",
        ),
        (
            "calibrate umbmark",
            "prints the robot.toml lines to paste; writes nothing",
        ),
        (
            "calibrate scale",
            "prints the robot.toml lines to paste; writes nothing",
        ),
        (
            "calibrate offset",
            "prints the robot.toml lines to paste; writes nothing",
        ),
        ("completions", "prints the script; writes nothing"),
        ("scenarios", "prints the presets; writes nothing"),
        (
            "report",
            "writes report.html into the reconstruction folder it reports on, made again from it each time",
        ),
    ];

    /// Every subcommand under `cmd`, nested ones too, with its path; not
    /// clap's own `help`.
    fn commands(cmd: &clap::Command, path: &str, out: &mut Vec<(String, clap::Command)>) {
        for sub in cmd.get_subcommands().filter(|sub| sub.get_name() != "help") {
            let name = format!("{path} {}", sub.get_name());
            commands(sub, &name, out);
            out.push((name, sub.clone()));
        }
    }

    /// What breaks the grammar in `root`'s subcommands, one line each;
    /// `no_summary` and `no_out` are the commands excused (`NO_SUMMARY`,
    /// `NO_OUT`).
    fn problems(
        mut root: clap::Command,
        no_summary: &[(&str, &str)],
        no_out: &[(&str, &str)],
    ) -> Vec<String> {
        root.build();
        let mut all = vec![];
        commands(&root, root.get_name(), &mut all);
        let mut problems = vec![];
        let root_name = format!("{} ", root.get_name());
        let short = |name: &str| name.strip_prefix(&root_name).unwrap_or(name).to_string();
        let has = |cmd: &clap::Command, long: &str| cmd.get_arguments().any(|a| a.get_long() == Some(long));
        // A list that names what is gone, or excuses what complies, is no longer true.
        for (list, what, flag) in [(no_summary, "NO_SUMMARY", "json"), (no_out, "NO_OUT", "out")] {
            for (listed, _) in list {
                match all.iter().find(|(name, _)| short(name) == *listed) {
                    None => problems.push(format!("{what}: `{listed}` is no command")),
                    Some((_, cmd)) if has(cmd, flag) => {
                        problems.push(format!("{what}: `{listed}` has --{flag}: take it off the list"))
                    }
                    Some(_) => {}
                }
            }
        }
        let excused =
            |list: &[(&str, &str)], name: &str| list.iter().any(|(listed, _)| *listed == short(name));
        for (name, cmd) in &all {
            let has = |long: &str| has(cmd, long);
            if has("out") && !has("overwrite") {
                problems.push(format!("{name}: --out without --overwrite"));
            }
            if has("overwrite") && !has("out") {
                problems.push(format!("{name}: --overwrite without --out"));
            }
            let leaf = cmd.get_subcommands().next().is_none();
            if leaf && !has("json") && !excused(no_summary, name) {
                problems.push(format!(
                    "{name}: no --json (flatten output::Summary, or say in NO_SUMMARY why it has no summary)"
                ));
            }
            if has("json") && !has("quiet") {
                problems.push(format!("{name}: --json without --quiet"));
            }
            if leaf && !has("out") && !excused(no_out, name) {
                problems.push(format!(
                    "{name}: no --out (give it one, or say in NO_OUT why it writes no files)"
                ));
            }
            for arg in cmd.get_arguments() {
                let id = arg.get_id().as_str();
                if id == "help" || id == "version" {
                    continue;
                }
                let long = arg.get_long().unwrap_or("");
                let flag = if long.is_empty() {
                    format!("<{id}>")
                } else {
                    format!("--{long}")
                };
                if arg.get_help().is_none() && arg.get_long_help().is_none() {
                    problems.push(format!("{name} {flag}: no help"));
                }
                for (letter, owner) in [('o', "out"), ('q', "quiet")] {
                    if long == owner && arg.get_short() != Some(letter) {
                        problems.push(format!("{name} {flag}: not -{letter}"));
                    }
                    if long != owner && arg.get_short() == Some(letter) {
                        problems.push(format!("{name} {flag}: -{letter} is --{owner}'s"));
                    }
                }
                if let Some((_, ours)) = OTHER_NAMES.iter().find(|(other, _)| *other == long) {
                    problems.push(format!("{name} {flag}: call it --{ours}"));
                }
            }
        }
        problems
    }

    #[test]
    fn every_subcommand_speaks_one_grammar() {
        let cli = Cli::command();
        assert!(cli.get_subcommands().count() >= 15);
        let found = problems(cli, NO_SUMMARY, NO_OUT);
        assert!(
            found.is_empty(),
            "the command line's grammar:\n{}",
            found.join("\n")
        );
    }

    #[test]
    fn each_rule_catches_what_breaks_it() {
        #[derive(clap::Parser)]
        struct Root {
            #[command(subcommand)]
            command: Sub,
        }
        #[derive(clap::Subcommand)]
        enum Sub {
            /// A command breaking every rule.
            Bad {
                #[arg(long, short = 'q')]
                out: Option<String>,
                /// Turn step.
                #[arg(long)]
                step: Option<f64>,
                /// Quiet, without its letter.
                #[arg(long)]
                quiet: bool,
            },
            /// A command with a summary but no quiet, replacing but writing nowhere.
            Worse {
                /// The summary.
                #[arg(long)]
                json: bool,
                /// Replace.
                #[arg(long)]
                overwrite: bool,
            },
        }
        let found = problems(
            <Root as CommandFactory>::command(),
            &[("gone", "a command taken out")],
            &[("bad", "has --out after all")],
        );
        assert_eq!(
            found,
            [
                "NO_SUMMARY: `gone` is no command",
                "NO_OUT: `bad` has --out: take it off the list",
                "walkertrack bad: --out without --overwrite",
                "walkertrack bad: no --json (flatten output::Summary, or say in NO_SUMMARY why it has no summary)",
                "walkertrack bad --out: no help",
                "walkertrack bad --out: not -o",
                "walkertrack bad --out: -q is --quiet's",
                "walkertrack bad --step: call it --turn-step",
                "walkertrack bad --quiet: not -q",
                "walkertrack worse: --overwrite without --out",
                "walkertrack worse: --json without --quiet",
                "walkertrack worse: no --out (give it one, or say in NO_OUT why it writes no files)",
            ]
        );
    }
}
