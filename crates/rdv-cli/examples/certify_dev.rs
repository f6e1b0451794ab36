//! Developer tool: certify and polish one scenario, compact output.
use rdv_cli::certify::{certify, CertifyOptions};
use rdv_cli::nlp::Trajectory;
use rdv_cli::overrides::{Caller, Overrides};
use rdv_cli::polish::{polish, PolishOptions};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::solve::solve_scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("straight");
    let k: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let (file, _) = ScenarioFile::builtin(name)?;
    let sol = solve_scenario(
        &file,
        "",
        k,
        &Overrides::default(),
        Caller::CommandLine,
        &mut |_| {},
    )?;
    let t = Trajectory::from_arrays(&sol.x, &sol.u);
    let opts = CertifyOptions::default();
    let c = certify(&sol.problem, &t, &opts);
    let st = |c: &rdv_cli::certify::Certificate| {
        c.stationarity
            .as_ref()
            .map(|s| {
                format!(
                    "stat {:.2e} active {}/{}",
                    s.relative, s.strongly_active, s.active
                )
            })
            .unwrap_or_default()
    };
    println!(
        "{name} k {k}: pronto cost {:.9} its {} | certify {:?} {} so {:?} {:.2}s | {:?}",
        sol.outcome.cost,
        sol.outcome.iterations,
        c.verdict,
        st(&c),
        c.second_order.as_ref().map(|s| (s.passed, s.delta)),
        c.time_s,
        c.reasons
    );
    let (pt, rep) = polish(&sol.problem, &t, &PolishOptions::default());
    if std::env::var("ITS").is_ok() {
        for it in &rep.iterations {
            println!("      {it:?}");
        }
    }
    let c = certify(&sol.problem, &pt, &opts);
    println!(
        "   polish {:?} its {} cost {:.9} change {:.3e} T_r {:?} -> {:?} {:.2}s | certify {:?} {} so {:?} {:.2}s | {:?}",
        rep.status,
        rep.iterations.len(),
        rep.cost_after,
        rep.cost_change,
        rep.rendezvous_before_s,
        rep.rendezvous_after_s,
        rep.time_s,
        c.verdict,
        st(&c),
        c.second_order.as_ref().map(|s| (s.passed, s.delta)),
        c.time_s,
        c.reasons
    );
    Ok(())
}
