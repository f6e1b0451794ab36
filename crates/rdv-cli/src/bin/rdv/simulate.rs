//! `rdv simulate`: fly the plan with the onboard loop in disturbances.

use crate::outputs::RunOutputs;
use rdv_cli::args::SimulateArgs;
use rdv_cli::campaign::dispersions::Dispersions;
use rdv_cli::campaign::episode::prepare;
use rdv_cli::error::Error;
use rdv_cli::files::Output;
use rdv_cli::log::sim::write_sim_mcap;
use rdv_cli::overrides::{check_kaggr, check_threads, Caller, Precheck};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::sim::config::{Level, ReplanKind, ShearKind};
use rdv_cli::sim::summary::SimSummary;
use rdv_cli::sim::{simulate, SimOverrides};
use rdv_cli::summary::Timing;
use rdv_cli::text::simulation_text;
use std::process::ExitCode;

/// Runs `rdv simulate`: exit 0 landed or aborted (safe), 3 missed.
pub fn run(a: SimulateArgs) -> Result<ExitCode, Error> {
    let caller = Caller::CommandLine;
    let threads = check_threads(a.threads, caller)?;
    let (file, text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
    let episode = match &a.dispersions {
        Some(d) => Some(campaign_episode(&file, d, &a)?),
        None => None,
    };
    let k = match &episode {
        Some(e) => e.k_aggr,
        None => check_kaggr(a.kaggr, caller)?,
    };
    let default_name = match &episode {
        Some(e) => format!(
            "{}_episode{}_sim.mcap",
            rdv_cli::scenario_file::file_name_part(&file.name),
            e.number
        ),
        None => format!(
            "{}_k{}_sim.mcap",
            rdv_cli::scenario_file::file_name_part(&file.name),
            rdv_cli::solve::format_k(k)
        ),
    };
    let outputs = RunOutputs::check(
        a.out,
        default_name,
        a.scenario.as_deref(),
        &text,
        a.summary_json.as_deref(),
    )?;
    let (out, summary_out) = (outputs.log, outputs.summary);
    let mut overrides = SimOverrides {
        turbulence: a.turbulence.as_deref().and_then(Level::from_name),
        w20: a.w20,
        shear: a.shear.as_deref().and_then(ShearKind::from_name),
        seed: a.seed,
        replan: if a.no_replan {
            Some(ReplanKind::Off)
        } else if a.full_replan {
            Some(ReplanKind::Full)
        } else {
            None
        },
        replan_steps: a.replan_steps,
        replan_period: a.replan_period,
        replan_deadline: a.replan_deadline,
        threads: Some(threads),
        // the loop's plans (with its final speed margin) that no
        // trajectory can solve are explained, not flown
        precheck: Precheck::Enforce,
    };
    let (file, text) = match episode {
        Some(e) => {
            // a replay flies as the campaign flew it
            overrides.w20 = e.overrides.w20;
            overrides.seed = e.overrides.seed;
            overrides.precheck = e.overrides.precheck;
            let text = e.file.to_toml();
            (e.file, text)
        }
        None => (file, text),
    };
    let sim = simulate(&file, &text, k, &overrides, caller)?;
    let timing = if a.log_timing {
        Timing::Include
    } else {
        Timing::Exclude
    };
    write_sim_mcap(&sim, &out, timing)?;
    let summary = SimSummary::of(&sim, Timing::Include);
    if let Some(o) = &summary_out {
        let pretty = serde_json::to_string_pretty(&summary.to_value())
            .map_err(|e| Error::Internal(e.to_string()))?;
        o.write(&pretty)?;
    }
    let report = format!(
        "{}log             {}\n",
        simulation_text(&sim),
        out.display()
    );
    if summary_out.as_ref().is_some_and(Output::is_stdout) {
        err!("{report}");
    } else {
        out!("{report}");
    }
    Ok(crate::finished(summary.outcome != "missed"))
}

/// A campaign's episode, as `--dispersions`, `--campaign-seed` and
/// `--episode` name it.
struct Episode {
    number: u64,
    file: ScenarioFile,
    k_aggr: f64,
    overrides: SimOverrides,
}

/// The scenario episode `--episode` of the campaign flew.
fn campaign_episode(
    base: &ScenarioFile,
    path: &std::path::Path,
    a: &SimulateArgs,
) -> Result<Episode, Error> {
    let text = rdv_cli::files::read_text(path)?;
    let d = Dispersions::parse(&text, &path.display().to_string())?;
    let number = a.episode.unwrap_or(0);
    let draw = d.draw(a.campaign_seed.unwrap_or(0), number);
    let (file, k_aggr, overrides, _) = prepare(base, &d, &draw);
    Ok(Episode {
        number,
        file,
        k_aggr,
        overrides,
    })
}
