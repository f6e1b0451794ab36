//! `rdv certify`: the optimality certificate of a logged or solved trajectory.

use rdv_cli::args::CertifyArgs;
use rdv_cli::error::Error;
use std::process::ExitCode;

/// Runs `rdv certify`: exit 0 certified local optimum, 3 feasible but not
/// certified, 4 infeasible.
#[cfg(feature = "certify")]
pub fn run(a: CertifyArgs) -> Result<ExitCode, Error> {
    use rdv_cli::certify::{CertifyOptions, Verdict};
    use rdv_cli::files::Output;
    use rdv_cli::log::{logged_trajectory, read_mcap};
    use rdv_cli::offline::certify_trajectory;
    use rdv_cli::overrides::{check_kaggr, Caller, Overrides};
    use rdv_cli::polish::{polish, PolishOptions};
    use rdv_cli::scenario_file::ScenarioFile;
    use rdv_cli::solve::solve_scenario;
    use rdv_cli::text::{certificate_text, polish_text};
    use serde_json::json;

    if let Some(limit) = a.max_log_bytes {
        rdv_cli::files::set_log_limit(limit);
    }

    let json_out = a.json.as_deref().map(Output::parse);
    if let Some(o) = &json_out {
        o.check()?;
    }
    let inputs: Vec<(&str, &std::path::Path)> = a
        .file
        .iter()
        .map(|p| ("the log", p.as_path()))
        .chain(a.scenario.iter().map(|p| ("--scenario", p.as_path())))
        .collect();
    let outputs: Vec<(&str, &std::path::Path)> = json_out
        .iter()
        .filter_map(Output::path)
        .map(|p| ("--json", p))
        .collect();
    rdv_cli::files::check_distinct(&inputs, &outputs)?;
    let (problem, trajectory) = match &a.file {
        Some(path) => logged_trajectory(path, &read_mcap(path)?)?,
        None => {
            let caller = Caller::CommandLine;
            let k = check_kaggr(a.kaggr, caller)?;
            let (f, text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
            let overrides = Overrides {
                dt: a.dt,
                ..Overrides::default()
            };
            let sol = solve_scenario(&f, &text, k, &overrides, caller, &mut |_| {})?;
            let o = &sol.outcome;
            outln!(
                "solved          {} in {} iterations, cost {:.9}",
                o.status.name(),
                o.iterations,
                o.cost
            );
            (sol.problem, sol.trajectory())
        }
    };
    let mut out = serde_json::Map::new();
    let (trajectory, report) = if a.polish {
        let (t, report) = polish(&problem, &trajectory, &PolishOptions::default());
        out!("{}", polish_text(&report));
        out.insert("polish".into(), json!(report));
        (t, Some(report))
    } else {
        (trajectory, None)
    };
    let options = CertifyOptions::default();
    let (cert, relaxed) = certify_trajectory(&problem, &trajectory, report.as_ref(), &options);
    out!("{}", certificate_text(&cert));
    out.insert("certificate".into(), json!(cert));
    if let Some(r) = &relaxed {
        out!("{}", certificate_text(r));
        out.insert("certificate_relaxed".into(), json!(r));
    }
    if let Some(o) = &json_out {
        let pretty = serde_json::to_string_pretty(&serde_json::Value::Object(out))
            .map_err(|e| Error::Internal(e.to_string()))?;
        o.write(&pretty)?;
    }
    Ok(match cert.verdict {
        Verdict::CertifiedLocalOptimum => ExitCode::SUCCESS,
        Verdict::FeasibleNotCertified => ExitCode::from(3),
        Verdict::Infeasible => ExitCode::from(4),
    })
}

/// `rdv certify` in a build without the offline tools.
#[cfg(not(feature = "certify"))]
pub fn run(_a: CertifyArgs) -> Result<ExitCode, Error> {
    Err(crate::without_certify())
}
