//! Batches through the binary (issue 17, items 1 and 6): `reconstruct`
//! over a folder and a pattern of recordings, one run failing and the rest
//! done, runs.csv; the refusal of a second batch over the first without
//! `--overwrite`; `analyze --separate` over the reconstructions; the Slurm
//! scripts, run here as Slurm would run them (each array task with its
//! `SLURM_ARRAY_TASK_ID`, then the gather), and on a one-node Slurm where
//! `tools/slurm_local.sh` can start one.

use std::path::Path;
use std::process::Command;

mod common;
use common::{ok, s, scratch, simulate, stderr, text, walkertrack};

/// One line of RFC 4180 CSV (quoted fields, doubled quotes; the tests'
/// values hold no line breaks).
fn fields(line: &str) -> Vec<String> {
    let (mut out, mut field, mut quoted) = (vec![], String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    out.push(field);
    out
}

/// runs.csv's header and rows.
fn table(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines().map(fields);
    let header = lines.next().unwrap();
    let rows: Vec<Vec<String>> = lines.collect();
    assert!(rows.iter().all(|r| r.len() == header.len()), "{text}");
    (header, rows)
}

/// One column of every row.
fn column<'a>(header: &[String], rows: &'a [Vec<String>], name: &str) -> Vec<&'a str> {
    rows.iter().map(|r| cell(header, r, name)).collect()
}

fn cell<'a>(header: &[String], row: &'a [String], column: &str) -> &'a str {
    let k = header
        .iter()
        .position(|c| c == column)
        .unwrap_or_else(|| panic!("no {column} in {header:?}"));
    &row[k]
}

/// Two 6 s recordings, archive/a and archive/b (both `recording.mcap`), and
/// a third that is not a recording at all.
fn archive(dir: &Path) -> std::path::PathBuf {
    let archive = dir.join("archive");
    for (name, seed) in [("a", 1), ("b", 2)] {
        ok(&simulate(&archive.join(name), seed, "6"));
        // Only the recording is an input; the run's other files stay.
        assert!(archive.join(name).join("recording.mcap").is_file());
    }
    std::fs::create_dir_all(archive.join("c")).unwrap();
    std::fs::write(archive.join("c/recording.mcap"), b"not a recording").unwrap();
    archive
}

#[test]
fn a_folder_of_recordings_is_a_batch_that_survives_a_bad_input() {
    let dir = scratch("folder");
    let archive = archive(&dir);
    let out = dir.join("res");
    let o = walkertrack(&[
        "reconstruct",
        s(&archive),
        "--out",
        s(&out),
        "--jobs",
        "2",
        "--quiet",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "one input is bad: {e}");
    assert!(e.contains("1 of 3 runs failed (the others are done)"), "{e}");
    assert!(e.contains("c/recording.mcap: not a recording"), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    for name in ["a-recording", "b-recording"] {
        assert!(out.join(name).join("trajectory.csv").is_file(), "{name}: {e}");
    }
    assert!(!out.join("c-recording").exists(), "a failed run leaves no folder");

    let (header, rows) = table(&out.join("runs.csv"));
    assert_eq!(&header[..5], ["run", "input", "status", "error", "trajectory"]);
    assert_eq!(rows.len(), 3);
    let status = column(&header, &rows, "status");
    assert_eq!(status, ["ok", "ok", "failed"]);
    for (row, name) in rows.iter().zip(["a-recording", "b-recording"]) {
        assert_eq!(cell(&header, row, "run"), name);
        assert_eq!(cell(&header, row, "trajectory"), format!("{name}/trajectory.csv"));
        // The figures are those of the run's own reconstruction.json.
        let json = common::json_file(&out.join(name).join("reconstruction.json"));
        assert_eq!(
            cell(&header, row, "reconstruction.frames"),
            json["frames"].to_string()
        );
        assert_eq!(
            cell(&header, row, "reconstruction.walker_path_m"),
            json["walker_path_m"].to_string()
        );
    }
    assert!(cell(&header, &rows[2], "error").contains("not a recording"));
    assert_eq!(cell(&header, &rows[2], "reconstruction.frames"), "");

    // Again into the same folder: refused before any work, naming all.
    let o = walkertrack(&["reconstruct", s(&archive), "--out", s(&out), "--quiet"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("a-recording") && e.contains("b-recording") && e.contains("runs.csv"),
        "{e}"
    );
    assert!(
        e.contains("nothing was started") && e.contains("--overwrite"),
        "{e}"
    );

    // A quoted pattern, expanded by walkertrack, the good two only.
    let pattern = archive.join("[ab]").join("*.mcap");
    let again = dir.join("again");
    let o = walkertrack(&["reconstruct", s(&pattern), "-o", s(&again), "-q", "--json"]);
    ok(&o);
    let (header, rows) = table(&again.join("runs.csv"));
    assert_eq!(rows.len(), 2);
    // --json: the same rows on standard output, nothing else there.
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    let printed = printed.as_array().unwrap();
    assert_eq!(printed.len(), 2);
    for (object, row) in printed.iter().zip(&rows) {
        for column in ["run", "status", "reconstruction.frames"] {
            assert_eq!(object[column].as_str(), Some(cell(&header, row, column)));
        }
    }

    // Their analyses, each on its own, with the reconstructions' figures
    // beside the analyses'.
    let analyses = dir.join("analyses");
    let o = walkertrack(&[
        "analyze",
        s(&again),
        "--separate",
        "--no-plots",
        "--out",
        s(&analyses),
    ]);
    ok(&o);
    let (header, rows) = table(&analyses.join("runs.csv"));
    assert_eq!(rows.len(), 2);
    for (row, name) in rows
        .iter()
        .zip(["a-recording-trajectory", "b-recording-trajectory"])
    {
        assert_eq!(cell(&header, row, "run"), name);
        let json = common::json_file(&analyses.join(name).join("analysis.json"));
        assert_eq!(cell(&header, row, "analysis.gamma"), json["gamma"].to_string());
        assert!(!cell(&header, row, "reconstruction.frames").is_empty());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn batch_inputs_are_refused_clearly() {
    let dir = scratch("refused");
    let out = dir.join("o");
    let pattern = dir.join("none-*.mcap");
    let o = walkertrack(&["reconstruct", s(&pattern), "--out", s(&out)]);
    assert!(stderr(&o).contains("matches no file or folder"), "{}", stderr(&o));
    std::fs::create_dir_all(dir.join("empty")).unwrap();
    let o = walkertrack(&["reconstruct", s(&dir.join("empty")), "--out", s(&out)]);
    assert!(
        stderr(&o).contains("no recordings (.mcap), videos"),
        "{}",
        stderr(&o)
    );
    for name in ["x.mcap", "y.mcap"] {
        std::fs::write(dir.join(name), b"").unwrap();
    }
    let o = walkertrack(&[
        "reconstruct",
        s(&dir.join("x.mcap")),
        s(&dir.join("y.mcap")),
        "--out",
        s(&out),
        "--start-pixel",
        "1,2",
    ]);
    assert!(
        stderr(&o).contains("--start-pixel belongs to one input"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `script` with bash as Slurm would, with `env`.
fn bash(script: &Path, env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new("bash");
    c.arg(script);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

#[test]
fn slurm_scripts_run_each_task_and_gather_runs_csv() {
    let dir = scratch("slurm");
    let archive = archive(&dir);
    let out = dir.join("cluster");
    let o = walkertrack(&[
        "batch",
        "--slurm",
        s(&archive),
        "--out",
        s(&out),
        "--cpus-per-task",
        "2",
        "--partition",
        "short",
        "--",
        "--camera",
        "fused",
    ]);
    ok(&o);
    let slurm = out.join("slurm");
    let array = std::fs::read_to_string(slurm.join("reconstruct-0.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --cpus-per-task=2",
        "#SBATCH --mem=1G",
        "#SBATCH --time=00:10:00",
        "#SBATCH --partition=short",
        "'--camera' 'fused'",
    ] {
        assert!(array.contains(line), "`{line}` not in:\n{array}");
    }
    let gather = std::fs::read_to_string(slurm.join("gather.sbatch")).unwrap();
    assert!(gather.contains("batch --gather"), "{gather}");
    let submit = std::fs::read_to_string(slurm.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterany:"), "{submit}");
    for script in ["reconstruct-0.sbatch", "gather.sbatch", "submit.sh"] {
        let o = Command::new("bash")
            .arg("-n")
            .arg(slurm.join(script))
            .output()
            .unwrap();
        assert!(o.status.success(), "{script}: {}", text(&o));
    }
    // A bad argument for the runs is refused here, not on every node.
    let o = walkertrack(&[
        "batch",
        "--slurm",
        s(&archive),
        "--out",
        s(&dir.join("x")),
        "--",
        "--camera",
        "gps",
    ]);
    assert!(stderr(&o).contains("the arguments after `--`"), "{}", stderr(&o));
    let o = walkertrack(&[
        "batch",
        "--slurm",
        s(&archive),
        "--out",
        s(&dir.join("x")),
        "--",
        "--threads",
        "2",
    ]);
    assert!(stderr(&o).contains("--threads"), "{}", stderr(&o));
    assert!(!dir.join("x").exists());

    // Each task as Slurm runs it, then the gather.
    for task in ["0", "1", "2"] {
        let o = bash(
            &slurm.join("reconstruct-0.sbatch"),
            &[("SLURM_ARRAY_TASK_ID", task), ("SLURM_CPUS_PER_TASK", "1")],
        );
        assert_eq!(o.status.success(), task != "2", "task {task}: {}", text(&o));
    }
    assert!(std::fs::read_to_string(slurm.join("failed/c-recording"))
        .unwrap()
        .contains("not a recording"));
    let o = bash(&slurm.join("gather.sbatch"), &[]);
    assert_eq!(o.status.code(), Some(1), "one run failed: {}", text(&o));
    let (header, rows) = table(&out.join("runs.csv"));
    let status = column(&header, &rows, "status");
    assert_eq!(status, ["ok", "ok", "failed"]);
    assert!(cell(&header, &rows[2], "error").contains("not a recording"));
    assert!(!cell(&header, &rows[0], "reconstruction.frames").is_empty());

    // Written again only with --overwrite.
    let o = walkertrack(&["batch", "--slurm", s(&archive), "--out", s(&out)]);
    assert!(stderr(&o).contains("--overwrite"), "{}", stderr(&o));

    slurm_for_real(&dir, &archive);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same batch submitted to a one-node Slurm started by
/// `tools/slurm_local.sh`, where slurm-wlm and munge are installed;
/// skipped, saying so, where it cannot start one (its exit status 3).
fn slurm_for_real(dir: &Path, archive: &Path) {
    let out = dir.join("on-slurm");
    ok(&walkertrack(&[
        "batch",
        "--slurm",
        s(archive),
        "--out",
        s(&out),
        "--cpus-per-task",
        "1",
    ]));
    let tool = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tools/slurm_local.sh");
    let o = Command::new("bash")
        .arg(&tool)
        .arg("run")
        .arg(dir.join("slurm-state"))
        .arg(out.join("slurm/submit.sh"))
        .output()
        .unwrap();
    if o.status.code() == Some(3) {
        eprintln!("skipped: the batch on a one-node Slurm: {}", stderr(&o).trim());
        return;
    }
    assert!(o.status.success(), "{}", text(&o));
    let (header, rows) = table(&out.join("runs.csv"));
    let status = column(&header, &rows, "status");
    assert_eq!(status, ["ok", "ok", "failed"], "{}", text(&o));
    assert!(cell(&header, &rows[2], "error").contains("not a recording"));
}
