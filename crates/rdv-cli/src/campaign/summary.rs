//! A campaign's aggregate ([`CampaignSummary`]): outcome rates with their
//! 95 % Wilson intervals, touchdown-error and replan-time percentiles, and
//! the worst episodes with the command that replays each. Computed from
//! the episode rows alone, so a resumed campaign's summary is the same as
//! an uninterrupted one's.

use super::episode::{EpisodeRow, Outcome};
use crate::sim::summary::percentile;
use serde::Serialize;
use std::collections::BTreeMap;

/// The normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Episodes listed as the worst.
pub const WORST: usize = 10;

/// A count out of the episodes, its rate and 95 % Wilson interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rate {
    /// Episodes with this outcome.
    pub count: usize,
    /// `count / episodes`.
    pub rate: f64,
    /// The Wilson score interval's lower end (95 %).
    pub wilson_lo: f64,
    /// Its upper end.
    pub wilson_hi: f64,
}

/// The Wilson score interval of `k` successes in `n` trials at normal
/// quantile `z` (Wilson 1927): `(lo, hi)`; `(0, 1)` for `n = 0`.
pub fn wilson(k: usize, n: usize, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

impl Rate {
    fn of(count: usize, n: usize) -> Self {
        let (lo, hi) = wilson(count, n, Z95);
        Self {
            count,
            rate: if n == 0 {
                f64::NAN
            } else {
                count as f64 / n as f64
            },
            wilson_lo: lo,
            wilson_hi: hi,
        }
    }
}

/// Percentiles (nearest rank) of one quantity; `None` without values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Percentiles {
    /// Values.
    pub count: usize,
    /// Median.
    pub p50: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Of `values` (non-finite ones left out); `None` if none is left.
    pub fn of(values: impl Iterator<Item = f64>) -> Option<Self> {
        let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let max = *v.last()?;
        Some(Self {
            count: v.len(),
            p50: percentile(&v, 0.5),
            p95: percentile(&v, 0.95),
            p99: percentile(&v, 0.99),
            max,
        })
    }
}

/// One of the worst episodes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WorstEpisode {
    /// Episode number.
    pub episode: u64,
    /// Outcome name.
    pub outcome: String,
    /// Why.
    pub reason: String,
    /// Touchdown position error \[m\], if it touched down.
    pub position_error_m: Option<f64>,
    /// The command line that flies it again.
    pub replay: String,
}

/// The aggregate of a campaign.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CampaignSummary {
    /// Scenario name.
    pub scenario: String,
    /// The campaign's seed.
    pub seed: u64,
    /// Episodes in the table.
    pub episodes: usize,
    /// Landed: touched down within every tolerance.
    pub landed: Rate,
    /// Missed: touched down outside one, or never (unsafe).
    pub missed: Rate,
    /// Aborted: a safe go-around, or never engaged.
    pub aborted: Rate,
    /// Reason -> episodes, for those that did not land.
    pub reasons: BTreeMap<String, usize>,
    /// Touchdown errors of every episode that touched down: quantity ->
    /// percentiles (`position_error_m` is `hypot(e_x, e_y)`; the others
    /// absolute values).
    pub touchdown: BTreeMap<String, Percentiles>,
    /// Per episode, its replans' median wall-clock time \[s\] (timing).
    pub replan_median_s: Option<Percentiles>,
    /// Per episode, its slowest replan \[s\] (timing).
    pub replan_max_s: Option<Percentiles>,
    /// Replans past their deadline, all episodes.
    pub deadline_misses: usize,
    /// The worst episodes: missed before aborted before landed, then by
    /// touchdown position error.
    pub worst: Vec<WorstEpisode>,
}

/// One quantity of a row.
type Quantity = fn(&EpisodeRow) -> Option<f64>;

/// How bad a row is: larger is worse.
fn badness(r: &EpisodeRow) -> (Outcome, f64) {
    let e = r.position_error().unwrap_or(f64::INFINITY);
    (r.outcome, if e.is_nan() { f64::INFINITY } else { e })
}

impl CampaignSummary {
    /// The summary of `rows`; `replay(episode)` is the command that flies
    /// an episode again.
    pub fn of(
        scenario: &str,
        seed: u64,
        rows: &[EpisodeRow],
        replay: &dyn Fn(u64) -> String,
    ) -> Self {
        let n = rows.len();
        let count = |o: Outcome| rows.iter().filter(|r| r.outcome == o).count();
        let mut reasons = BTreeMap::new();
        for r in rows.iter().filter(|r| r.outcome != Outcome::Landed) {
            *reasons.entry(r.reason.clone()).or_insert(0) += 1;
        }
        let mut touchdown = BTreeMap::new();
        let quantities: [(&str, Quantity); 6] = [
            ("position_error_m", |r| r.position_error()),
            ("e_x_abs_m", |r| r.touchdown.map(|t| t[1].abs())),
            ("e_y_abs_m", |r| r.touchdown.map(|t| t[2].abs())),
            ("e_chi_abs_deg", |r| r.touchdown.map(|t| t[3].abs())),
            ("e_v_abs_m_s", |r| r.touchdown.map(|t| t[4].abs())),
            ("sink_rate_m_s", |r| r.touchdown.map(|t| t[5])),
        ];
        for (name, q) in quantities {
            if let Some(p) = Percentiles::of(rows.iter().filter_map(q)) {
                touchdown.insert(name.to_string(), p);
            }
        }
        let mut order: Vec<&EpisodeRow> = rows.iter().collect();
        order.sort_by(|a, b| {
            let (oa, ea) = badness(a);
            let (ob, eb) = badness(b);
            ob.cmp(&oa)
                .then(eb.total_cmp(&ea))
                .then(a.episode.cmp(&b.episode))
        });
        let worst = order
            .iter()
            .take(WORST)
            .map(|r| WorstEpisode {
                episode: r.episode,
                outcome: r.outcome.name().to_string(),
                reason: r.reason.clone(),
                position_error_m: r.position_error(),
                replay: replay(r.episode),
            })
            .collect();
        Self {
            scenario: scenario.to_string(),
            seed,
            episodes: n,
            landed: Rate::of(count(Outcome::Landed), n),
            missed: Rate::of(count(Outcome::Missed), n),
            aborted: Rate::of(count(Outcome::Aborted), n),
            reasons,
            touchdown,
            replan_median_s: Percentiles::of(rows.iter().map(|r| r.replan_time_s[0])),
            replan_max_s: Percentiles::of(rows.iter().map(|r| r.replan_time_s[1])),
            deadline_misses: rows.iter().map(|r| r.replans[2]).sum(),
            worst,
        }
    }

    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The summary in a few lines for the terminal.
    pub fn text(&self) -> String {
        let rate = |name: &str, r: &Rate| {
            format!(
                "{name:<15} {:5} of {} = {:6.2} % (95 % Wilson interval {:.2} to {:.2} %)\n",
                r.count,
                self.episodes,
                100.0 * r.rate,
                100.0 * r.wilson_lo,
                100.0 * r.wilson_hi
            )
        };
        let mut out = format!(
            "campaign        {} episodes of {}, seed {}\n",
            self.episodes, self.scenario, self.seed
        );
        out += &rate("landed", &self.landed);
        out += &rate("aborted (safe)", &self.aborted);
        out += &rate("missed", &self.missed);
        if let Some(p) = self.touchdown.get("position_error_m") {
            out += &format!(
                "touchdown       position error p50 {:.3} m, p95 {:.3} m, p99 {:.3} m, max {:.3} m ({} touchdowns)\n",
                p.p50, p.p95, p.p99, p.max, p.count
            );
        }
        if let Some(p) = self.replan_max_s {
            out += &format!(
                "replans         slowest per episode: p50 {:.1} ms, p95 {:.1} ms, max {:.1} ms; {} past their deadline\n",
                1e3 * p.p50,
                1e3 * p.p95,
                1e3 * p.max,
                self.deadline_misses
            );
        }
        for (reason, n) in &self.reasons {
            out += &format!("not landed      {n} x {reason}\n");
        }
        if let Some(w) = self.worst.first() {
            out += &format!(
                "worst           episode {} ({}): {}\n",
                w.episode, w.outcome, w.replay
            );
        }
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_its_published_values() {
        // Newcombe (1998), Statistics in Medicine 17, table I: 81/263
        // -> 0.2553 to 0.3662; 15/148 -> 0.0624 to 0.1605; 0/20 -> 0 to 0.1611
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
        ] {
            let (l, h) = wilson(k, n, Z95);
            assert!(
                (l - lo).abs() < 5e-5 && (h - hi).abs() < 5e-5,
                "{k}/{n}: {l} {h}"
            );
        }
        // symmetric: k successes are n - k failures
        let (l, h) = wilson(7, 40, Z95);
        let (l2, h2) = wilson(33, 40, Z95);
        assert!((l - (1.0 - h2)).abs() < 1e-15 && (h - (1.0 - l2)).abs() < 1e-15);
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let p = Percentiles::of((1..=100).map(f64::from).chain([f64::NAN])).expect("values");
        assert_eq!(
            (p.count, p.p50, p.p95, p.p99, p.max),
            (100, 50.0, 95.0, 99.0, 100.0)
        );
        assert!(Percentiles::of([f64::NAN].into_iter()).is_none());
    }
}
