//! `rdv companion`: the onboard loop over MAVLink (docs/companion.md).

use rdv_cli::args::CompanionArgs;
use rdv_cli::companion::mission::Mission;
use rdv_cli::companion::phase::Phase;
use rdv_cli::companion::run::{plan, receive, stream, Event, Link, Shared};
use rdv_cli::companion::LinkSettings;
use rdv_cli::error::Error;
use rdv_cli::log::companion::CompanionLog;
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::sim::SimOverrides;
use std::collections::BTreeMap;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::{mpsc, Arc};

/// Runs `rdv companion` until SIGINT/SIGTERM: exit 0 after a clean stop
/// (last `STATUSTEXT` sent, log written), 2 bad input, 1 a link or log
/// failure.
pub fn run(a: CompanionArgs) -> Result<ExitCode, Error> {
    let settings = LinkSettings {
        address: a.mavlink.clone(),
        uav_sysid: a.uav_sysid,
        ugv_sysid: a.ugv_sysid,
        rate: a.rate,
        telemetry_timeout: a.telemetry_timeout,
        ..LinkSettings::default()
    };
    settings.check()?;
    let (file, text) = ScenarioFile::load_or_default(a.scenario.as_deref())?;
    let overrides = SimOverrides {
        replan_steps: a.replan_steps,
        replan_period: a.replan_period,
        ..SimOverrides::default()
    };
    let mission = Mission::new(&file, &text, a.kaggr, &overrides)?;
    if let Some(p) = &a.log {
        rdv_cli::files::check_writable(p)?;
    }
    let link = connect(&settings.address)?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())
            .map_err(|e| Error::Internal(format!("signal handler: {e}")))?;
    }
    let (tx, rx) = mpsc::channel::<Event>();
    let shared = Arc::new(Shared::new(link, settings.clone(), tx, stop));
    let logger = std::thread::spawn(move || -> Result<Option<CompanionLog>, Error> {
        let mut log = CompanionLog::new()?;
        for e in rx {
            log.record(e)?;
        }
        Ok(Some(log))
    });
    let receiver = {
        let s = Arc::clone(&shared);
        std::thread::spawn(move || receive(&s))
    };
    let streamer = {
        let (s, m) = (Arc::clone(&shared), mission.clone());
        std::thread::spawn(move || stream(&s, &m))
    };
    errln!(
        "rdv: companion on {} (UAV {}, UGV {}); SIGINT or SIGTERM stops it",
        settings.address,
        settings.uav_sysid,
        settings.ugv_sysid
    );
    let planned = plan(&shared, &mission);
    shared.enter(Phase::Stopped);
    let _ = streamer.join();
    // the receiver may be blocked in a read: it ends with the process
    drop(receiver);
    let counters = shared.counters();
    errln!(
        "rdv: companion stopped; received {} accepted, {} parse errors, {} other system, {} unused, {} out of order, {} non-finite",
        counters.accepted, counters.parse_errors, counters.other_system, counters.unused, counters.out_of_order, counters.non_finite
    );
    shared.close_log();
    let log = logger
        .join()
        .map_err(|_| Error::Internal("the log thread panicked".into()))??;
    if let (Some(path), Some(log)) = (&a.log, log) {
        let mut md = BTreeMap::new();
        md.insert("mavlink".to_string(), settings.address.clone());
        md.insert("kaggr".to_string(), format!("{}", mission.k_aggr));
        md.insert("scenario".to_string(), file.name.clone());
        log.finish(path, &counters, &md, &mission.scenario_text)?;
    }
    planned?;
    Ok(ExitCode::SUCCESS)
}

/// The link, or an error naming the address and its forms.
fn connect(address: &str) -> Result<Link, Error> {
    use mavlink::MavConnection;
    let mut link = mavlink::connect::<mavlink::dialects::common::MavMessage>(address).map_err(|e| {
        Error::Usage(format!(
            "--mavlink {address}: {e} (forms: udpin:ADDR:PORT, udpout:HOST:PORT, tcpout:HOST:PORT, serial:DEVICE:BAUD)"
        ))
    })?;
    // autopilots still send MAVLink 1 on some links; rdv sends MAVLink 2
    link.set_allow_recv_any_version(true);
    Ok(link)
}
