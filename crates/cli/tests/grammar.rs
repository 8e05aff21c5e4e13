//! The command line's grammar through the binary (issue 17, item 4; the
//! clap definitions themselves are checked by `src/grammar.rs`):
//! `--version` names the commit, `completions SHELL` prints a script that
//! knows every subcommand and flag, `-o` and `-q` work where `--out` and
//! `--quiet` do; every summary is JSON on standard output with `--json`
//! and human text on standard error, and every progress bar ends at its
//! total.

use std::path::Path;

mod common;
use common::{ok, s, scratch, stderr, walkertrack};

#[test]
fn version_names_the_commit_it_was_built_from() {
    let o = walkertrack(&["--version"]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let inner = text
        .strip_prefix(&format!("walkertrack {} (", env!("CARGO_PKG_VERSION")))
        .and_then(|t| t.strip_suffix(')'))
        .unwrap_or_else(|| panic!("{text}"));
    let commit = inner.len() == 12 && inner.chars().all(|c| c.is_ascii_hexdigit());
    assert!(commit || inner == "commit unknown: built outside git", "{text}");
}

#[test]
fn completions_know_every_subcommand_and_flag() {
    let o = walkertrack(&["completions", "bash"]);
    ok(&o);
    let bash = String::from_utf8_lossy(&o.stdout);
    for word in [
        "reconstruct",
        "analyze",
        "batch",
        "completions",
        "--overwrite",
        "--slurm",
        "--turn-step",
    ] {
        assert!(bash.contains(word), "`{word}` not in bash's completions");
    }
    for shell in ["zsh", "fish", "elvish", "powershell"] {
        let o = walkertrack(&["completions", shell]);
        ok(&o);
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("reconstruct"),
            "{shell}"
        );
    }
    let o = walkertrack(&["completions", "tcsh"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("possible values: bash"), "{}", stderr(&o));
}

#[test]
fn short_out_and_quiet_work_as_the_long_ones() {
    let dir = scratch("short");
    let csv = dir.join("walk.csv");
    common::walk_csv(&csv, 5);
    let out = dir.join("o");
    ok(&walkertrack(&[
        "analyze",
        s(&csv),
        "-o",
        s(&out),
        "-q",
        "--no-plots",
    ]));
    assert!(out.join("analysis.json").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The leaf subcommands the binary lists in its help (nested ones as
/// `calibrate radius`; not clap's `help`), each with whether its own help
/// offers `--json`.
fn listed_commands(path: &[&str]) -> Vec<(String, bool)> {
    let mut args = path.to_vec();
    args.push("--help");
    let o = walkertrack(&args);
    ok(&o);
    let help = String::from_utf8_lossy(&o.stdout).into_owned();
    let Some(list) = help.split("Commands:\n").nth(1) else {
        return vec![(path.join(" "), help.contains("--json"))];
    };
    let names: Vec<String> = list
        .lines()
        .take_while(|l| l.starts_with("  "))
        // A name is indented by two; a description clap wraps (at the
        // terminal's width, or 100 columns without one) by more.
        .filter(|l| !l.starts_with("   "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    let mut found = vec![];
    for name in &names {
        let mut sub = path.to_vec();
        sub.push(name);
        found.extend(listed_commands(&sub));
    }
    found
}

/// A command of the summary test: its words, its arguments (split at
/// spaces; `{out}` is a fresh path per mode, `{NAME}` an input made
/// first); whether its standard output without `--json` is what it was
/// asked for (a description, robot.toml lines), and whether it also says a
/// summary on standard error then; the stages whose bars it draws; the
/// exit status it ends with.
struct Case {
    command: &'static str,
    args: &'static str,
    prints: bool,
    says: bool,
    bars: &'static [&'static str],
    code: i32,
}

fn case(command: &'static str, args: &'static str) -> Case {
    Case {
        command,
        args,
        prints: command == "inspect" || command.starts_with("calibrate"),
        // inspect's description on standard output is all it says.
        says: command != "inspect",
        bars: &[],
        code: 0,
    }
}

impl Case {
    fn bars(self, bars: &'static [&'static str]) -> Self {
        Self { bars, ..self }
    }
}

/// Frames of the `atta` robot turning in place at 0.25 rad/s for 2.4 s
/// (as `calibrate offset` wants them), as PNG in `dir/turn/`, and their
/// headings (radians from the first, one a line) in `dir/turn.txt`; the
/// camera's metres per pixel.
fn turn_in_place(dir: &Path) -> f64 {
    use hal::{Drive, FrameSource};
    let scenario = sim::Scenario::preset("atta").unwrap();
    let mut sim = sim::Simulator::new(&scenario).unwrap();
    let camera = *sim.camera_model();
    let turn = scenario.robot.drive.wheel_speeds(0.0, 0.25);
    let mut frame = hal::Frame::new(camera.width_px, camera.height_px);
    let start_rad = sim.robot_pose().theta;
    let mut headings = String::new();
    std::fs::create_dir_all(dir.join("turn")).unwrap();
    for k in 0..(2.4 * scenario.fps) as usize {
        sim.command(turn).unwrap();
        sim.next_frame(&mut frame).unwrap();
        headings += &format!("{}\n", sim.last_truth().unwrap().robot.theta - start_rad);
        let file = std::fs::File::create(dir.join(format!("turn/frame_{k:03}.png"))).unwrap();
        let mut png = png::Encoder::new(file, camera.width_px, camera.height_px);
        png.set_color(png::ColorType::Grayscale);
        png.write_header()
            .unwrap()
            .write_image_data(&frame.pixels)
            .unwrap();
    }
    std::fs::write(dir.join("turn.txt"), headings).unwrap();
    camera.m_per_px
}

/// The lines `walkertrack: WHAT: DONE/TOTAL UNIT` that a bar leaves on a
/// standard error that is no terminal, as (what, done, total).
fn bar_ends(stderr: &str) -> Vec<(String, u64, u64)> {
    stderr
        .lines()
        .filter_map(|l| {
            let rest = l.strip_prefix("walkertrack: ")?;
            let (what, count) = rest.split_once(": ")?;
            let (count, _unit) = count.split_once(' ')?;
            let (done, total) = count.split_once('/')?;
            Some((what.to_string(), done.parse().ok()?, total.parse().ok()?))
        })
        .collect()
}

/// Every subcommand with a summary, run three ways on quick inputs (a few
/// simulated seconds, their reconstruction, random walks): `--json` puts
/// one JSON object (an array of objects for several inputs) and nothing
/// else on standard output; `-q` leaves both outputs empty but for what the
/// command was asked for; plainly, the human summary is on standard error
/// alone, and each of the command's progress bars (tracking, reconstructing
/// one input or a batch, a validation's runs) ends at its total, not past
/// it. A command that takes `--json` and is not run here fails the test.
#[test]
fn every_summary_is_json_on_stdout_and_human_text_on_stderr() {
    let dir = scratch("summaries");
    let d = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let mut inputs: Vec<(String, String)> = vec![];
    for (k, name) in ["a1", "a2", "b1", "b2"].into_iter().enumerate() {
        let file = d(&format!("walks/{name}.csv"));
        common::walk_csv(Path::new(&file), k as u64 + 1);
        inputs.push((name.to_string(), file));
    }
    // The recordings and the reconstruction the later commands read.
    for seed in ["1", "2"] {
        let out = d(&format!("sim-{seed}"));
        let args = [
            "simulate",
            "--scenario",
            "atta",
            "--seed",
            seed,
            "--duration",
            "3",
            "-q",
            "-o",
        ];
        ok(&walkertrack(&[&args[..], &[&out]].concat()));
        inputs.push((format!("rec{seed}"), format!("{out}/recording.mcap")));
    }
    let recon = d("recon");
    ok(&walkertrack(&[
        "reconstruct",
        &d("sim-1/recording.mcap"),
        "-o",
        &recon,
        "-q",
    ]));
    inputs.push(("recon".into(), recon));
    ok(&walkertrack(&[
        "batch",
        "--slurm",
        &d("sim-1/recording.mcap"),
        &d("sim-2/recording.mcap"),
        "-o",
        &d("slurm"),
        "-q",
    ]));
    inputs.push(("slurm".into(), d("slurm")));
    let m_per_px = turn_in_place(&dir);
    inputs.push(("turn".into(), d("turn")));
    inputs.push(("turn_txt".into(), d("turn.txt")));
    inputs.push(("m_per_px".into(), m_per_px.to_string()));
    inputs.push((
        "robot_toml".into(),
        concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/robot.example.toml").into(),
    ));
    // Short drives of the simulated robot, for `calibrate drives`.
    let drive = |routine: &str, out: &str| {
        let args = format!(
            "drive {routine} --config {} --sim atta --pause 0.2 --duration 20 -q -o {out}",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/robot.example.toml")
        );
        ok(&walkertrack(&args.split(' ').collect::<Vec<_>>()));
    };
    drive("straight --distance 0.05", &d("drv-straight"));
    drive("spin --turns 0.1", &d("drv-spin"));
    inputs.push(("drv_straight".into(), d("drv-straight")));
    std::fs::write(d("drive.csv"), "0, 0.05, 0\n0.5, 0, 0\n").unwrap();
    inputs.push(("drv_script".into(), d("drive.csv")));
    inputs.push(("drv_spin".into(), d("drv-spin")));
    let mut cases = vec![
        case("demo", "--duration 3 -o {out}").bars(&["tracking", "reconstructing"]),
        case("validate", "--scenario lcd --runs 1 --duration 3 -o {out}").bars(&["validating"]),
        case("simulate", "--scenario atta --duration 2 -o {out}").bars(&["tracking"]),
        case("reconstruct", "{rec1} -o {out}").bars(&["reconstructing"]),
        // A batch: one object per run, one bar over the runs.
        case("reconstruct", "{rec1} {rec2} -o {out}").bars(&["reconstructing"]),
        case("analyze", "{recon}/trajectory.csv --no-plots -o {out}"),
        case(
            "analyze",
            "--separate {a1} {b1} --gamma-method ols --no-plots -o {out}",
        )
        .bars(&["analysing"]),
        case(
            "compare",
            "{a1} {a2} --vs {b1} {b2} --permutations 20 --no-plots -o {out}",
        ),
        case("inspect", "{rec1}"),
        case("recover", "{rec1} -o {out}.mcap"),
        case("replay", "{rec1} -o {out}"),
        case("report", "{recon} --no-mosaic"),
        case("sim-frames", "--scenario atta --frames 2 -o {out}"),
        case(
            "calibrate radius",
            "--distance 1 --ticks-right 3000 --ticks-left 3010",
        ),
        case(
            "calibrate separation",
            "--radius 0.03 --turns 3 --ticks-right 2000 --ticks-left -2000",
        ),
        case(
            "calibrate umbmark",
            "--separation 0.2 --cw 0.01,0.02 --ccw -0.01,0.03",
        ),
        case("calibrate scale", "--ruler 0,0,100,0 --distance 0.01"),
        case(
            "calibrate offset",
            "--frames {turn} --headings {turn_txt} --m-per-px {m_per_px}",
        ),
        case("batch", "--slurm {rec1} {rec2} -o {out}"),
        case(
            "drive straight",
            "--distance 0.03 --config {robot_toml} --sim atta --pause 0.2 -o {out}",
        ),
        case(
            "drive spin",
            "--turns 0.05 --config {robot_toml} --sim atta --pause 0.2 -o {out}",
        ),
        case(
            "drive square",
            "--side 0.05 --config {robot_toml} --sim atta --pause 0.2 -o {out}",
        ),
        case(
            "drive latency",
            "--steps 1 --config {robot_toml} --sim atta --pause 0.2 -o {out}",
        ),
        case(
            "drive manual",
            "--script {drv_script} --config {robot_toml} --sim atta -o {out}",
        ),
        // Writes its robot.toml: nothing to paste from standard output.
        Case {
            prints: false,
            ..case(
                "calibrate drives",
                "--config {robot_toml} --straight {drv_straight} --distance 0.05 --spin {drv_spin} --turns 0.1 -o {out}.toml",
            )
        },
        // A batch whose tasks never ran: every run failed, and the rows
        // still come out as JSON.
        Case {
            code: 1,
            ..case("batch", "--gather {slurm}")
        },
    ];
    let harness = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/build");
    if harness.join("harness").exists() && harness.join("walkertrack.elf").exists() {
        cases.push(case(
            "robot",
            "--config {robot_toml} --hil atta --start-when-acquired --duration 2 -o {out}",
        ));
    } else {
        eprintln!("robot not run: the simavr harness is not built (firmware/ci.sh)");
    }
    // Run only where the simavr harness is built; a server that runs until
    // it is stopped (its --json is the address and token it serves with:
    // tests/live.rs starts it and stops it).
    let not_run = ["robot", "station"];

    let listed = listed_commands(&[]);
    for (command, json) in &listed {
        let covered = cases.iter().any(|c| c.command == command) || not_run.contains(&command.as_str());
        assert!(
            !*json || covered,
            "`{command}` takes --json but this test does not run it: add a case"
        );
    }
    for (k, case) in cases.iter().enumerate() {
        let json_flag = listed.iter().any(|(c, json)| c == case.command && *json);
        assert!(json_flag, "`{}` has no --json in its help", case.command);
        for mode in ["json", "quiet", "plain"] {
            let out = d(&format!("out/{k}-{}-{mode}", case.command.replace(' ', "-")));
            let mut args: Vec<String> = case.command.split(' ').map(str::to_string).collect();
            for arg in case.args.split(' ') {
                let mut arg = arg.replace("{out}", &out);
                for (name, path) in &inputs {
                    arg = arg.replace(&format!("{{{name}}}"), path);
                }
                args.push(arg);
            }
            match mode {
                "json" => args.push("--json".into()),
                "quiet" => args.push("-q".into()),
                _ => {}
            }
            let argv: Vec<&str> = args.iter().map(String::as_str).collect();
            let o = walkertrack(&argv);
            let said = stderr(&o);
            let shown = args.join(" ");
            assert_eq!(o.status.code(), Some(case.code), "{shown}: {}", common::text(&o));
            let stdout = String::from_utf8_lossy(&o.stdout);
            match mode {
                "json" => {
                    let value: serde_json::Value = serde_json::from_str(&stdout)
                        .unwrap_or_else(|e| panic!("{shown}: stdout is not JSON ({e}): {stdout}"));
                    let objects = match &value {
                        serde_json::Value::Array(all) => !all.is_empty() && all.iter().all(|v| v.is_object()),
                        v => v.is_object(),
                    };
                    assert!(objects, "{shown}: not an object or an array of them: {stdout}");
                }
                "quiet" if case.code == 0 => {
                    assert!(said.is_empty(), "{shown}: -q, and stderr says: {said}");
                }
                _ => {}
            }
            if mode != "json" {
                assert_eq!(
                    !stdout.is_empty(),
                    case.prints,
                    "{shown}: stdout without --json: {stdout}"
                );
            }
            if mode == "plain" {
                assert_eq!(!said.is_empty(), case.says, "{shown}: stderr: {said}");
                let ends = bar_ends(&said);
                let drawn: Vec<&str> = ends.iter().map(|(what, _, _)| what.as_str()).collect();
                assert_eq!(drawn, case.bars, "{shown}: the bars drawn: {said}");
                // The demo's once counted past its end (1134/600).
                for (what, done, total) in &ends {
                    assert_eq!(done, total, "{shown}: the {what} bar ended at {done}/{total}");
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
