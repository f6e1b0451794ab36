//! Monte-Carlo campaigns (docs/campaign.md): many seeded flights of one
//! scenario with dispersed winds, turbulence, initial states, UGV and
//! sensors, run in parallel, each episode's result depending only on the
//! campaign's seed and its number.
//!
//! [`dispersions`] (the file, the draw of episode `i`) -> [`episode`] (the
//! draw applied, the flight, its row) -> [`table`] (the CSV) and
//! [`summary`] (rates, percentiles, worst episodes); [`run`] here runs the
//! episodes on worker threads.

pub mod dispersions;
pub mod episode;
pub mod summary;
pub mod table;

use crate::error::Error;
use crate::scenario_file::ScenarioFile;
use crate::sim::Simulation;
use dispersions::Dispersions;
use episode::EpisodeRow;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// What a campaign is: everything its results depend on.
#[derive(Clone, Debug)]
pub struct Campaign {
    /// The scenario every episode disperses.
    pub scenario: ScenarioFile,
    /// The dispersions.
    pub dispersions: Dispersions,
    /// The campaign's seed.
    pub seed: u64,
    /// Episodes `0..episodes`.
    pub episodes: u64,
}

/// Which flights' logs a campaign keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KeepLogs {
    /// The worst episodes' (flown again at the end).
    Worst,
    /// Every episode's.
    All,
    /// None.
    None,
}

impl KeepLogs {
    /// The choice named `name` (`worst`, `all`, `none`).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "worst" => Some(KeepLogs::Worst),
            "all" => Some(KeepLogs::All),
            "none" => Some(KeepLogs::None),
            _ => None,
        }
    }
}

/// A campaign directory's manifest (`campaign.toml`): what `--resume`
/// needs besides the scenario and dispersion files beside it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The campaign's seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u64,
    /// The episode table's path.
    pub csv: String,
    /// Which logs are kept.
    pub keep_logs: KeepLogs,
}

/// The manifest's, scenario's and dispersions' file names in a campaign
/// directory.
pub const MANIFEST: &str = "campaign.toml";
/// The scenario's copy.
pub const SCENARIO: &str = "scenario.toml";
/// The dispersions' copy.
pub const DISPERSIONS: &str = "dispersions.toml";

/// A finished episode, as the workers report it.
pub type Finished = Result<(EpisodeRow, Option<Simulation>), Error>;

impl Campaign {
    /// Flies episode `episode` (its row, and its flight if it engaged).
    pub fn fly(&self, episode: u64) -> Finished {
        episode::fly(&self.scenario, &self.dispersions, self.seed, episode)
    }

    /// The rows of `episodes`, flown on `jobs` threads, in episode order.
    pub fn rows(&self, episodes: &[u64], jobs: usize) -> Result<Vec<EpisodeRow>, Error> {
        let mut rows = Vec::with_capacity(episodes.len());
        run(
            self,
            episodes,
            jobs,
            false,
            &AtomicBool::new(false),
            &mut |f| {
                rows.push(f?.0);
                Ok(())
            },
        )?;
        rows.sort_by_key(|r| r.episode);
        Ok(rows)
    }
}

/// Flies `episodes` of `campaign` on `jobs` worker threads, handing each
/// finished one to `done` (on the calling thread, in the order they
/// finish) with its simulation if `keep` asks for it. Stops taking new
/// episodes once `stop` is set or `done` fails; returns `done`'s first
/// error.
pub fn run(
    campaign: &Campaign,
    episodes: &[u64],
    jobs: usize,
    keep: bool,
    stop: &AtomicBool,
    done: &mut dyn FnMut(Finished) -> Result<(), Error>,
) -> Result<(), Error> {
    let next = AtomicUsize::new(0);
    let (tx, rx) = std::sync::mpsc::channel::<Finished>();
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, episodes.len().max(1)) {
            let tx = tx.clone();
            let next = &next;
            s.spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let Some(&i) = episodes.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let r = campaign
                        .fly(i)
                        .map(|(row, sim)| (row, sim.filter(|_| keep)));
                    if tx.send(r).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut first_error = Ok(());
        for finished in rx {
            if first_error.is_ok() {
                if let Err(e) = done(finished) {
                    stop.store(true, Ordering::Relaxed);
                    first_error = Err(e);
                }
            }
        }
        first_error
    })
}

/// The number of threads for `jobs` (0: one per core).
pub fn jobs(jobs: usize) -> usize {
    rdv_core::parallel::resolve_threads(jobs)
}
