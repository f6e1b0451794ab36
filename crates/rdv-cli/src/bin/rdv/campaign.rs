//! `rdv campaign`: many seeded flights on all cores, their table and
//! summary, resumable after an interruption.

use indicatif::{ProgressBar, ProgressStyle};
use rdv_cli::args::CampaignArgs;
use rdv_cli::campaign::dispersions::{default_text, Dispersions};
use rdv_cli::campaign::episode::{EpisodeRow, Outcome};
use rdv_cli::campaign::summary::CampaignSummary;
use rdv_cli::campaign::table::Table;
use rdv_cli::campaign::{
    jobs, run as run_episodes, Campaign, KeepLogs, Manifest, DISPERSIONS, MANIFEST, SCENARIO,
};
use rdv_cli::error::Error;
use rdv_cli::files::{read_text, write_atomic, Output};
use rdv_cli::log::sim::write_sim_mcap;
use rdv_cli::overrides::{check_jobs, Caller};
use rdv_cli::scenario_file::{file_name_part, ScenarioFile};
use rdv_cli::summary::Timing;
use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;

/// A campaign ready to fly: what it is, where it goes, what is done.
struct Prepared {
    campaign: Campaign,
    dir: PathBuf,
    csv: PathBuf,
    keep: KeepLogs,
    rows: Vec<EpisodeRow>,
    table: Table,
}

/// Runs `rdv campaign`: exit 0 when every episode has flown (whatever
/// their outcomes: the table and summary say them), 2 on bad input.
pub fn run(a: CampaignArgs) -> Result<ExitCode, Error> {
    let jobs = jobs(check_jobs(a.jobs, Caller::CommandLine)?);
    if a.print_dispersions {
        let (file, _) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
        out!("{}", default_text(&file));
        return Ok(ExitCode::SUCCESS);
    }
    let summary_out = a.summary_json.as_deref().map(Output::parse);
    if let Some(o) = &summary_out {
        o.check()?;
    }
    let p = match &a.resume {
        Some(dir) => resume(dir)?,
        None => start(&a)?,
    };
    let Prepared {
        campaign,
        dir,
        csv,
        keep,
        mut rows,
        mut table,
    } = p;
    let done: BTreeSet<u64> = rows.iter().map(|r| r.episode).collect();
    let todo: Vec<u64> = (0..campaign.episodes)
        .filter(|i| !done.contains(i))
        .collect();
    let mut progress = Progress::new(campaign.episodes, rows.len() as u64, a.quiet);
    for r in &rows {
        progress.count(r.outcome);
    }
    let logs = dir.join("logs");
    if keep != KeepLogs::None {
        create_dir(&logs)?;
    }
    let stop = AtomicBool::new(false);
    run_episodes(
        &campaign,
        &todo,
        jobs,
        keep == KeepLogs::All,
        &stop,
        &mut |f| {
            let (row, sim) = f?;
            table.push(&row)?;
            if let Some(sim) = sim {
                write_sim_mcap(&sim, &logs.join(log_name(row.episode)), Timing::Exclude)?;
            }
            progress.finished(row.outcome);
            rows.push(row);
            Ok(())
        },
    )?;
    progress.end();
    table.finish(&mut rows)?;
    let replay = |i: u64| replay_command(&dir, campaign.seed, i);
    let summary = CampaignSummary::of(&campaign.scenario.name, campaign.seed, &rows, &replay);
    if keep == KeepLogs::Worst {
        keep_worst(&campaign, &summary, &rows, &logs, jobs)?;
    }
    let json = summary.to_json();
    write_atomic(&dir.join("summary.json"), (json.clone() + "\n").as_bytes())?;
    if let Some(o) = &summary_out {
        o.write(&json)?;
    }
    let report = format!(
        "{}table           {}\nsummary         {}\n",
        summary.text(),
        csv.display(),
        dir.join("summary.json").display()
    );
    if summary_out.as_ref().is_some_and(Output::is_stdout) {
        err!("{report}");
    } else {
        out!("{report}");
    }
    Ok(ExitCode::SUCCESS)
}

fn create_dir(d: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(d).map_err(|e| Error::Io {
        path: d.display().to_string(),
        message: e.to_string(),
    })
}

fn log_name(episode: u64) -> String {
    format!("episode_{episode:06}.mcap")
}

/// A path as a shell word (quoted when it needs to be).
fn shell_word(p: &Path) -> String {
    let s = p.display().to_string();
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "/._-+".contains(c))
    {
        s
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// The command line that flies episode `i` again.
fn replay_command(dir: &Path, seed: u64, i: u64) -> String {
    format!(
        "rdv simulate --scenario {} --dispersions {} --campaign-seed {seed} --episode {i}",
        shell_word(&dir.join(SCENARIO)),
        shell_word(&dir.join(DISPERSIONS))
    )
}

/// A new campaign from the command line: its directory written (scenario,
/// dispersions, manifest) and an empty table.
fn start(a: &CampaignArgs) -> Result<Prepared, Error> {
    let (scenario, scenario_text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
    let dispersions_text = match &a.dispersions {
        Some(p) => read_text(p)?,
        None => default_text(&scenario),
    };
    let origin = a
        .dispersions
        .as_ref()
        .map_or("the default dispersions".to_string(), |p| {
            p.display().to_string()
        });
    let dispersions = Dispersions::parse(&dispersions_text, &origin)?;
    let dir = a
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("campaign_{}", file_name_part(&scenario.name))));
    if dir.join(MANIFEST).exists() {
        return Err(Error::Usage(format!(
            "{} holds a campaign already: resume it with --resume {}, or give another --out-dir",
            dir.display(),
            dir.display()
        )));
    }
    create_dir(&dir)?;
    let csv = a.csv.clone().unwrap_or_else(|| dir.join("episodes.csv"));
    let keep = KeepLogs::from_name(&a.keep_logs).unwrap_or(KeepLogs::Worst);
    let table = Table::create(&csv)?;
    write_atomic(&dir.join(SCENARIO), scenario_text.as_bytes())?;
    write_atomic(&dir.join(DISPERSIONS), dispersions_text.as_bytes())?;
    let manifest = Manifest {
        seed: a.seed,
        episodes: a.episodes,
        csv: manifest_csv(&dir, &csv),
        keep_logs: keep,
    };
    let text = toml::to_string(&manifest).map_err(|e| Error::Internal(e.to_string()))?;
    let head = "# rdv campaign manifest: `rdv campaign --resume DIR` reads it\n";
    write_atomic(&dir.join(MANIFEST), (head.to_string() + &text).as_bytes())?;
    Ok(Prepared {
        campaign: Campaign {
            scenario,
            dispersions,
            seed: a.seed,
            episodes: a.episodes,
        },
        dir,
        csv,
        keep,
        rows: Vec::new(),
        table,
    })
}

/// The table's path as the manifest keeps it: relative to the campaign's
/// directory when inside it, else absolute, so that `--resume` works from
/// any working directory.
fn manifest_csv(dir: &Path, csv: &Path) -> String {
    if let Ok(inside) = csv.strip_prefix(dir) {
        return inside.display().to_string();
    }
    let absolute = match (csv.parent(), csv.file_name()) {
        (Some(parent), Some(name)) => std::fs::canonicalize(if parent.as_os_str().is_empty() {
            Path::new(".")
        } else {
            parent
        })
        .map(|p| p.join(name)),
        _ => Err(std::io::Error::other("no file name")),
    };
    absolute
        .unwrap_or_else(|_| csv.to_path_buf())
        .display()
        .to_string()
}

/// The interrupted campaign in `dir`, with its finished rows.
fn resume(dir: &Path) -> Result<Prepared, Error> {
    let manifest_path = dir.join(MANIFEST);
    let text = read_text(&manifest_path)?;
    let manifest: Manifest = toml::from_str(&text).map_err(|e| Error::Parse {
        origin: manifest_path.display().to_string(),
        message: e.message().trim().to_string(),
    })?;
    let (scenario, _) = ScenarioFile::load(&dir.join(SCENARIO))?;
    let d_path = dir.join(DISPERSIONS);
    let dispersions_text = read_text(&d_path)?;
    let dispersions = Dispersions::parse(&dispersions_text, &d_path.display().to_string())?;
    // relative: to the campaign's directory
    let csv = dir.join(&manifest.csv);
    let (rows, table) = Table::resume(&csv)?;
    if let Some(r) = rows.iter().find(|r| r.episode >= manifest.episodes) {
        return Err(Error::Usage(format!(
            "{}: episode {} is outside the campaign's {} episodes",
            csv.display(),
            r.episode,
            manifest.episodes
        )));
    }
    Ok(Prepared {
        campaign: Campaign {
            scenario,
            dispersions,
            seed: manifest.seed,
            episodes: manifest.episodes,
        },
        dir: dir.to_path_buf(),
        csv,
        keep: manifest.keep_logs,
        rows,
        table,
    })
}

/// Flies the worst episodes again on `jobs` threads and logs them; each
/// must give its row again to the last bit (the campaign's determinism,
/// checked).
fn keep_worst(
    campaign: &Campaign,
    summary: &CampaignSummary,
    rows: &[EpisodeRow],
    logs: &Path,
    jobs: usize,
) -> Result<(), Error> {
    let worst: Vec<u64> = summary.worst.iter().map(|w| w.episode).collect();
    let stop = AtomicBool::new(false);
    run_episodes(campaign, &worst, jobs, true, &stop, &mut |f| {
        let (row, sim) = f?;
        let before = rows.iter().find(|r| r.episode == row.episode);
        let cells = |r: &EpisodeRow| r.without_timing().cells();
        if before.map(cells) != Some(cells(&row)) {
            return Err(Error::Internal(format!(
                "episode {} flown again gave another result: the campaign is not deterministic",
                row.episode
            )));
        }
        match sim {
            Some(sim) => write_sim_mcap(&sim, &logs.join(log_name(row.episode)), Timing::Exclude),
            None => Ok(()),
        }
    })
}

/// The campaign's progress on standard error: a bar with the running
/// success rate and an ETA on a terminal, plain lines otherwise.
struct Progress {
    bar: Option<ProgressBar>,
    total: u64,
    done: u64,
    counts: [u64; 3],
    every: u64,
    quiet: bool,
}

impl Progress {
    fn new(total: u64, done: u64, quiet: bool) -> Self {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(total);
            if let Ok(style) =
                ProgressStyle::with_template("{bar:30} {pos}/{len} episodes  {msg}  ETA {eta}")
            {
                b.set_style(style);
            }
            b.set_position(done);
            b
        });
        Self {
            bar,
            total,
            done,
            counts: [0; 3],
            every: (total / 20).max(1),
            quiet,
        }
    }

    /// Counts an episode already in the table.
    fn count(&mut self, o: Outcome) {
        if let Some(c) = self.counts.get_mut(o as usize) {
            *c += 1;
        }
    }

    fn message(&self) -> String {
        let [landed, aborted, missed] = self.counts;
        let n = self.done.max(1) as f64;
        format!(
            "landed {:.1} % ({landed}), aborted {aborted}, missed {missed}",
            100.0 * landed as f64 / n
        )
    }

    fn finished(&mut self, o: Outcome) {
        self.count(o);
        self.done += 1;
        match &self.bar {
            Some(b) => {
                b.set_message(self.message());
                b.inc(1);
            }
            None if !self.quiet && (self.done % self.every == 0 || self.done == self.total) => {
                errln!(
                    "campaign: {} of {} episodes, {}",
                    self.done,
                    self.total,
                    self.message()
                );
            }
            None => {}
        }
    }

    fn end(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }
}
