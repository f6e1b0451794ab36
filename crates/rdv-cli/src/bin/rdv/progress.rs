//! Progress output while solving: a live line on a terminal, plain lines
//! otherwise, nothing with `--quiet`.

use rdv_core::pronto::IterationRecord;
use std::io::IsTerminal;

/// Whether progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// On standard error.
    Shown,
    /// Not at all (`--quiet`).
    Quiet,
}

impl Progress {
    /// `Quiet` with `--quiet`.
    pub fn from_quiet(quiet: bool) -> Self {
        if quiet {
            Progress::Quiet
        } else {
            Progress::Shown
        }
    }

    /// The sink each iteration's record goes to.
    pub fn sink(self) -> Box<dyn FnMut(&IterationRecord)> {
        if self == Progress::Quiet {
            return Box::new(|_| {});
        }
        if std::io::stderr().is_terminal() {
            let bar = indicatif::ProgressBar::new_spinner();
            Box::new(move |r| {
                bar.set_message(line(r));
                bar.tick();
            })
        } else {
            Box::new(move |r| eprintln!("{}", line(r)))
        }
    }
}

/// One iteration's progress line.
fn line(r: &IterationRecord) -> String {
    format!(
        "phase {} stage {:2} it {:4}  cost {:12.6}  decrement {:9.2e}  step {:5.3}  worst violation {:9.2e}{}",
        r.phase.number(),
        r.stage,
        r.iteration,
        r.cost,
        r.decrement,
        r.step,
        r.worst_violation,
        if r.first_order { "  (first order)" } else { "" }
    )
}
