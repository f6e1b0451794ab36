//! The `rdv` command line's arguments (clap): one struct per subcommand.
//! The checks of their values against their ranges are in [`crate::overrides`].

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// The `rdv` command line.
#[derive(Parser)]
#[command(
    name = "rdv",
    version,
    about = "Optimal UAV-UGV rendezvous trajectories (PRONTO with relaxed barrier)"
)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand)]
pub enum Command {
    /// Solve a scenario for one aggressiveness index and log the solution to MCAP.
    Solve(SolveArgs),
    /// Certify a trajectory for the hard-constrained problem: feasibility, KKT
    /// conditions with fitted multipliers, second-order check (KKT inertia).
    Certify(CertifyArgs),
    /// Solve for several aggressiveness indices and print the paper's comparison table.
    Sweep(SweepArgs),
    /// Fly the plan through turbulence, shear and gusts with the onboard
    /// loop (tracking, replanning, safety monitor) and log the flight to MCAP.
    Simulate(SimulateArgs),
    /// Fly many seeded episodes with dispersed winds, turbulence, initial
    /// states, UGV and sensors on all cores: landing success rates,
    /// touchdown errors and the worst episodes.
    Campaign(CampaignArgs),
    /// Run on a companion computer: read both vehicles' MAVLink telemetry,
    /// plan, replan and stream setpoints to the UAV's autopilot and the UGV.
    Companion(CompanionArgs),
    /// Verify an MCAP log written by rdv and print its summary and channels.
    Inspect(InspectArgs),
    /// Print a complete scenario file to start from.
    Scenario(ScenarioArgs),
    /// Validate a scenario file.
    Check(CheckArgs),
}

/// `rdv solve`
#[derive(Args)]
pub struct SolveArgs {
    /// Scenario file (TOML; `-` reads standard input); default: the built-in straight-line scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Aggressiveness index in [0, 1].
    #[arg(
        long,
        default_value_t = 0.5,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub kaggr: f64,
    /// Time step in seconds (overrides the scenario's).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Output MCAP file; default `SCENARIO_kK.mcap` (for example `straight_k0.50.mcap`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the summary JSON to FILE, or to standard output with `-`.
    #[arg(long)]
    pub summary_json: Option<String>,
    /// Iteration budget.
    #[arg(long, allow_hyphen_values = true, value_parser = at_least_one)]
    pub max_iter: Option<usize>,
    /// Wall-clock budget in seconds.
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub max_time: Option<f64>,
    /// Threads for the solver's per-knot work; 0: one per core. The
    /// solution is the same to the last bit on any number.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = thread_count)]
    pub threads: i64,
    /// No progress output.
    #[arg(long, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Progress and summary in the solver's own terms too (barrier
    /// stage, Newton decrement, step, first-order directions, grid).
    #[arg(long)]
    pub verbose: bool,
    /// Polish the solution by SQP on the hard-constrained problem (clarabel)
    /// and certify the result; the log and summary hold the polished trajectory.
    #[arg(long)]
    pub polish: bool,
    /// Certify the solution (KKT and second-order check); implied by --polish.
    #[arg(long)]
    pub certify: bool,
    /// Solve even a scenario that fails the feasibility pre-check
    /// (docs/feasibility.md), to see how the solver fails on it
    #[arg(long)]
    pub no_precheck: bool,
}

/// `rdv certify`
#[derive(Args)]
pub struct CertifyArgs {
    /// An MCAP log written by rdv (its scenario, k_aggr and dt are used);
    /// without it, the scenario is solved first.
    pub file: Option<PathBuf>,
    /// Scenario file (TOML; `-` reads standard input) to solve when no log is given; default: the built-in straight-line scenario.
    #[arg(long, conflicts_with = "file")]
    pub scenario: Option<PathBuf>,
    /// Aggressiveness index in [0, 1] when no log is given.
    #[arg(
        long,
        default_value_t = 0.5,
        allow_negative_numbers = true,
        allow_hyphen_values = true,
        conflicts_with = "file"
    )]
    pub kaggr: f64,
    /// Time step in seconds when no log is given.
    #[arg(
        long,
        allow_negative_numbers = true,
        allow_hyphen_values = true,
        conflicts_with = "file"
    )]
    pub dt: Option<f64>,
    /// Polish by SQP first and certify the polished trajectory.
    #[arg(long)]
    pub polish: bool,
    /// Write the certificate JSON to FILE, or to standard output with `-`.
    #[arg(long)]
    pub json: Option<String>,
    /// Largest log to read, in bytes (default 4 GiB).
    #[arg(long, value_parser = log_bytes)]
    pub max_log_bytes: Option<u64>,
}

/// `rdv sweep`
#[derive(Args)]
pub struct SweepArgs {
    /// Scenario file (TOML; `-` reads standard input); default: the built-in straight-line scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Comma-separated aggressiveness indices.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0,0.25,0.5,0.75,1",
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub kaggr: Vec<f64>,
    /// Write the table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write one MCAP log per run into this directory.
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Time step in seconds (overrides the scenario's).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    /// Threads for the solver's per-knot work; 0: one per core.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = thread_count)]
    pub threads: i64,
    /// No progress output.
    #[arg(long, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Each run's progress in the solver's terms (by default only the
    /// table's rows, each as its run finishes).
    #[arg(long)]
    pub verbose: bool,
}

/// `rdv inspect`
#[derive(Args)]
pub struct InspectArgs {
    /// The MCAP file (a log of `rdv solve` or of `rdv simulate`).
    pub file: PathBuf,
    /// Write the log's scenario to FILE: for a simulation, the scenario in
    /// effect (every setting of the flight, so `rdv simulate --scenario
    /// FILE` flies it again); for a solve, the scenario file as given.
    #[arg(long)]
    pub scenario_out: Option<PathBuf>,
    /// Print only what was verified (every log is verified; a defect
    /// exits 2 naming it): CRCs, indexes, statistics, the summary and
    /// attachments, message counts against the summary, finite states.
    #[arg(long)]
    pub verify: bool,
    /// Largest log to read, in bytes (default 4 GiB).
    #[arg(long, value_parser = log_bytes)]
    pub max_log_bytes: Option<u64>,
}

/// `rdv scenario`
#[derive(Args)]
pub struct ScenarioArgs {
    /// Built-in scenario: straight or turn90.
    #[arg(long, default_value = "straight")]
    pub name: String,
    /// The copy's `name` (its logs' default file names start with it);
    /// default: the built-in's name with `-copy`, so that the copy's logs
    /// never replace the built-in scenario's.
    #[arg(long = "as", value_name = "NAME")]
    pub as_name: Option<String>,
}

/// `rdv check`
#[derive(Args)]
pub struct CheckArgs {
    /// The scenario file (`-` reads standard input).
    pub file: PathBuf,
    /// Aggressiveness index the feasibility pre-check is made at (it sets
    /// the descent and the horizon)
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub kaggr: f64,
}

/// `rdv simulate`
#[derive(Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML; its `[simulation]` and `[touchdown]` sections
    /// set the disturbances; `-` reads standard input); default: the built-in
    /// straight-line scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Aggressiveness index in [0, 1].
    #[arg(
        long,
        default_value_t = 0.5,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub kaggr: f64,
    /// Turbulence level (MIL-F-8785C: W20 of 15, 30, 45 kt).
    #[arg(long, value_parser = ["none", "light", "moderate", "severe"])]
    pub turbulence: Option<String>,
    /// Wind speed at 20 ft that sets the turbulence, in m/s (instead of a level).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub w20: Option<f64>,
    /// Mean wind shear near the ground.
    #[arg(long, value_parser = ["log", "none"])]
    pub shear: Option<String>,
    /// Seed of every random draw.
    #[arg(long, allow_hyphen_values = true, value_parser = seed)]
    pub seed: Option<u64>,
    /// Time between replans in seconds (a whole number of the grid's steps).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub replan_period: Option<f64>,
    /// Newton steps of a real-time replan.
    #[arg(long, allow_hyphen_values = true, value_parser = at_least_one)]
    pub replan_steps: Option<usize>,
    /// Wall-clock deadline of a replan in seconds (the run then depends on the machine's speed).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub replan_deadline: Option<f64>,
    /// No replanning: the first plan with the regulator's feedback alone.
    #[arg(long, conflicts_with = "full_replan")]
    pub no_replan: bool,
    /// Full warm-started solves instead of real-time iterations.
    #[arg(long)]
    pub full_replan: bool,
    /// Output MCAP file; default `SCENARIO_kK_sim.mcap`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the summary JSON to FILE, or to standard output with `-`.
    #[arg(long)]
    pub summary_json: Option<String>,
    /// Log the replans' wall-clock solve times too (the log is then the machine's).
    #[arg(long)]
    pub log_timing: bool,
    /// Threads for the solver's per-knot work; 0: one per core.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = thread_count)]
    pub threads: i64,
    /// Fly episode `--episode` of a campaign with these dispersions (and
    /// `--campaign-seed`): the campaign's replay command.
    #[arg(
        long,
        requires_all = ["campaign_seed", "episode"],
        conflicts_with_all = ["kaggr", "seed", "turbulence", "w20", "replan_period", "replan_steps"]
    )]
    pub dispersions: Option<PathBuf>,
    /// The campaign's seed (with `--dispersions`).
    #[arg(long, requires = "dispersions", allow_hyphen_values = true, value_parser = seed)]
    pub campaign_seed: Option<u64>,
    /// The campaign's episode number (with `--dispersions`).
    #[arg(long, requires = "dispersions", allow_hyphen_values = true, value_parser = seed)]
    pub episode: Option<u64>,
}

/// `rdv companion`
#[derive(Args)]
pub struct CompanionArgs {
    /// MAVLink address: `udpin:0.0.0.0:14540` (listen; replies go to the
    /// last sender), `udpout:HOST:PORT`, `tcpout:HOST:PORT`,
    /// `serial:/dev/ttyAMA0:921600`.
    #[arg(long)]
    pub mavlink: String,
    /// Scenario file (TOML); default: the built-in straight-line scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Aggressiveness index in [0, 1].
    #[arg(
        long,
        default_value_t = 0.5,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub kaggr: f64,
    /// The UAV's MAVLink system id (rdv sends as its component 191).
    #[arg(long, default_value_t = 1)]
    pub uav_sysid: u8,
    /// The UGV's MAVLink system id.
    #[arg(long, default_value_t = 2)]
    pub ugv_sysid: u8,
    /// Setpoint rate in Hz (10 to 50).
    #[arg(
        long,
        default_value_t = 20.0,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub rate: f64,
    /// Time between replans in seconds (a whole number of the grid's steps).
    #[arg(long, allow_negative_numbers = true, allow_hyphen_values = true)]
    pub replan_period: Option<f64>,
    /// Newton steps of a real-time replan.
    #[arg(long, allow_hyphen_values = true, value_parser = at_least_one)]
    pub replan_steps: Option<usize>,
    /// Telemetry older than this many seconds aborts the landing (go-around).
    #[arg(
        long,
        default_value_t = 0.5,
        allow_negative_numbers = true,
        allow_hyphen_values = true
    )]
    pub telemetry_timeout: f64,
    /// MCAP log, written when the companion stops (also on SIGINT/SIGTERM).
    #[arg(long)]
    pub log: Option<PathBuf>,
}

/// `rdv campaign`
#[derive(Args)]
pub struct CampaignArgs {
    /// Scenario file (TOML); default: the built-in straight-line scenario.
    #[arg(long, conflicts_with = "resume")]
    pub scenario: Option<PathBuf>,
    /// Dispersion file (TOML, `[dispersions]`); default: the file
    /// `--print-dispersions` writes for the scenario.
    #[arg(long, conflicts_with = "resume")]
    pub dispersions: Option<PathBuf>,
    /// Print the complete default dispersion file for the scenario and exit.
    #[arg(long, conflicts_with = "resume")]
    pub print_dispersions: bool,
    /// Episodes to fly (numbered from 0).
    #[arg(long, default_value_t = 100, conflicts_with = "resume", allow_hyphen_values = true, value_parser = episodes)]
    pub episodes: u64,
    /// The campaign's seed: episode `i` depends on (seed, i) alone.
    #[arg(long, default_value_t = 1, conflicts_with = "resume", allow_hyphen_values = true, value_parser = seed)]
    pub seed: u64,
    /// Episodes flown at once; 0: one per core. The results are the same
    /// on any number.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = thread_count)]
    pub jobs: i64,
    /// The campaign's directory: its scenario, dispersions, manifest,
    /// table, summary and kept logs; default `campaign_SCENARIO`.
    #[arg(long, conflicts_with = "resume")]
    pub out_dir: Option<PathBuf>,
    /// The episode table (CSV); default `OUT_DIR/episodes.csv`.
    #[arg(long, conflicts_with = "resume")]
    pub csv: Option<PathBuf>,
    /// Also write the summary JSON to FILE, or to standard output with `-`
    /// (it is always written to `OUT_DIR/summary.json`).
    #[arg(long)]
    pub summary_json: Option<String>,
    /// Which flights' MCAP logs to keep in `OUT_DIR/logs`: the ten worst
    /// (flown again at the end), all, or none.
    #[arg(long, default_value = "worst", value_parser = ["worst", "all", "none"], conflicts_with = "resume")]
    pub keep_logs: String,
    /// Resume the interrupted campaign in this directory: its finished
    /// episodes are kept, the others flown.
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// No progress on standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// A number of episodes: 1 to 10^9.
fn episodes(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .ok()
        .filter(|n| (1..=1_000_000_000).contains(n))
        .ok_or_else(|| "allowed a whole number from 1 to 1000000000".to_string())
}

/// A whole number of at least 1 (an iteration or step count).
fn at_least_one(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .ok()
        .filter(|n| *n >= 1)
        .ok_or_else(|| "allowed a whole number >= 1".to_string())
}

/// A seed: a whole number from 0 to 2^64 - 1.
fn seed(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .map_err(|_| format!("allowed a whole number from 0 to {}", u64::MAX))
}

/// A thread count as written (its range, 0 to 256, is checked with the
/// other parameters, so that a negative count names the range too).
fn thread_count(s: &str) -> Result<i64, String> {
    s.trim()
        .parse::<i64>()
        .map_err(|_| "allowed a whole number from 0 (one per core) to 256".to_string())
}

/// A log size limit: a whole number of bytes from 1 to 2^64 - 1.
fn log_bytes(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .ok()
        .filter(|n| *n >= 1)
        .ok_or_else(|| format!("allowed a whole number of bytes from 1 to {}", u64::MAX))
}
