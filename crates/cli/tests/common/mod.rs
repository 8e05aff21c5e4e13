//! What the tests of the `walkertrack` binary share: running it, a scratch
//! folder per test, the text it printed, a short simulated run, and a run
//! started in the background to be signalled once it is under way.

// Every test file is a crate of its own and uses only part of this module.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_walkertrack");

/// `walkertrack ARGS`, run to the end.
pub fn walkertrack(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

/// An empty folder in cargo's scratch folder for tests, one per test file
/// and name: a rerun replaces the last run's files instead of leaving more
/// behind, and nothing goes to /tmp.
pub fn scratch(name: &str) -> PathBuf {
    // `module_path!()` here is `<test file>::common`: the file's name.
    let file = module_path!().split("::").next().unwrap_or("cli");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("walkertrack-{file}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// What the command printed on standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// What the command printed, standard output then standard error.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Asserts that the command succeeded, showing what it said if not.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", text(o));
}

/// A path as an argument.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A file of the repository's `data/`.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name)
}

/// A seeded random walk of `n` points at 30 fps, an ant's 0.6 mm steps
/// turning at random: the times (s) and the positions (m).
pub fn walk(n: usize, seed: u64) -> (Vec<f64>, Vec<[f64; 2]>) {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let (mut x, mut y, mut heading) = (0.0f64, 0.0f64, 0.0f64);
    let mut t_s = Vec::with_capacity(n);
    let mut xy_m = Vec::with_capacity(n);
    for k in 0..n {
        t_s.push(k as f64 / 30.0);
        xy_m.push([x, y]);
        heading += 0.6 * next();
        x += 0.0006 * heading.cos();
        y += 0.0006 * heading.sin();
    }
    (t_s, xy_m)
}

/// `walk(400, seed)` as `t,x,y` CSV (s, m) at `path`, its folder made.
pub fn walk_csv(path: &Path, seed: u64) {
    let (t_s, xy_m) = walk(400, seed);
    let mut text = String::from("t,x,y\n");
    for (t, [x, y]) in t_s.iter().zip(&xy_m) {
        text += &format!("{t:.6},{x:.6},{y:.6}\n");
    }
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, text).unwrap();
}

/// The arguments of a long run (`simulate` for 600 s) into `out`, to be
/// stopped by a signal.
pub fn long_simulate(out: &Path) -> [&str; 8] {
    [
        "simulate",
        "--scenario",
        "atta",
        "--duration",
        "600",
        "--quiet",
        "--out",
        s(out),
    ]
}

/// `simulate --scenario atta --seed SEED --duration SECONDS --quiet --out OUT`.
pub fn simulate(out: &Path, seed: u64, seconds: &str) -> Output {
    walkertrack(&[
        "simulate",
        "--scenario",
        "atta",
        "--seed",
        &seed.to_string(),
        "--duration",
        seconds,
        "--quiet",
        "--out",
        s(out),
    ])
}

/// A run of `walkertrack` in the background; what it prints on standard
/// error is collected as it comes.
pub struct Background {
    child: Child,
    said: Arc<Mutex<String>>,
    reader: std::thread::JoinHandle<()>,
}

impl Background {
    /// `walkertrack ARGS`, started.
    pub fn start(args: &[&str]) -> Self {
        let mut child = Command::new(BIN)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the binary starts");
        let pipe = child.stderr.take().expect("standard error is piped");
        let said = Arc::new(Mutex::new(String::new()));
        let into = Arc::clone(&said);
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                let mut said = into.lock().unwrap();
                said.push_str(&line);
                said.push('\n');
            }
        });
        Self { child, said, reader }
    }

    /// Waits (polling every 20 ms) until `ready(its pid)`, failing after
    /// `limit_s` seconds with `what` did not happen, or when it ended first.
    pub fn wait_until(&mut self, what: &str, limit_s: u64, mut ready: impl FnMut(u32) -> bool) {
        let started = Instant::now();
        while !ready(self.child.id()) {
            assert!(started.elapsed() < Duration::from_secs(limit_s), "{what}");
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("{what}: it ended first ({status}): {}", self.said());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Its process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// What it has printed on standard error so far.
    pub fn said(&self) -> String {
        self.said.lock().unwrap().clone()
    }

    /// Sends it the signal named (`INT`, `TERM`).
    pub fn signal(&self, name: &str) {
        let pid = self.child.id().to_string();
        let status = Command::new("kill")
            .args([&format!("-{name}"), &pid])
            .status()
            .unwrap();
        assert!(status.success(), "kill -{name} {pid}");
    }

    /// Waits for its end: its status and what it printed on standard error.
    pub fn finish(mut self) -> Output {
        let status = self.child.wait().unwrap();
        self.reader.join().unwrap();
        let stderr = self.said.lock().unwrap().clone().into_bytes();
        Output {
            status,
            stdout: vec![],
            stderr,
        }
    }
}

/// What the binary says when a first signal asks it to stop.
pub const STOPPING: &str = "a second signal quits at once";

/// How `interrupted` sends its signals after the first.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Pace {
    /// Each once the one before was taken (the run said it is stopping):
    /// for runs whose clean end takes long enough to be interrupted.
    EachTaken,
    /// All at once, as a user pressing Ctrl-C twice: for runs whose clean
    /// end is quicker than a test could see it begin.
    AtOnce,
}

/// Starts `walkertrack ARGS`, waits until `ready(its pid)` (at most
/// `limit_s`), sends `signals` one by one at `pace`, and returns how it
/// ended and how long after the last signal.
pub fn interrupted(
    args: &[&str],
    what: &str,
    limit_s: u64,
    ready: impl FnMut(u32) -> bool,
    signals: &[&str],
    pace: Pace,
) -> (Output, Duration) {
    let mut run = Background::start(args);
    run.wait_until(what, limit_s, ready);
    let said = Arc::clone(&run.said);
    let mut sent = Instant::now();
    for (k, name) in signals.iter().enumerate() {
        if k > 0 && pace == Pace::EachTaken {
            run.wait_until("the first signal was not taken", 10, |_| {
                said.lock().unwrap().contains(STOPPING)
            });
        }
        run.signal(name);
        sent = Instant::now();
    }
    let output = run.finish();
    (output, sent.elapsed())
}

/// The lines of a text file written as a run goes (0 while it is absent).
pub fn lines_of(path: &Path) -> usize {
    std::fs::read_to_string(path).map_or(0, |t| t.lines().count())
}

/// The JSON of `walkertrack inspect --json FILE`, its first entry.
pub fn inspect_json(file: &Path) -> serde_json::Value {
    let o = walkertrack(&["inspect", "--json", s(file)]);
    let inspected: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&o)));
    match inspected {
        serde_json::Value::Array(mut all) if !all.is_empty() => all.swap_remove(0),
        one => one,
    }
}

/// A JSON file written by a run.
pub fn json_file(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Whether the simavr harness is built (`firmware/ci.sh`); without it a
/// test says so and passes, unless WALKERTRACK_REQUIRE_SIMAVR is set.
pub fn harness_built() -> bool {
    let build = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/build");
    let built = build.join("harness").exists() && build.join("walkertrack.elf").exists();
    if !built {
        assert!(
            std::env::var_os("WALKERTRACK_REQUIRE_SIMAVR").is_none(),
            "the simavr harness is required but missing"
        );
        eprintln!("skipped: the simavr harness is not built; run firmware/ci.sh first");
    }
    built
}
