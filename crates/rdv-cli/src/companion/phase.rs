//! What the companion is doing ([`Phase`], docs/companion.md, "Phases"),
//! and the `STATUSTEXT` it sends on every change of it.

use mavlink::dialects::common::MavSeverity;

/// Why a landing was aborted into a go-around.
#[derive(Clone, Debug, PartialEq)]
pub enum GoAroundReason {
    /// A vehicle's telemetry is older than the timeout (named).
    Telemetry(&'static str),
    /// Replans kept failing (this many in a row).
    ReplanFailures(usize),
    /// Below the decision height the plan predicted a miss (the tolerance named).
    PredictedMiss(&'static str),
}

impl GoAroundReason {
    /// The reason as the `STATUSTEXT` gives it.
    pub fn text(&self) -> String {
        match self {
            GoAroundReason::Telemetry(v) => format!("telemetry {v}"),
            GoAroundReason::ReplanFailures(n) => format!("{n} replans failed"),
            GoAroundReason::PredictedMiss(m) => format!("predicted {m} miss"),
        }
    }
}

/// The companion's phase.
#[derive(Clone, Debug, PartialEq)]
pub enum Phase {
    /// Not engaged: waiting for this (said in a few words).
    Waiting(String),
    /// Solving the first plan.
    Planning,
    /// Flying the plan, above the decision height.
    Tracking,
    /// Flying the plan below the decision height.
    Landing,
    /// Touched down on the UGV.
    Touchdown,
    /// Climbing out of an aborted landing (latched).
    GoAround(GoAroundReason),
    /// Stopped by a signal.
    Stopped,
}

impl Phase {
    /// The `STATUSTEXT` of entering this phase: its severity and its text,
    /// starting `rdv: ` (at most 50 bytes: MAVLink's field).
    pub fn status_text(&self) -> (MavSeverity, String) {
        let (sev, text) = match self {
            Phase::Waiting(what) => (
                MavSeverity::MAV_SEVERITY_INFO,
                format!("rdv: waiting: {what}"),
            ),
            Phase::Planning => (MavSeverity::MAV_SEVERITY_INFO, "rdv: planning".into()),
            Phase::Tracking => (MavSeverity::MAV_SEVERITY_INFO, "rdv: tracking".into()),
            Phase::Landing => (MavSeverity::MAV_SEVERITY_INFO, "rdv: landing".into()),
            Phase::Touchdown => (MavSeverity::MAV_SEVERITY_INFO, "rdv: touchdown".into()),
            Phase::GoAround(r) => (
                MavSeverity::MAV_SEVERITY_WARNING,
                format!("rdv: go-around: {}", r.text()),
            ),
            Phase::Stopped => (MavSeverity::MAV_SEVERITY_WARNING, "rdv: stopped".into()),
        };
        (sev, truncate(text, 50))
    }

    /// Whether setpoints are streamed in this phase.
    pub fn streams(&self) -> bool {
        matches!(
            self,
            Phase::Tracking | Phase::Landing | Phase::Touchdown | Phase::GoAround(_)
        )
    }

    /// Whether the plan is being flown (tracking or landing).
    pub fn flying_plan(&self) -> bool {
        matches!(self, Phase::Tracking | Phase::Landing)
    }
}

/// `text` cut to at most `n` bytes on a character boundary.
fn truncate(mut text: String, n: usize) -> String {
    while text.len() > n {
        text.pop();
    }
    text
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    /// Every text starts `rdv: ` and fits MAVLink's 50 bytes; go-arounds warn.
    #[test]
    fn status_texts_start_with_rdv_and_fit() {
        let long = "x".repeat(80);
        for p in [
            Phase::Waiting(long),
            Phase::Planning,
            Phase::Tracking,
            Phase::Landing,
            Phase::Touchdown,
            Phase::GoAround(GoAroundReason::Telemetry("uav")),
            Phase::Stopped,
        ] {
            let (sev, t) = p.status_text();
            assert!(t.starts_with("rdv: ") && t.len() <= 50, "{t}");
            if matches!(p, Phase::GoAround(_)) {
                assert_eq!(sev, MavSeverity::MAV_SEVERITY_WARNING);
                assert_eq!(t, "rdv: go-around: telemetry uav");
            }
        }
    }
}
