//! The native part of the Python module `rdv` (`rdv._rdv`): thin bindings
//! over the library the CLI uses; the Python API is in `python/rdv`.
#![allow(unsafe_code)] // pyo3's macros expand to FFI glue

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rdv_cli::certify::{Certificate, CertifyOptions};
use rdv_cli::error::Error;
use rdv_cli::log::{mcap_bytes, num, read_mcap as read_log, write_atomic};
use rdv_cli::polish::PolishOptions;
use rdv_cli::run::{
    certify_trajectory, check_threads, logged_trajectory, solve_scenario, Overrides, Solution,
};
use rdv_cli::scenario_file::ScenarioFile;
use rdv_cli::summary::summary_json;
use rdv_core::constraints::CONSTRAINTS;
use serde_json::{json, Value};

pyo3::create_exception!(
    _rdv,
    ScenarioError,
    PyValueError,
    "Bad input: the message names the key, the value and the allowed range (the CLI's message)."
);

fn to_py(e: Error) -> PyErr {
    match e {
        Error::Internal(m) => PyRuntimeError::new_err(m),
        other => ScenarioError::new_err(other.to_string()),
    }
}

/// A solved scenario (opaque; the Python `rdv.Solution` wraps it).
#[pyclass(frozen)]
struct NativeSolution {
    inner: Solution,
}

fn solution_data(sol: &Solution) -> Value {
    let n = sol.t.len();
    let signals: Vec<_> = (0..n).map(|k| sol.signals(k)).collect();
    let mut margins = serde_json::Map::new();
    for (j, c) in CONSTRAINTS.iter().enumerate() {
        let col: Vec<Value> = signals.iter().map(|s| num(s.margins[j])).collect();
        margins.insert(c.name.to_string(), Value::Array(col));
    }
    let iterations: Vec<Value> = sol
        .log
        .iter()
        .map(|r| {
            json!({"iteration": r.iteration, "phase": r.phase, "stage": r.stage, "eps": r.eps, "delta": r.delta,
                   "cost": num(r.cost), "barrier": num(r.barrier), "decrement": num(r.decrement), "step": r.step,
                   "first_order": r.first_order, "worst_violation": num(r.worst_violation), "knots": r.knots})
        })
        .collect();
    json!({
        "t": sol.t,
        "x": sol.x.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "u": sol.u.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "uav_position": signals.iter().map(|s| s.uav_position.to_vec()).collect::<Vec<_>>(),
        "ugv_position": signals.iter().map(|s| s.ugv_position.to_vec()).collect::<Vec<_>>(),
        "airspeed": signals.iter().map(|s| num(s.airspeed)).collect::<Vec<_>>(),
        "load_factor": signals.iter().map(|s| num(s.load_factor)).collect::<Vec<_>>(),
        "crab_angle": signals.iter().map(|s| num(s.crab_angle)).collect::<Vec<_>>(),
        "margins": margins,
        "iterations": iterations,
        "summary": summary_json(sol, true),
    })
}

#[pymethods]
impl NativeSolution {
    /// All arrays and the summary, as JSON text.
    fn data_json(&self) -> String {
        solution_data(&self.inner).to_string()
    }
    /// The optimality certificate of the trajectory held (computed now), as JSON text.
    fn certify_json(&self, py: Python<'_>) -> String {
        let inner = &self.inner;
        let (cert, relaxed) = py.detach(|| {
            certify_trajectory(
                &inner.problem,
                &inner.trajectory(),
                inner.polish.as_ref(),
                &CertifyOptions::default(),
            )
        });
        certificate_json(&cert, relaxed.as_ref())
    }
    /// Writes the MCAP log (atomically).
    fn to_mcap(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        let bytes = py.detach(|| mcap_bytes(&self.inner)).map_err(to_py)?;
        write_atomic(&path, &bytes).map_err(to_py)
    }
}

/// Validates scenario TOML text; returns its parameters as JSON text.
#[pyfunction]
fn parse_scenario(text: &str, origin: &str) -> PyResult<String> {
    let f = ScenarioFile::parse(text, origin).map_err(to_py)?;
    f.to_core().map_err(to_py)?;
    serde_json::to_string(&f).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Reads a scenario file's text (errors as the CLI reports them).
#[pyfunction]
fn read_scenario_text(path: std::path::PathBuf) -> PyResult<String> {
    std::fs::read_to_string(&path).map_err(|e| {
        to_py(Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })
    })
}

/// The TOML text of a built-in scenario (`straight`, `turn90`).
#[pyfunction]
fn builtin_scenario(name: &str) -> PyResult<String> {
    match name {
        "straight" => Ok(rdv_cli::scenario_file::STRAIGHT_TOML.to_string()),
        "turn90" => Ok(rdv_cli::scenario_file::TURN90_TOML.to_string()),
        other => Err(ScenarioError::new_err(format!(
            "unknown scenario '{other}': allowed straight, turn90"
        ))),
    }
}

/// Serialises scenario parameters (JSON text, as `parse_scenario` returns) to TOML.
#[pyfunction]
fn scenario_to_toml(params_json: &str) -> PyResult<String> {
    let f: ScenarioFile =
        serde_json::from_str(params_json).map_err(|e| ScenarioError::new_err(e.to_string()))?;
    Ok(f.to_toml())
}

/// Solves scenario text at `kaggr`, with the GIL released.
#[pyfunction]
#[pyo3(signature = (text, kaggr, dt=None, max_iter=None, max_time=None, polish=false, certify=false, threads=0))]
#[allow(clippy::too_many_arguments)]
fn solve(
    py: Python<'_>,
    text: &str,
    kaggr: f64,
    dt: Option<f64>,
    max_iter: Option<usize>,
    max_time: Option<f64>,
    polish: bool,
    certify: bool,
    threads: i64,
) -> PyResult<NativeSolution> {
    let threads = check_threads(threads).map_err(to_py)?;
    if !(kaggr.is_finite() && (0.0..=1.0).contains(&kaggr)) {
        return Err(to_py(Error::input("--kaggr", kaggr, "0 <= k_aggr <= 1")));
    }
    if let Some(t) = max_time {
        if !(t.is_finite() && t > 0.0) {
            return Err(to_py(Error::input("--max-time", t, "a finite number > 0")));
        }
    }
    if max_iter == Some(0) {
        return Err(to_py(Error::input("--max-iter", 0.0, "at least 1")));
    }
    let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
    let text = text.to_string();
    let overrides = Overrides {
        dt,
        max_iterations: max_iter,
        max_time,
        threads: Some(threads),
    };
    let sol = py
        .detach(move || {
            let mut sol = solve_scenario(&file, &text, kaggr, &overrides, &mut |_| {})?;
            if polish {
                sol.polish(&PolishOptions::default());
            }
            if polish || certify {
                sol.certify(&CertifyOptions::default());
            }
            Ok::<_, Error>(sol)
        })
        .map_err(to_py)?;
    Ok(NativeSolution { inner: sol })
}

/// Reads an MCAP log written by rdv: the same JSON form as `data_json`.
#[pyfunction]
fn read_mcap(py: Python<'_>, path: std::path::PathBuf) -> PyResult<String> {
    let log = py.detach(|| read_log(&path)).map_err(to_py)?;
    let col = |k: &str| -> Vec<Value> {
        log.states
            .iter()
            .map(|s| s.get(k).cloned().unwrap_or(Value::Null))
            .collect()
    };
    let pos = |a: &str, b: &str, c: Option<&str>| -> Vec<Value> {
        log.states
            .iter()
            .map(|s| {
                let g = |k: &str| s.get(k).cloned().unwrap_or(Value::Null);
                json!([g(a), g(b), c.map(g).unwrap_or(json!(0.0))])
            })
            .collect()
    };
    let mut margins = serde_json::Map::new();
    for c in CONSTRAINTS.iter() {
        let v: Vec<Value> = log
            .states
            .iter()
            .map(|s| {
                s.get("margins")
                    .and_then(|m| m.get(c.name))
                    .cloned()
                    .unwrap_or(Value::Null)
            })
            .collect();
        margins.insert(c.name.to_string(), Value::Array(v));
    }
    let data = json!({
        "t": log.t,
        "x": log.x.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "u": log.u.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "uav_position": pos("uav_north", "uav_east", Some("uav_down")),
        "ugv_position": pos("ugv_north", "ugv_east", None),
        "airspeed": col("airspeed"),
        "load_factor": col("load_factor"),
        "crab_angle": col("crab_angle"),
        "margins": margins,
        "iterations": log.iterations,
        "summary": log.summary,
    });
    Ok(data.to_string())
}

/// A certificate as JSON text, with the relaxed one (if any) under `relaxed`.
fn certificate_json(cert: &Certificate, relaxed: Option<&Certificate>) -> String {
    let mut v = json!(cert);
    if let (Some(m), Some(r)) = (v.as_object_mut(), relaxed) {
        m.insert("relaxed".to_string(), json!(r));
    }
    v.to_string()
}

/// Certifies the trajectory of an MCAP log written by rdv: the certificate as JSON text.
#[pyfunction]
fn certify_mcap(py: Python<'_>, path: std::path::PathBuf) -> PyResult<String> {
    let cert = py
        .detach(|| {
            let log = read_log(&path)?;
            let (problem, t) = logged_trajectory(&path, &log)?;
            Ok::<_, Error>(certify_trajectory(
                &problem,
                &t,
                None,
                &CertifyOptions::default(),
            ))
        })
        .map_err(to_py)?;
    Ok(certificate_json(&cert.0, cert.1.as_ref()))
}

/// The native module.
#[pymodule]
fn _rdv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add_class::<NativeSolution>()?;
    m.add_function(wrap_pyfunction!(parse_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(read_scenario_text, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(certify_mcap, m)?)?;
    Ok(())
}
