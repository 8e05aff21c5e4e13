//! The simulated board: starts `firmware/build/harness` (the firmware image
//! in simavr with motors and encoders around it, `firmware/sim/harness.c`)
//! and gives the pseudo-terminal it bridges the board's UART to. Used by the
//! end-to-end tests and the benchmark; build it with `firmware/ci.sh`.

use crate::error::MotorError;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// Where the harness and the firmware image are looked for: the environment
/// variables `WALKERTRACK_HARNESS` and `WALKERTRACK_FIRMWARE`, else
/// `firmware/build/` of this repository.
pub fn default_paths() -> (PathBuf, PathBuf) {
    let build = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../firmware/build");
    let pick = |var: &str, file: &str| {
        std::env::var_os(var)
            .map(PathBuf::from)
            .unwrap_or_else(|| build.join(file))
    };
    (
        pick("WALKERTRACK_HARNESS", "harness"),
        pick("WALKERTRACK_FIRMWARE", "walkertrack.elf"),
    )
}

/// A running harness; killed when dropped.
pub struct SimavrBoard {
    child: Child,
    path: String,
}

impl SimavrBoard {
    /// Starts `harness` on `firmware`, running at most `seconds` of board time.
    pub fn start(harness: &Path, firmware: &Path, seconds: u32) -> Result<Self, MotorError> {
        let fail = |message: String| MotorError::Open {
            device: harness.display().to_string(),
            message,
        };
        let mut child = Command::new(harness)
            .arg(firmware)
            .args(["--seconds", &seconds.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| fail(format!("cannot start it ({e}); run firmware/ci.sh")))?;
        let stdout = child
            .stdout
            .take()
            .ok_or_else(|| fail("no standard output".into()))?;
        // simavr prints its loading messages first; the pty's name follows.
        let mut lines = BufReader::new(stdout).lines();
        let path = lines
            .by_ref()
            .map_while(Result::ok)
            .find_map(|line| line.strip_prefix("PTY ").map(str::to_string));
        let Some(path) = path else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(fail("it exited without naming its pseudo-terminal".into()));
        };
        // Keep draining, so that a late message cannot block the harness.
        std::thread::spawn(move || lines.for_each(drop));
        Ok(Self { child, path })
    }

    /// The pseudo-terminal to open as the board's serial port.
    pub fn path(&self) -> &str {
        &self.path
    }
}

impl Drop for SimavrBoard {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
