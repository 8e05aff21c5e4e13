//! A batch for a Slurm cluster (`walkertrack batch --slurm`,
//! `docs/cluster.md`): job-array scripts over the inputs, one array task
//! per input, the inputs grouped into arrays by the resources they need
//! (each sized from its recording: frames, image size), and a last job,
//! dependent on every array, that gathers the runs into `runs.csv`
//! (`walkertrack batch --gather DIR`).
//!
//! Everything goes under `DIR/slurm/`: `reconstruct-K.sbatch` and
//! `tasks-K.tsv` per size class, `gather.sbatch`, `submit.sh` (submits the
//! arrays, then the gather with `--dependency=afterany:...`),
//! `batch.json` (the runs, read back by the gather), `logs/` and
//! `failed/` (one file per failed task, its last error line). Each run
//! goes to `DIR/NAME/` as in a batch on one machine.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::run::{Run, RunOutcome};
use crate::BatchError;

/// The folder of the scripts and logs, in the batch's folder.
pub const SLURM_DIR: &str = "slurm";
/// The runs of a Slurm batch, read back by the gather.
pub const MANIFEST: &str = "batch.json";
/// The script that submits everything.
pub const SUBMIT: &str = "submit.sh";

/// CPU seconds a frame of 512 x 512 pixels takes to reconstruct, for a
/// task's time limit: 12 ms, four times the 2.9 ms measured on image
/// footage (`docs/footage.md`), since nodes and inputs differ.
pub const CPU_S_PER_FRAME: f64 = 0.012;

/// Extra CPU seconds a frame of video takes: imported into a recording
/// first (~7 ms a frame measured, `docs/footage.md`), four times that.
pub const VIDEO_IMPORT_CPU_S_PER_FRAME: f64 = 0.028;

/// A video's frames are not known before ffmpeg reads it: counted as one
/// per this many bytes of the file (H.264 of a still floor at 512 x 512
/// takes 2 to 20 kB a frame), so a task is sized for more frames than it
/// has rather than fewer.
pub const VIDEO_BYTES_PER_FRAME: f64 = 1000.0;

/// The least time limit of a task, seconds: a node's start and the input's
/// reading.
pub const MIN_TIME_S: f64 = 600.0;

/// The settings of the scripts: where walkertrack is, the resources and
/// queue, what each run is given.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// The `walkertrack` program the nodes run (an absolute path, the same
    /// on the nodes: a shared file system).
    pub walkertrack: PathBuf,
    /// CPUs of each task (`--cpus-per-task`, the run's `--threads`).
    pub cpus_per_task: u32,
    /// The partition (`--partition`), if the cluster wants one.
    pub partition: Option<String>,
    /// The account (`--account`), if the cluster wants one.
    pub account: Option<String>,
    /// The most tasks of one array running at once (`--array=...%N`); 0:
    /// as many as Slurm gives.
    pub max_running: u32,
    /// The arguments each `walkertrack reconstruct` is given besides its
    /// input, `--out` and `--threads` (e.g. `--m-per-px`, `--quiet`,
    /// `--fps`, `--config`).
    pub reconstruct_args: Vec<String>,
    /// The footage's metres per pixel (`--m-per-px`), for sizing image
    /// folders and videos; 1 mm where not given.
    pub footage_m_per_px: Option<f64>,
    /// Each run replaces an existing run's files (`--overwrite`).
    pub overwrite: bool,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        Self {
            walkertrack: PathBuf::from("walkertrack"),
            cpus_per_task: 4,
            partition: None,
            account: None,
            max_running: 0,
            reconstruct_args: vec![],
            footage_m_per_px: None,
            overwrite: false,
        }
    }
}

/// What one input needs, measured from it before anything is submitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sizing {
    /// Its frames (a video's estimated from its bytes).
    pub frames: u64,
    /// Memory at the reconstruction's peak, bytes
    /// (`config::memory::run_bytes`).
    pub memory_bytes: f64,
    /// CPU seconds of work.
    pub cpu_s: f64,
}

/// The resources of `input`: a recording's frames and image size from its
/// summary (the frames are not read), an image folder's from its first
/// image and its count, a video's estimated from its size.
pub fn size_input(input: &Path, options: &SlurmOptions) -> Result<Sizing, BatchError> {
    let params = reconstruct::ReconstructParams::default();
    let footage_m_per_px = options.footage_m_per_px.unwrap_or(1e-3);
    let (frames, width, height, m_per_px, import) = if input.is_dir() {
        let folder = footage::ImageFolder::open(input).map_err(|e| BatchError::Invalid {
            what: "input",
            message: e.to_string(),
        })?;
        let (w, h) = folder.frame_size();
        (folder.len() as u64, w, h, footage_m_per_px, false)
    } else if is_recording(input) {
        let recording = recording::Recording::open(input)?;
        let c = recording.calibration();
        (
            recording.frame_count() as u64,
            c.width_px,
            c.height_px,
            c.m_per_px,
            false,
        )
    } else {
        let bytes = std::fs::metadata(input)
            .map_err(|source| BatchError::Io {
                path: input.to_path_buf(),
                action: "reading the video's size",
                source,
            })?
            .len();
        let frames = (bytes as f64 / VIDEO_BYTES_PER_FRAME).ceil() as u64;
        (frames, 512, 512, footage_m_per_px, true)
    };
    let kept = reconstruct::kept_bytes(&params, frames as usize, width, height, m_per_px);
    let pixels_ratio = f64::from(width) * f64::from(height) / (512.0 * 512.0);
    let per_frame =
        CPU_S_PER_FRAME * pixels_ratio.max(0.25) + if import { VIDEO_IMPORT_CPU_S_PER_FRAME } else { 0.0 };
    Ok(Sizing {
        frames,
        memory_bytes: config::memory::run_bytes(frames as f64, kept as f64),
        cpu_s: frames as f64 * per_frame,
    })
}

/// Whether `path` starts with MCAP's magic bytes.
pub fn is_recording(path: &Path) -> bool {
    let mut magic = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok()
        && magic == *b"\x89MCAP0\r\n"
}

/// One array: the runs that share its resources.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArrayClass {
    /// Memory per task, GiB (a power of two, at least 1).
    pub memory_gib: u64,
    /// Time limit per task, seconds (whole minutes).
    pub time_s: u64,
    /// The runs, by their index in the batch.
    pub runs: Vec<usize>,
}

/// The memory class of `bytes` (the next power of two GiB, at least 1)
/// and the time limit of `cpu_s` on `cpus` (twice the work spread over
/// the CPUs, at least [`MIN_TIME_S`], rounded up to whole minutes).
pub fn resources(sizing: &Sizing, cpus: u32) -> (u64, u64) {
    let gib = (sizing.memory_bytes / (1u64 << 30) as f64).ceil().max(1.0) as u64;
    let time = (2.0 * sizing.cpu_s / f64::from(cpus.max(1))).max(MIN_TIME_S);
    (gib.next_power_of_two(), ((time / 60.0).ceil() * 60.0) as u64)
}

/// The runs grouped into arrays by memory class, each array's time the
/// longest its runs need.
pub fn classes(sizings: &[Sizing], cpus: u32) -> Vec<ArrayClass> {
    let mut classes: Vec<ArrayClass> = vec![];
    for (k, s) in sizings.iter().enumerate() {
        let (gib, time_s) = resources(s, cpus);
        match classes.iter_mut().find(|c| c.memory_gib == gib) {
            Some(c) => {
                c.time_s = c.time_s.max(time_s);
                c.runs.push(k);
            }
            None => classes.push(ArrayClass {
                memory_gib: gib,
                time_s,
                runs: vec![k],
            }),
        }
    }
    classes.sort_by_key(|c| c.memory_gib);
    classes
}

/// The runs of a Slurm batch and their arrays, as `batch.json` holds them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Each run: its name, input and output folder (absolute paths).
    pub runs: Vec<ManifestRun>,
    /// Each input's measured needs, in the runs' order.
    pub sizings: Vec<Sizing>,
    /// The arrays.
    pub classes: Vec<ArrayClass>,
}

/// One run in `batch.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestRun {
    /// Its output folder's name.
    pub name: String,
    /// Its input.
    pub input: PathBuf,
    /// Its output folder.
    pub out: PathBuf,
}

/// A word for bash, single-quoted.
pub fn sh_quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', r"'\''"))
}

fn hms(seconds: u64) -> String {
    format!(
        "{:02}:{:02}:{:02}",
        seconds / 3600,
        seconds / 60 % 60,
        seconds % 60
    )
}

fn check_word(what: &'static str, text: &str) -> Result<(), BatchError> {
    if text.contains(['\t', '\n', '\r']) {
        return Err(BatchError::Invalid {
            what,
            message: format!(
                "`{}` holds a tab or a line break, which the task lists cannot",
                text.escape_debug()
            ),
        });
    }
    Ok(())
}

/// The `#SBATCH` lines every job shares.
fn header(options: &SlurmOptions, name: &str) -> String {
    let mut text = format!("#!/usr/bin/env bash\n#SBATCH --job-name={name}\n");
    if let Some(p) = &options.partition {
        text += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(a) = &options.account {
        text += &format!("#SBATCH --account={a}\n");
    }
    text
}

/// The array script of `class` (number `k`), its tasks in `tasks-K.tsv`.
fn array_script(k: usize, class: &ArrayClass, dir: &Path, options: &SlurmOptions) -> String {
    let slurm = dir.join(SLURM_DIR);
    let last = class.runs.len().saturating_sub(1);
    let throttle = match options.max_running {
        0 => String::new(),
        n => format!("%{n}"),
    };
    let mut args: Vec<String> = options.reconstruct_args.iter().map(|a| sh_quote(a)).collect();
    if options.overwrite {
        args.push("--overwrite".into());
    }
    format!(
        "{header}#SBATCH --array=0-{last}{throttle}\n#SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --mem={mem}G\n#SBATCH --time={time}\n#SBATCH --output={logs}/reconstruct-{k}-%a.out\n\
         # {n} runs of up to {mem} GiB and {time} each, sized from their inputs by walkertrack.\n\
         set -uo pipefail\n\
         slurm={slurm}\n\
         mkdir -p \"$slurm/logs\" \"$slurm/failed\"\n\
         IFS=$'\\t' read -r name input < <(sed -n \"$((SLURM_ARRAY_TASK_ID + 1))p\" \"$slurm/tasks-{k}.tsv\")\n\
         log=\"$slurm/logs/$name.err\"\n\
         {walkertrack} reconstruct \"$input\" --out {dir}/\"$name\" --threads \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" \
         {args} 2> \"$log\"\n\
         status=$?\n\
         cat \"$log\" >&2\n\
         if [ \"$status\" -ne 0 ]; then\n  \
           {{ grep 'walkertrack: error' \"$log\" || tail -n 1 \"$log\" || echo \"exit $status\"; }} | tail -n 1 > \"$slurm/failed/$name\"\n\
         fi\n\
         exit \"$status\"\n",
        header = header(options, "walkertrack-reconstruct"),
        cpus = options.cpus_per_task,
        mem = class.memory_gib,
        time = hms(class.time_s),
        logs = slurm.join("logs").display(),
        n = class.runs.len(),
        slurm = sh_quote(&slurm.display().to_string()),
        walkertrack = sh_quote(&options.walkertrack.display().to_string()),
        dir = sh_quote(&dir.display().to_string()),
        args = args.join(" "),
    )
}

/// Writes the scripts of a Slurm batch of `runs` into `dir/slurm/` (see
/// the module) and returns the manifest. `dir` and the runs' paths are
/// made absolute first: the jobs run from wherever Slurm starts them.
/// Nothing is submitted; `dir/slurm/submit.sh` does that.
pub fn write_scripts(dir: &Path, runs: &[Run], options: &SlurmOptions) -> Result<Manifest, BatchError> {
    if options.cpus_per_task == 0 || options.cpus_per_task > 1024 {
        return Err(BatchError::Invalid {
            what: "--cpus-per-task",
            message: format!("{}: give 1 to 1024 CPUs a task", options.cpus_per_task),
        });
    }
    let absolute = |p: &Path| {
        std::path::absolute(p).map_err(|source| BatchError::Io {
            path: p.to_path_buf(),
            action: "making the path absolute",
            source,
        })
    };
    let dir = absolute(dir)?;
    // `#SBATCH` lines are not read by a shell: the folder in them
    // (`--output`) must be one word.
    let text = dir.display().to_string();
    if text.contains(|c: char| c.is_whitespace() || "'\"\\$`".contains(c)) {
        return Err(BatchError::Invalid {
            what: "--out",
            message: format!(
                "`{text}`: Slurm's #SBATCH lines take no spaces or quotes in the batch's folder; choose one without"
            ),
        });
    }
    let mut manifest_runs = vec![];
    let mut sizings = vec![];
    for run in runs {
        let input = absolute(&run.input)?;
        check_word("input", &input.display().to_string())?;
        check_word("run name", &run.name)?;
        sizings.push(size_input(&input, options)?);
        manifest_runs.push(ManifestRun {
            name: run.name.clone(),
            input,
            out: dir.join(&run.name),
        });
    }
    let classes = classes(&sizings, options.cpus_per_task);
    let slurm = dir.join(SLURM_DIR);
    for sub in ["logs", "failed"] {
        let path = slurm.join(sub);
        std::fs::create_dir_all(&path).map_err(|source| BatchError::Io {
            path,
            action: "creating the folder",
            source,
        })?;
    }
    let write = |name: &str, text: &str| -> Result<(), BatchError> {
        let path = slurm.join(name);
        recording::files::write_atomic(&path, text.as_bytes(), true)?;
        Ok(())
    };
    let mut submit = String::from(
        "#!/usr/bin/env bash\n# Submits the reconstruction arrays, then the gather of runs.csv once all have ended.\n\
         set -euo pipefail\ncd \"$(dirname \"$0\")\"\nids=()\n",
    );
    for (k, class) in classes.iter().enumerate() {
        let tasks: String = class
            .runs
            .iter()
            .map(|&r| {
                format!(
                    "{}\t{}\n",
                    manifest_runs[r].name,
                    manifest_runs[r].input.display()
                )
            })
            .collect();
        write(&format!("tasks-{k}.tsv"), &tasks)?;
        write(
            &format!("reconstruct-{k}.sbatch"),
            &array_script(k, class, &dir, options),
        )?;
        submit += &format!(
            "id=$(sbatch --parsable reconstruct-{k}.sbatch)\nids+=(\"${{id%%;*}}\")\necho \"reconstruct-{k}: job $id ({} runs)\"\n",
            class.runs.len()
        );
    }
    let gather = format!(
        "{header}#SBATCH --cpus-per-task=1\n#SBATCH --mem=1G\n#SBATCH --time=00:30:00\n\
         #SBATCH --output={log}\n\
         # After every reconstruction task (afterany: failed ones too), one row per run.\n\
         exec {walkertrack} batch --gather {dir}\n",
        header = header(options, "walkertrack-gather"),
        log = slurm.join("logs").join("gather.out").display(),
        walkertrack = sh_quote(&options.walkertrack.display().to_string()),
        dir = sh_quote(&dir.display().to_string()),
    );
    write("gather.sbatch", &gather)?;
    submit += "deps=$(IFS=:; echo \"${ids[*]}\")\n\
               id=$(sbatch --parsable --dependency=afterany:\"$deps\" gather.sbatch)\n\
               echo \"gather: job $id, after $deps: writes runs.csv\"\n";
    write(SUBMIT, &submit)?;
    set_executable(&slurm.join(SUBMIT))?;
    let manifest = Manifest {
        runs: manifest_runs,
        sizings,
        classes,
    };
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| BatchError::Json {
        path: slurm.join(MANIFEST),
        message: e.to_string(),
    })?;
    write(MANIFEST, &json)?;
    Ok(manifest)
}

#[cfg(unix)]
fn set_executable(path: &Path) -> Result<(), BatchError> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o755)).map_err(|source| BatchError::Io {
        path: path.to_path_buf(),
        action: "making it executable",
        source,
    })
}

#[cfg(not(unix))]
fn set_executable(_path: &Path) -> Result<(), BatchError> {
    Ok(())
}

/// The outcomes of a Slurm batch in `dir`, from its manifest and what the
/// tasks left: a run succeeded where its `reconstruction.json` is there;
/// else it failed, with its task's last error line, or, where the task
/// left none, that it did not finish.
pub fn gather(dir: &Path) -> Result<Vec<RunOutcome>, BatchError> {
    let slurm = dir.join(SLURM_DIR);
    let path = slurm.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|source| BatchError::Io {
        path: path.clone(),
        action: "reading the batch's runs (written by `walkertrack batch --slurm`)",
        source,
    })?;
    let manifest: Manifest = serde_json::from_str(&text).map_err(|e| BatchError::Json {
        path: path.clone(),
        message: e.to_string(),
    })?;
    Ok(manifest
        .runs
        .iter()
        .enumerate()
        .map(|(index, r)| {
            let done = r.out.join(reconstruct::output::SUMMARY_JSON).is_file();
            let error = (!done).then(|| {
                std::fs::read_to_string(slurm.join("failed").join(&r.name))
                    .ok()
                    .map(|t| t.trim().to_string())
                    .filter(|t| !t.is_empty())
                    .unwrap_or_else(|| {
                        format!(
                            "no {} in {}: the task did not finish (see {})",
                            reconstruct::output::SUMMARY_JSON,
                            r.out.display(),
                            slurm.join("logs").display()
                        )
                    })
            });
            RunOutcome {
                run: Run {
                    index,
                    input: r.input.clone(),
                    name: r.name.clone(),
                    out: r.out.clone(),
                },
                error,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn memory_goes_up_by_powers_of_two_and_time_by_minutes() {
        let s = |gb: f64, cpu_s: f64| Sizing {
            frames: 1,
            memory_bytes: gb * (1u64 << 30) as f64,
            cpu_s,
        };
        assert_eq!(resources(&s(0.1, 1.0), 4), (1, 600));
        assert_eq!(resources(&s(2.5, 7200.0), 4), (4, 3600));
        assert_eq!(resources(&s(2.5, 7201.0), 4), (4, 3660));
        let c = classes(&[s(2.5, 100.0), s(0.2, 10.0), s(3.9, 4800.0)], 4);
        assert_eq!(c.len(), 2);
        assert_eq!((c[0].memory_gib, c[0].runs.clone()), (1, vec![1]));
        assert_eq!(
            (c[1].memory_gib, c[1].time_s, c[1].runs.clone()),
            (4, 2400, vec![0, 2])
        );
    }

    #[test]
    fn words_are_quoted_for_bash() {
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(hms(3725), "01:02:05");
    }
}
