//! The progress bars on the terminal, one style for every command: the
//! libraries report their stages (`experiment::Progress`, or a callback of
//! units done), and only the binary draws. `--quiet` draws nothing; a
//! standard error that is not a terminal (a log file, a Slurm task's
//! output, a test) gets no bar but one line as each stage ends, with the
//! count it reached and its total (`tracking: 60/60 frames`), so a log says
//! how far each stage went and a test can check that no bar passes its end.

use std::sync::Mutex;
use std::time::Duration;

use experiment::{Progress, Stage};
use indicatif::{ProgressBar, ProgressStyle};

/// How often a bar redraws when nothing advances (a validation's run takes
/// a minute), so its clock keeps time.
const STEADY_TICK: Duration = Duration::from_secs(1);

/// Draws each stage as a bar, one at a time.
pub struct Bars {
    show: bool,
    current: Mutex<Option<Drawn>>,
}

/// The stage being drawn: its bar, and its words for the line at its end.
struct Drawn {
    bar: ProgressBar,
    what: String,
    unit: String,
}

impl Drawn {
    /// Clears the bar; where none was drawn (standard error is no
    /// terminal), says how far the stage went instead.
    fn end(self) {
        if self.bar.is_hidden() {
            let total = self.bar.length().map(|n| format!("/{n}")).unwrap_or_default();
            eprintln!(
                "walkertrack: {}: {}{total} {}",
                self.what,
                self.bar.position(),
                self.unit
            );
        }
        self.bar.finish_and_clear();
    }
}

impl Bars {
    /// Bars that are drawn when `show` (the command is not `--quiet`).
    pub fn new(show: bool) -> Self {
        Self {
            show,
            current: Mutex::new(None),
        }
    }

    /// Prints `text` on standard error above the bar being drawn, or
    /// plainly where none is drawn (indicatif prints nothing for a hidden
    /// bar).
    pub fn note(&self, text: &str) {
        self.with_bar(|current| match current {
            Some(drawn) if !drawn.bar.is_hidden() => drawn.bar.println(text),
            _ => eprintln!("{text}"),
        });
    }

    fn with_bar(&self, f: impl FnOnce(&mut Option<Drawn>)) {
        // A thread that panicked while drawing leaves the bar as good as it was.
        let mut current = self
            .current
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        f(&mut current);
    }
}

impl Progress for Bars {
    fn start(&self, stage: Stage<'_>) {
        if !self.show {
            return;
        }
        let bar = match stage.total {
            Some(total) => ProgressBar::new(total),
            None => ProgressBar::no_length(),
        };
        let length = if stage.total.is_some() { "/{len}" } else { "" };
        let template = format!(
            "{what} {{elapsed_precise}} [{{bar:40}}] {{pos}}{length} {unit} ({{per_sec}}, {{eta}})",
            what = stage.what,
            unit = stage.unit
        );
        bar.set_style(
            ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.enable_steady_tick(STEADY_TICK);
        let drawn = Drawn {
            bar,
            what: stage.what.to_string(),
            unit: stage.unit.to_string(),
        };
        self.with_bar(|current| {
            if let Some(previous) = current.replace(drawn) {
                previous.end();
            }
        });
    }

    fn advance(&self, units: u64) {
        self.with_bar(|current| {
            if let Some(drawn) = current {
                drawn.bar.inc(units);
            }
        });
    }

    fn finish(&self) {
        self.with_bar(|current| {
            if let Some(drawn) = current.take() {
                drawn.end();
            }
        });
    }
}
