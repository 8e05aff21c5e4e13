//! Why a frame's walker is doubtful or missing: one closed list, so that a
//! reason is named in one place, written to the files in one spelling
//! (`trajectory.csv`'s `reason` column, `reconstruction.json`), and read
//! back to the same value. Texts are for people and are the files' format:
//! changing one changes what older files read back as (`Other`).

use std::collections::BTreeSet;
use std::fmt;
use std::sync::{Mutex, OnceLock};

/// Why a frame is doubtful or missing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    /// Nothing was found in the frame: it has no position.
    NoWalkerFound,
    /// Found again by a search of the whole frame after it was lost.
    Reacquired,
    /// The candidate's size is not the walker's (when it was found).
    SizeMismatch,
    /// Found away from the track, and not yet confirmed by motion.
    AwayUnconfirmed,
    /// A still candidate away from where the walker stood.
    StillAway,
    /// A still candidate where nothing was yet seen moving.
    StillUnconfirmed,
    /// Measured at much less than the walker's usual area.
    SmallerThanUsual,
    /// Measured much shorter than the walker's usual length.
    ShorterThanUsual,
    /// Measured much larger than the walker: something else with it.
    LargerThanWalker,
    /// It would have moved faster than a walker does.
    TooFast,
    /// Next to frames where the walker was seen only in part: it fades
    /// into and out of a floor of its own grey over a few frames.
    BesideSeenInPart,
    /// Seen only faintly (a weak motion or blob), and the refinement could
    /// not confirm it against the floor.
    WeaklySeen,
    /// What was measured does not look like the walker the run learned.
    UnlikeTemplate,
    /// Before the walker was first found: followed back from there, it was
    /// lost (`lead_in`), so the frame has no position.
    LostBeforeFound,
    /// Before the first frame whose position is trusted, and measured off
    /// the walker's body: not the trajectory's origin (`lead_in`).
    UntrustedOrigin,
    /// Detected for a moment only, with doubtful frames on both sides.
    BriefAmongDoubtful,
    /// A reason read from a file that this version does not name (written
    /// by a person or another version), kept as it was (each distinct text
    /// stored once for the process, at most `MAX_OTHER` of them).
    Other(&'static str),
}

/// Every reason the pipeline gives (all but `Other`): what a file's text is
/// looked up in. A new reason goes here too.
const NAMED: [Reason; 16] = [
    Reason::NoWalkerFound,
    Reason::Reacquired,
    Reason::SizeMismatch,
    Reason::AwayUnconfirmed,
    Reason::StillAway,
    Reason::StillUnconfirmed,
    Reason::SmallerThanUsual,
    Reason::ShorterThanUsual,
    Reason::LargerThanWalker,
    Reason::TooFast,
    Reason::BesideSeenInPart,
    Reason::WeaklySeen,
    Reason::UnlikeTemplate,
    Reason::LostBeforeFound,
    Reason::UntrustedOrigin,
    Reason::BriefAmongDoubtful,
];

impl Reason {
    /// The text written to the files.
    pub fn text(&self) -> &str {
        match self {
            Reason::NoWalkerFound => "no walker found",
            Reason::Reacquired => "re-acquired after the walker was lost",
            Reason::SizeMismatch => "its size does not match the walker's",
            Reason::AwayUnconfirmed => "found away from where the walker was, not yet confirmed",
            Reason::StillAway => "not moving and away from where the walker stood",
            Reason::StillUnconfirmed => "not moving, and not yet seen moving from here",
            Reason::SmallerThanUsual => "seen only in part: smaller than the walker's usual size",
            Reason::ShorterThanUsual => "seen only in part: shorter than the walker's usual length",
            Reason::LargerThanWalker => "larger than the walker: something else moved with it",
            Reason::TooFast => "jumped faster than a walker moves",
            Reason::BesideSeenInPart => "next to frames where it was seen only in part",
            Reason::WeaklySeen => "seen only faintly, not confirmed against the floor",
            Reason::UnlikeTemplate => "does not look like the walker the run learned",
            Reason::LostBeforeFound => {
                "before the walker was first found: followed back from there, it was lost"
            }
            Reason::UntrustedOrigin => {
                "before the first trusted frame, measured off the walker's body: not the origin"
            }
            Reason::BriefAmongDoubtful => "detected only for a moment, between doubtful frames",
            Reason::Other(text) => text,
        }
    }

    /// The reason a file's text names (`Other` when this version names no
    /// reason so).
    pub fn from_text(text: &str) -> Reason {
        NAMED
            .iter()
            .find(|reason| reason.text() == text)
            .copied()
            .unwrap_or_else(|| Reason::Other(intern(text)))
    }
}

/// Distinct texts of `Other` kept at most; a file with more (not one
/// walkertrack wrote: it has a handful) gets the rest as one generic text.
const MAX_OTHER: usize = 256;

/// `text`, stored once for the process, so that reading a folder again
/// costs nothing.
fn intern(text: &str) -> &'static str {
    static TEXTS: OnceLock<Mutex<BTreeSet<&'static str>>> = OnceLock::new();
    let mut texts = TEXTS
        .get_or_init(|| Mutex::new(BTreeSet::new()))
        .lock()
        // The set only grows by whole entries: a panic elsewhere leaves it usable.
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(&known) = texts.get(text) {
        return known;
    }
    if texts.len() >= MAX_OTHER {
        return "doubtful (the file's reason was not kept: too many distinct reasons)";
    }
    let stored: &'static str = Box::leak(text.to_string().into_boxed_str());
    texts.insert(stored);
    stored
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.text())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_named_reason_has_its_own_text_and_reads_back_to_itself() {
        let mut texts: Vec<&str> = NAMED.iter().map(Reason::text).collect();
        texts.sort_unstable();
        texts.dedup();
        assert_eq!(texts.len(), NAMED.len(), "two reasons share a text");
        for reason in &NAMED {
            assert_eq!(Reason::from_text(reason.text()), *reason);
            assert!(!matches!(reason, Reason::Other(_)));
        }
    }

    #[test]
    fn a_text_no_reason_names_is_kept_as_it_was() {
        let read = Reason::from_text("not moving, and \"here\"");
        assert_eq!(read, Reason::Other("not moving, and \"here\""));
        assert_eq!(read.to_string(), "not moving, and \"here\"");
    }
}
