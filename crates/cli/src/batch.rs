//! Batches through the binary: `reconstruct` and `analyze --separate` over
//! many inputs hand each run's work to [`run`], which draws one bar over
//! the batch, says each run's notes and failures on their own lines, and
//! writes `DIR/runs.csv` (the `batch` library does the rest); and
//! `walkertrack batch --slurm` / `--gather`, the same batch on a Slurm
//! cluster (`docs/cluster.md`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Parser;
use experiment::{Progress, Stage};

use crate::output::{error_message, NewFolders};
use crate::progress::Bars;

/// How a batch is run and told.
pub struct BatchArgs<'a> {
    /// The batch's folder: one folder per run, and runs.csv.
    pub out: &'a Path,
    /// Runs at once.
    pub jobs: usize,
    /// No bar.
    pub quiet: bool,
    /// Replace existing runs' files and runs.csv.
    pub overwrite: bool,
    /// Print runs.csv's rows on standard output as JSON objects.
    pub json: bool,
    /// The bar's word for the work (`reconstructing`).
    pub what: &'static str,
}

/// Where a run's words go: its summary (`say`, nothing with `--quiet`)
/// and its warnings (`note`, always).
pub struct Voice<'a> {
    /// A line of the run's summary.
    pub say: &'a (dyn Fn(&str) + Sync),
    /// A warning about the run (a cut-off input, frames skipped).
    pub note: &'a (dyn Fn(&str) + Sync),
}

/// A run's work: its files into `run.out`, its words to the voice.
pub type Work<'a> = dyn Fn(&batch::Run, &Voice) -> anyhow::Result<()> + Sync + 'a;

/// Runs `runs` (`args.jobs` at a time), each failure said and the others
/// done, then writes `runs.csv`; fails at the end if any run failed.
/// Occupied run folders and an existing runs.csv are refused, all of them
/// named, before any run starts (unless `--overwrite`).
pub fn run(args: &BatchArgs, runs: &[batch::Run], work: &Work) -> anyhow::Result<()> {
    let table = args.out.join(batch::RUNS_CSV);
    batch::check_outputs(runs, std::slice::from_ref(&table), args.overwrite)?;
    let _new_folders = NewFolders::note(args.out);
    // The batch's own folder may be a link (to a scratch disk): the runs'
    // folders in it are walkertrack's, each checked by its run.
    std::fs::create_dir_all(args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let bars = Bars::new(!args.quiet);
    bars.start(Stage {
        what: args.what,
        unit: "runs",
        total: Some(runs.len() as u64),
    });
    let outcomes = batch::run_all(
        runs,
        args.jobs,
        |run| {
            let note = |text: &str| bars.note(&format!("walkertrack: {}: {text}", run.name));
            let say = |text: &str| {
                if !args.quiet {
                    note(text);
                }
            };
            let voice = Voice {
                say: &say,
                note: &note,
            };
            work(run, &voice).map_err(|e| error_message(&e))
        },
        |outcome| {
            if let Some(e) = &outcome.error {
                bars.note(&format!(
                    "walkertrack: error: {}: {e}",
                    outcome.run.input.display()
                ));
            }
            bars.advance(1);
        },
    );
    bars.finish();
    let path = batch::write_runs_csv(args.out, &outcomes, args.overwrite)?;
    if args.json {
        print_rows(&outcomes, args.out)?;
    }
    let failed: Vec<String> = outcomes
        .iter()
        .filter(|o| o.error.is_some())
        .map(|o| o.run.input.display().to_string())
        .collect();
    if !args.quiet {
        eprintln!(
            "walkertrack: {} of {} runs done, each in {}/NAME; one row each in {}",
            outcomes.len() - failed.len(),
            outcomes.len(),
            args.out.display(),
            path.display()
        );
    }
    if !failed.is_empty() {
        bail!(
            "{} of {} runs failed (the others are done): {}",
            failed.len(),
            outcomes.len(),
            failed.join("; ")
        );
    }
    Ok(())
}

/// The runs' rows (runs.csv's columns and values) as a JSON array of
/// objects on standard output.
fn print_rows(outcomes: &[batch::RunOutcome], dir: &Path) -> anyhow::Result<()> {
    let mut rows = vec![];
    for outcome in outcomes {
        let row = batch::table::Row::of(outcome, dir)?;
        let object: serde_json::Map<String, serde_json::Value> = row
            .cells
            .into_iter()
            .map(|(column, value)| (column, serde_json::Value::String(value)))
            .collect();
        rows.push(serde_json::Value::Object(object));
    }
    let text = serde_json::to_string_pretty(&rows).context("cannot write the runs as JSON")?;
    crate::output::print_stdout(&(text + "\n"))
}

/// `walkertrack batch`: a batch of reconstructions for a Slurm cluster.
#[derive(clap::Args)]
#[command(group = clap::ArgGroup::new("mode").required(true).args(["slurm", "gather"]))]
pub struct Args {
    /// Recordings, folders of images, videos, or folders and glob patterns
    /// of them (as `reconstruct` takes).
    #[arg(value_name = "INPUT", required_unless_present = "gather")]
    inputs: Vec<PathBuf>,
    /// The batch's folder: DIR/slurm/ (scripts, logs), one folder per run,
    /// runs.csv.
    #[arg(long, short = 'o', value_name = "DIR", required_unless_present = "gather")]
    out: Option<PathBuf>,
    /// Write the job-array scripts into DIR/slurm/ (submit with
    /// DIR/slurm/submit.sh): one task per input, sized from it, then a
    /// dependent job that writes runs.csv.
    #[arg(long)]
    slurm: bool,
    /// Write DIR/runs.csv from what a Slurm batch's tasks left (the last
    /// job runs this).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["slurm", "inputs", "out"])]
    gather: Option<PathBuf>,
    /// CPUs of each task, the run's --threads.
    #[arg(long, value_name = "N", default_value_t = 4)]
    cpus_per_task: u32,
    /// The Slurm partition the jobs go to.
    #[arg(long, value_name = "NAME")]
    partition: Option<String>,
    /// The Slurm account the jobs are charged to.
    #[arg(long, value_name = "NAME")]
    account: Option<String>,
    /// The most tasks of an array running at once (0: no limit).
    #[arg(long, value_name = "N", default_value_t = 0)]
    max_running: u32,
    /// Replace existing runs' files, scripts and runs.csv.
    #[arg(long)]
    overwrite: bool,
    /// --json (--slurm: batch.json, the runs and their arrays; --gather: one
    /// object per run, runs.csv's columns), --quiet.
    #[command(flatten)]
    summary: crate::output::Summary,
    /// Arguments for each `walkertrack reconstruct` after `--` (e.g.
    /// `-- --m-per-px 0.0006 --fps 30`), checked here before anything is
    /// written.
    #[arg(last = true, value_name = "RECONSTRUCT_ARGS")]
    reconstruct_args: Vec<String>,
}

/// The reconstruct arguments of a Slurm batch, parsed as `reconstruct`
/// would, so a bad one is refused here and not on every node.
#[derive(Parser)]
#[command(name = "walkertrack reconstruct", no_binary_name = true)]
struct ReconstructCheck {
    #[command(flatten)]
    args: crate::reconstruct::Args,
}

pub fn run_command(args: &Args) -> anyhow::Result<()> {
    if let Some(dir) = &args.gather {
        let outcomes = batch::slurm::gather(dir)?;
        let path = batch::write_runs_csv(dir, &outcomes, true)?;
        let failed = outcomes.iter().filter(|o| o.error.is_some()).count();
        args.summary.say(&format!(
            "{} of {} runs done; one row each in {}",
            outcomes.len() - failed,
            outcomes.len(),
            path.display()
        ));
        if args.summary.json {
            print_rows(&outcomes, dir)?;
        }
        if failed > 0 {
            bail!("{failed} of {} runs failed (their rows say why)", outcomes.len());
        }
        return Ok(());
    }
    let Some(out) = &args.out else {
        bail!("--slurm needs --out DIR");
    };
    // What each task's script gives, so that giving them again is refused.
    // Not --quiet: a task's log keeps its summary and how far each stage went.
    let mut check: Vec<String> = ["INPUT", "--out", "DIR", "--threads", "1"]
        .map(String::from)
        .to_vec();
    check.extend(args.reconstruct_args.iter().cloned());
    let parsed = ReconstructCheck::try_parse_from(&check).map_err(|e| {
        anyhow::anyhow!(
            "the arguments after `--` for each reconstruct (the scripts give INPUT, --out and --threads): {}",
            e.to_string().trim_end()
        )
    })?;
    if let Some(flag) = parsed.args.one_input_flag() {
        bail!("the arguments after `--`: {flag} belongs to one input, not to every run of a batch");
    }
    let expanded = batch::expand(&args.inputs, batch::InputKind::Reconstruct)?;
    let names = batch::run_names(&expanded.inputs)?;
    let runs = batch::plan(&expanded.inputs, &names, out);
    let scripts = out.join(batch::slurm::SLURM_DIR);
    batch::check_outputs(
        &runs,
        &[scripts.clone(), out.join(batch::RUNS_CSV)],
        args.overwrite,
    )?;
    let walkertrack = std::env::current_exe().context("cannot find the walkertrack program itself")?;
    let options = batch::slurm::SlurmOptions {
        walkertrack,
        cpus_per_task: args.cpus_per_task,
        partition: args.partition.clone(),
        account: args.account.clone(),
        max_running: args.max_running,
        reconstruct_args: args.reconstruct_args.clone(),
        footage_m_per_px: parsed.args.footage_m_per_px(),
        overwrite: args.overwrite,
    };
    let new_folders = NewFolders::note(out);
    let manifest = batch::slurm::write_scripts(out, &runs, &options)?;
    // logs/ and failed/ are empty until the tasks run, and needed then.
    new_folders.keep();
    for (k, class) in manifest.classes.iter().enumerate() {
        args.summary.say(&format!(
            "reconstruct-{k}.sbatch: {} runs, {} GiB and {} s each, {} CPUs",
            class.runs.len(),
            class.memory_gib,
            class.time_s,
            args.cpus_per_task
        ));
    }
    args.summary.say(&format!(
        "{} runs; submit with {}",
        runs.len(),
        scripts.join(batch::slurm::SUBMIT).display()
    ));
    args.summary.json(&manifest)
}
