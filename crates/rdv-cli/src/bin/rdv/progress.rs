//! Progress output while solving, on standard error: in the user's words
//! by default (a live line on a terminal, plain lines otherwise), in the
//! solver's terms with `--verbose`, nothing with `--quiet`; and for a
//! sweep only a live line that gives way to the table's rows.

use indicatif::ProgressBar;
use rdv_core::pronto::{IterationRecord, Settings, SolverPhase};
use std::io::IsTerminal;

/// How much progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// Phase, stage, iteration, cost and constraints in plain words.
    Shown,
    /// Every iteration in the solver's terms (decrement, step, first order).
    Verbose,
    /// A live line on a terminal only, cleared when the run ends (a
    /// sweep, whose rows are its progress).
    LiveOnly,
    /// Nothing (`--quiet`).
    Quiet,
}

/// The legend printed above plain progress lines.
const LEGEND: &str =
    "progress: phase (feasibility: reach the constraints; optimising: lower the cost), \
barrier stage (the constraints' barrier tightens stage by stage), Newton iteration, cost, \
constraints (met, or the worst violation as a share of that constraint's range)";

impl Progress {
    /// From `--quiet` and `--verbose` (which clap keeps apart).
    pub fn from_flags(quiet: bool, verbose: bool) -> Self {
        match (quiet, verbose) {
            (true, _) => Progress::Quiet,
            (false, true) => Progress::Verbose,
            (false, false) => Progress::Shown,
        }
    }

    /// The sink of one solve's iterations, labelled `label` on a live line.
    pub fn sink(self, settings: &Settings, label: &str) -> Sink {
        let terminal = std::io::stderr().is_terminal();
        let live = terminal && matches!(self, Progress::Shown | Progress::LiveOnly);
        Sink {
            mode: self,
            bar: live.then(ProgressBar::new_spinner),
            label: label.to_string(),
            stages: StageCount::new(settings),
            legend_due: self == Progress::Shown && !terminal,
        }
    }
}

/// Where one solve's iterations go.
pub struct Sink {
    mode: Progress,
    bar: Option<ProgressBar>,
    label: String,
    stages: StageCount,
    legend_due: bool,
}

impl Sink {
    /// Reports one iteration.
    pub fn on(&mut self, r: &IterationRecord) {
        let text = match self.mode {
            Progress::Quiet => return,
            Progress::Verbose => return errln!("{}", verbose_line(r)),
            Progress::Shown | Progress::LiveOnly => self.plain_line(r),
        };
        match &self.bar {
            Some(bar) => {
                bar.set_message(format!("{}{text}", self.label));
                bar.tick();
            }
            None if self.mode == Progress::Shown => {
                if std::mem::take(&mut self.legend_due) {
                    errln!("{LEGEND}");
                }
                errln!("{text}");
            }
            None => {}
        }
    }

    /// Ends the run's progress: a live line is left standing after a solve
    /// and cleared in a sweep (its row replaces it).
    pub fn finish(self) {
        if let Some(bar) = self.bar {
            if self.mode == Progress::LiveOnly {
                bar.finish_and_clear();
            } else {
                bar.finish();
            }
        }
    }

    /// One iteration in plain words.
    fn plain_line(&self, r: &IterationRecord) -> String {
        let (phase, eps_final) = match r.phase {
            SolverPhase::Feasibility => ("feasibility", self.stages.feasibility_final),
            SolverPhase::Optimisation => ("optimising", self.stages.eps_final),
        };
        let (k, n) = self.stages.of(r.eps, eps_final);
        format!(
            "{phase:<11}  stage {k} of {n}  iteration {:3}  cost {:11.6}  constraints {}",
            r.iteration + 1,
            r.cost,
            constraints_word(r.worst_violation)
        )
    }
}

/// The worst scaled constraint value in words.
fn constraints_word(worst: f64) -> String {
    if worst.is_nan() {
        "not evaluated".to_string()
    } else if worst <= 0.0 {
        "met".to_string()
    } else {
        format!("violated (worst by {:.2} % of its range)", 100.0 * worst)
    }
}

/// One iteration in the solver's terms (`--verbose`).
fn verbose_line(r: &IterationRecord) -> String {
    format!(
        "{:<11} stage {:2} it {:4}  eps {:8.1e}  cost {:12.6}  decrement {:9.2e}  step {:5.3}  worst c {:9.2e}  {}",
        match r.phase {
            SolverPhase::Feasibility => "feasibility",
            SolverPhase::Optimisation => "optimising",
        },
        r.stage,
        r.iteration,
        r.eps,
        r.cost,
        r.decrement,
        r.step,
        r.worst_violation,
        if r.first_order { "first order" } else { "second order" }
    )
}

/// The barrier stages the schedule plans (solver.md §2): `eps` from
/// `eps_initial` shrunk by `eps_factor` down to a phase's final weight.
struct StageCount {
    eps_initial: f64,
    eps_factor: f64,
    eps_final: f64,
    feasibility_final: f64,
}

impl StageCount {
    fn new(s: &Settings) -> Self {
        Self {
            eps_initial: s.eps_initial,
            eps_factor: s.eps_factor,
            eps_final: s.eps_final,
            feasibility_final: s.feasibility_eps_final.max(s.eps_final),
        }
    }

    /// Stage `k` of `n` (1-based) for a stage of weight `eps` in a phase
    /// ending at `eps_final`; the refinements at the final weight count as
    /// its last stage.
    fn of(&self, eps: f64, eps_final: f64) -> (usize, usize) {
        let steps = |e: f64| (e / self.eps_initial).ln() / self.eps_factor.ln();
        let n = 1 + steps(eps_final).max(0.0).ceil() as usize;
        let k = 1 + steps(eps).max(0.0).round() as usize;
        (k.min(n), n)
    }
}
