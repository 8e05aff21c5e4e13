//! Ctrl-C and SIGTERM for the commands that run the loop (`simulate`,
//! `validate`, `demo`, `robot`): the first asks the run to end cleanly
//! after its current frame (the recording finished with its footer and
//! summary, `summary.json` with the stop reason); a second one exits at once,
//! for a user who does not want to wait.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use anyhow::Context;
use signal_hook::consts::{SIGINT, SIGTERM};

/// The shell's exit status for a process ended by SIGINT (128 + 2).
const EXIT_INTERRUPTED: i32 = 130;

/// Installs the handlers and returns the flag the first signal sets.
pub fn stop_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [SIGINT, SIGTERM] {
        // Registered before the flag's own handler, so it sees the flag as
        // the previous signal left it: set, it exits at once.
        signal_hook::flag::register_conditional_shutdown(signal, EXIT_INTERRUPTED, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
        signal_hook::flag::register(signal, Arc::clone(&stop))
            .context("cannot install the signal handlers")?;
    }
    Ok(stop)
}

/// The same, as the experiments take it.
pub fn stop() -> anyhow::Result<experiment::Stop> {
    Ok(experiment::Stop::from_flag(stop_flag()?))
}
