//! The native part of the Python module `rdv` (`rdv._rdv`): thin bindings
//! over the library the CLI uses; the Python API is in `python/rdv`.
//!
//! Arrays reach Python as numpy arrays made from the same per-knot records
//! the log holds ([`StateRecord`], via [`Columns`]), for a solution and for
//! a log alike; the iteration records and the summary as dictionaries made
//! from their serde form.
#![allow(unsafe_code)] // pyo3's macros expand to FFI glue

mod vehicles;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use pyo3::IntoPyObjectExt;
use rdv_cli::certify::{Certificate, CertifyOptions};
use rdv_cli::error::Error;
use rdv_cli::files::{read_text, write_atomic};
use rdv_cli::log::sim::{
    flown_plans, replan_records, sim_mcap_bytes, SimStateRecord, SimWindRecord,
};
use rdv_cli::log::{logged_trajectory, mcap_bytes, read_mcap as read_log};
use rdv_cli::offline::certify_trajectory;
use rdv_cli::overrides::{check_threads, Caller, Overrides, Precheck};
use rdv_cli::polish::PolishOptions;
use rdv_cli::record::{Columns, StateRecord};
use rdv_cli::scenario_file::{builtin_text, ScenarioFile};
use rdv_cli::sim::config::{Level, ReplanKind, ShearKind};
use rdv_cli::sim::summary::SimSummary;
use rdv_cli::sim::{simulate as fly, SimOverrides, Simulation};
use rdv_cli::solve::{solve_scenario, Solution};
use rdv_cli::summary::{Summary, Timing};
use rdv_cli::text::{self, Detail};
use rdv_core::constraints::CONSTRAINTS;
use rdv_core::model::{input, state};
use rdv_core::pronto::IterationRecord;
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
        // a keyword argument, in Python's terms: `kaggr=2 is outside ...`
        Error::Input {
            field,
            value,
            allowed,
        } if is_keyword(&field) => ScenarioError::new_err(format!(
            "{field}={value} is outside the allowed range: {allowed}"
        )),
        other => ScenarioError::new_err(other.to_string()),
    }
}

/// Whether an error's field is a Python keyword argument (not a scenario key).
fn is_keyword(field: &str) -> bool {
    !field.is_empty() && field.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// `FileNotFoundError` (errno, message, path) for a path that does not exist.
fn existing(path: &std::path::Path) -> PyResult<()> {
    if path.exists() {
        Ok(())
    } else {
        Err(PyFileNotFoundError::new_err((
            2,
            "No such file or directory",
            path.display().to_string(),
        )))
    }
}

/// A JSON value as the Python object it reads as.
fn py_value<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    match v {
        Value::Null => Ok(py.None().into_bound(py)),
        Value::Bool(b) => b.into_bound_py_any(py),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_bound_py_any(py),
            (None, Some(i)) => i.into_bound_py_any(py),
            _ => n.as_f64().unwrap_or(f64::NAN).into_bound_py_any(py),
        },
        Value::String(s) => s.into_bound_py_any(py),
        Value::Array(a) => {
            let items = a
                .iter()
                .map(|e| py_value(py, e))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_bound_py_any(py)
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, e) in m {
                d.set_item(k, py_value(py, e)?)?;
            }
            d.into_bound_py_any(py)
        }
    }
}

/// A `len x cols` float64 array from row-major values.
fn matrix<'py>(
    py: Python<'py>,
    flat: Vec<f64>,
    len: usize,
    cols: usize,
) -> PyResult<Bound<'py, PyAny>> {
    PyArray1::from_vec(py, flat)
        .reshape([len, cols])?
        .into_bound_py_any(py)
}

/// The arrays, iterations and summary of a trajectory, as the Python
/// `rdv.Solution` takes them.
fn solution_data<'py>(
    py: Python<'py>,
    records: &[StateRecord],
    iterations: &[IterationRecord],
    summary: &Summary,
) -> PyResult<Bound<'py, PyDict>> {
    let c = Columns::of(records);
    let d = PyDict::new(py);
    d.set_item("t", PyArray1::from_vec(py, c.t))?;
    d.set_item("x", matrix(py, c.x, c.len, state::NAMES.len())?)?;
    d.set_item("u", matrix(py, c.u, c.len, input::NAMES.len())?)?;
    d.set_item("uav_position", matrix(py, c.uav_position, c.len, 3)?)?;
    d.set_item("ugv_position", matrix(py, c.ugv_position, c.len, 3)?)?;
    d.set_item("airspeed", PyArray1::from_vec(py, c.airspeed))?;
    d.set_item("load_factor", PyArray1::from_vec(py, c.load_factor))?;
    d.set_item("crab_angle", PyArray1::from_vec(py, c.crab_angle))?;
    let margins = PyDict::new(py);
    for (name, m) in c.margins {
        margins.set_item(name, PyArray1::from_vec(py, m))?;
    }
    d.set_item("margins", margins)?;
    let its = iterations
        .iter()
        .map(|r| py_value(py, &serde_json::to_value(r).unwrap_or(Value::Null)))
        .collect::<PyResult<Vec<_>>>()?;
    d.set_item("iterations", PyList::new(py, its)?)?;
    d.set_item("summary", py_value(py, &summary.to_value())?)?;
    Ok(d)
}

/// A solved scenario (opaque; the Python `rdv.Solution` wraps it).
#[pyclass(frozen)]
struct NativeSolution {
    inner: Solution,
}

#[pymethods]
impl NativeSolution {
    /// The arrays (numpy), the iteration records and the summary (dicts).
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sol = &self.inner;
        let summary = Summary::of(sol, Timing::Include);
        solution_data(py, &sol.records(), &sol.log, &summary)
    }
    /// The optimality certificate of the trajectory held (computed now), as a dict.
    fn certify<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let inner = &self.inner;
        let (cert, relaxed) = py.detach(|| {
            certify_trajectory(
                &inner.problem,
                &inner.trajectory(),
                inner.polish.as_ref(),
                &CertifyOptions::default(),
            )
        });
        py_value(py, &certificate_value(&cert, relaxed.as_ref()))
    }
    /// Writes the MCAP log (atomically).
    fn to_mcap(&self, py: Python<'_>, path: std::path::PathBuf) -> PyResult<()> {
        let bytes = py.detach(|| mcap_bytes(&self.inner)).map_err(to_py)?;
        write_atomic(&path, &bytes).map_err(to_py)
    }
}

/// Validates scenario TOML text; returns its parameters as a dict.
#[pyfunction]
fn parse_scenario<'py>(py: Python<'py>, text: &str, origin: &str) -> PyResult<Bound<'py, PyAny>> {
    let f = ScenarioFile::parse(text, origin).map_err(to_py)?;
    f.to_core().map_err(to_py)?;
    let v = serde_json::to_value(&f).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py_value(py, &v)
}

/// Reads a scenario file's text (errors as the CLI reports them).
#[pyfunction]
fn read_scenario_text(path: std::path::PathBuf) -> PyResult<String> {
    existing(&path)?;
    read_text(&path).map_err(to_py)
}

/// The TOML text of a built-in scenario (`straight`, `turn90`).
#[pyfunction]
fn builtin_scenario(name: &str) -> PyResult<&'static str> {
    builtin_text(name).map_err(to_py)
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
    let caller = Caller::Python;
    let threads = check_threads(threads, caller).map_err(to_py)?;
    let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
    let text = text.to_string();
    let overrides = Overrides {
        dt,
        max_iterations: max_iter,
        max_time,
        threads: Some(threads),
        ..Overrides::default()
    };
    let sol = py
        .detach(move || {
            let mut sol = solve_scenario(&file, &text, kaggr, &overrides, caller, &mut |_| {})?;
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

/// Reads an MCAP log written by rdv: the same dict as `NativeSolution.data`,
/// plus the attached scenario's text under `scenario_text`.
#[pyfunction]
fn read_mcap<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyDict>> {
    existing(&path)?;
    let log = py.detach(|| read_log(&path)).map_err(to_py)?;
    let d = solution_data(py, &log.states, &log.iterations, &log.summary)?;
    d.set_item("scenario_text", log.scenario_text)?;
    Ok(d)
}

/// The human summary of a solve from its summary JSON (as `rdv solve`
/// prints it).
#[pyfunction]
fn summary_text(json: &str) -> PyResult<String> {
    let s: Summary = serde_json::from_str(json)
        .map_err(|e| ScenarioError::new_err(format!("not an rdv summary: {e}")))?;
    Ok(text::summary_text(&s, Detail::Plain))
}

/// A certificate as JSON, with the relaxed one (if any) under `relaxed`.
fn certificate_value(cert: &Certificate, relaxed: Option<&Certificate>) -> Value {
    let mut v = json!(cert);
    if let (Some(m), Some(r)) = (v.as_object_mut(), relaxed) {
        m.insert("relaxed".to_string(), json!(r));
    }
    v
}

/// Certifies the trajectory of an MCAP log written by rdv: the certificate as a dict.
#[pyfunction]
fn certify_mcap<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyAny>> {
    existing(&path)?;
    let (cert, relaxed) = py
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
    py_value(py, &certificate_value(&cert, relaxed.as_ref()))
}

/// Columns of `records` (one numpy float64 array per field, in the
/// record's field order; null is NaN, booleans 0/1), so the arrays carry the
/// same names as the logged messages.
fn record_columns<'py, T: serde::Serialize>(
    py: Python<'py>,
    records: &[T],
) -> PyResult<Bound<'py, PyDict>> {
    let rows: Vec<serde_json::Map<String, Value>> = records
        .iter()
        .filter_map(|r| match serde_json::to_value(r) {
            Ok(Value::Object(m)) => Some(m),
            _ => None,
        })
        .collect();
    let d = PyDict::new(py);
    let Some(first) = rows.first() else {
        return Ok(d);
    };
    for key in first.keys() {
        let column: Vec<f64> = rows
            .iter()
            .map(|m| match m.get(key) {
                Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
                Some(Value::Bool(b)) => f64::from(u8::from(*b)),
                _ => f64::NAN,
            })
            .collect();
        d.set_item(key, PyArray1::from_vec(py, column))?;
    }
    Ok(d)
}

/// A simulated flight (opaque; the Python `rdv.Simulation` wraps it).
#[pyclass(frozen)]
struct NativeSimulation {
    inner: Simulation,
}

#[pymethods]
impl NativeSimulation {
    /// The flown signals (`state`, `wind`: dicts of numpy columns named as
    /// on `/sim/state`, `/sim/wind`), the replans (`/replan` records, with
    /// solve times), the plans flown (`t`, NED path) and the summary.
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let sim = &self.inner;
        let samples = &sim.flight.samples;
        let states: Vec<SimStateRecord> =
            samples.iter().map(|s| SimStateRecord::of(s, sim)).collect();
        let winds: Vec<SimWindRecord> = samples.iter().map(SimWindRecord::of).collect();
        let d = PyDict::new(py);
        d.set_item("state", record_columns(py, &states)?)?;
        d.set_item("wind", record_columns(py, &winds)?)?;
        let positions: Vec<f64> = samples.iter().flat_map(|s| s.uav.position).collect();
        d.set_item("uav_position", matrix(py, positions, samples.len(), 3)?)?;
        let ugv: Vec<f64> = samples
            .iter()
            .flat_map(|s| [s.ugv.0[0], s.ugv.0[1], 0.0])
            .collect();
        d.set_item("ugv_position", matrix(py, ugv, samples.len(), 3)?)?;
        let replans = replan_records(sim, Timing::Include)
            .iter()
            .map(|r| py_value(py, &serde_json::to_value(r).unwrap_or(Value::Null)))
            .collect::<PyResult<Vec<_>>>()?;
        d.set_item("replans", PyList::new(py, replans)?)?;
        let plans = PyList::empty(py);
        for (t, path) in flown_plans(sim) {
            let flat: Vec<f64> = path.iter().flatten().copied().collect();
            let plan = PyDict::new(py);
            plan.set_item("t", t)?;
            plan.set_item("path", matrix(py, flat, path.len(), 3)?)?;
            plans.append(plan)?;
        }
        d.set_item("plans", plans)?;
        let summary = SimSummary::of(sim, Timing::Include);
        d.set_item("summary", py_value(py, &summary.to_value())?)?;
        Ok(d)
    }
    /// Writes the MCAP log (atomically), as `rdv simulate --out` does;
    /// `timing` logs the replans' solve times (`--log-timing`).
    #[pyo3(signature = (path, timing=false))]
    fn to_mcap(&self, py: Python<'_>, path: std::path::PathBuf, timing: bool) -> PyResult<()> {
        let timing = if timing {
            Timing::Include
        } else {
            Timing::Exclude
        };
        let bytes = py
            .detach(|| sim_mcap_bytes(&self.inner, timing))
            .map_err(to_py)?;
        write_atomic(&path, &bytes).map_err(to_py)
    }
}

/// `value` of parameter `name` read by `parse`, or the error listing `allowed`.
fn named<T>(
    name: &str,
    value: Option<&str>,
    parse: fn(&str) -> Option<T>,
    allowed: &str,
) -> PyResult<Option<T>> {
    match value {
        None => Ok(None),
        Some(v) => parse(v).map(Some).ok_or_else(|| {
            ScenarioError::new_err(format!("{name} = {v:?} is invalid: allowed {allowed}"))
        }),
    }
}

/// Simulates scenario text at `kaggr` with the GIL released.
#[pyfunction]
#[pyo3(signature = (text, kaggr, turbulence=None, w20=None, shear=None, seed=None, replan=None, replan_steps=None, replan_period=None, replan_deadline=None, threads=1))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    text: &str,
    kaggr: f64,
    turbulence: Option<&str>,
    w20: Option<f64>,
    shear: Option<&str>,
    seed: Option<u64>,
    replan: Option<&str>,
    replan_steps: Option<usize>,
    replan_period: Option<f64>,
    replan_deadline: Option<f64>,
    threads: i64,
) -> PyResult<NativeSimulation> {
    let caller = Caller::Python;
    let overrides = SimOverrides {
        turbulence: named(
            "turbulence",
            turbulence,
            Level::from_name,
            "none, light, moderate, severe",
        )?,
        w20,
        shear: named("shear", shear, ShearKind::from_name, "log, none")?,
        seed,
        replan: named(
            "replan",
            replan,
            ReplanKind::from_name,
            "real_time, full, off",
        )?,
        replan_steps,
        replan_period,
        replan_deadline,
        threads: Some(check_threads(threads, caller).map_err(to_py)?),
        precheck: Precheck::Enforce,
    };
    let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
    let text = text.to_string();
    let inner = py
        .detach(move || fly(&file, &text, kaggr, &overrides, caller))
        .map_err(to_py)?;
    Ok(NativeSimulation { inner })
}

/// The campaign of `seed` over scenario text `text` with dispersion
/// text `dispersions` (`None`: the scenario's default dispersions): the
/// episode table of `episodes` (CSV with its header, the CLI's `--csv`
/// rows), flown on `jobs` threads (0: one per core) with the GIL released.
#[pyfunction]
#[pyo3(signature = (text, dispersions, seed, episodes, jobs=0))]
fn campaign_csv(
    py: Python<'_>,
    text: &str,
    dispersions: Option<&str>,
    seed: u64,
    episodes: Vec<u64>,
    jobs: i64,
) -> PyResult<String> {
    let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
    let dispersions_text = match dispersions {
        Some(d) => d.to_string(),
        None => rdv_cli::campaign::dispersions::default_text(&file),
    };
    let parsed =
        rdv_cli::campaign::dispersions::Dispersions::parse(&dispersions_text, "dispersions")
            .map_err(to_py)?;
    let jobs = rdv_cli::campaign::jobs(
        rdv_cli::overrides::check_jobs(jobs, Caller::Python).map_err(to_py)?,
    );
    let campaign = rdv_cli::campaign::Campaign {
        scenario: file,
        dispersions: parsed,
        seed,
        episodes: episodes.iter().max().map_or(0, |m| m + 1),
    };
    py.detach(move || {
        let rows = campaign.rows(&episodes, jobs)?;
        rdv_cli::campaign::table::to_csv(&rows)
    })
    .map_err(to_py)
}

/// The 95 % Wilson score interval `(lo, hi)` of `k` successes in `n` trials.
#[pyfunction]
fn wilson(k: usize, n: usize) -> (f64, f64) {
    rdv_cli::campaign::summary::wilson(k, n, rdv_cli::campaign::summary::Z95)
}

/// The complete default dispersion file for scenario text `text`.
#[pyfunction]
fn default_dispersions(text: &str) -> PyResult<String> {
    let file = ScenarioFile::parse(text, "scenario").map_err(to_py)?;
    Ok(rdv_cli::campaign::dispersions::default_text(&file))
}

/// The native module.
#[pymodule]
fn _rdv(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("STATE_NAMES", state::NAMES.to_vec())?;
    m.add("INPUT_NAMES", input::NAMES.to_vec())?;
    m.add("CONSTRAINT_NAMES", CONSTRAINTS.map(|c| c.name).to_vec())?;
    m.add_class::<NativeSolution>()?;
    m.add_class::<NativeSimulation>()?;
    m.add_class::<vehicles::NativeVehicles>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(campaign_csv, m)?)?;
    m.add_function(wrap_pyfunction!(default_dispersions, m)?)?;
    m.add_function(wrap_pyfunction!(wilson, m)?)?;
    m.add_function(wrap_pyfunction!(parse_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(read_scenario_text, m)?)?;
    m.add_function(wrap_pyfunction!(solve, m)?)?;
    m.add_function(wrap_pyfunction!(read_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(certify_mcap, m)?)?;
    m.add_function(wrap_pyfunction!(summary_text, m)?)?;
    Ok(())
}
