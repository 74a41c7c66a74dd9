//! `simulate`, `run_batch` and the conversion of logs and summaries to dicts.

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use uamkit_core::metrics::Summary;
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Log, SimOptions};

use crate::controllers::{PyController, PyNativeController};
use crate::errors::{controller_error, to_py, to_py_prefixed};
use crate::scenario::PyScenario;

pub(crate) fn log_to_dict<'py>(py: Python<'py>, log: Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = log.len();
    let summary = Summary::of(&log);
    let Log {
        t,
        x,
        x_ref,
        v,
        v_ref,
        q,
        euler,
        euler_ref,
        omega,
        thrust,
        torque,
        f_ext,
        tau_ext,
        f_hat,
        delta_hat,
        cog,
        mass,
        inner_t,
        inner_input,
        inner_saturated,
    } = log;
    let put = |name: &str, data: Vec<f64>, width: usize| -> PyResult<()> {
        let rows = data.len() / width;
        let arr = data.into_pyarray(py);
        if width == 1 {
            d.set_item(name, arr)
        } else {
            d.set_item(name, arr.reshape([rows, width])?)
        }
    };
    put("t", t, 1)?;
    put("x", x, 3)?;
    put("x_ref", x_ref, 3)?;
    put("v", v, 3)?;
    put("v_ref", v_ref, 3)?;
    put("q", q, 4)?;
    put("euler", euler, 3)?;
    put("euler_ref", euler_ref, 3)?;
    put("omega", omega, 3)?;
    put("thrust", thrust, 1)?;
    put("torque", torque, 3)?;
    put("f_ext", f_ext, 3)?;
    put("tau_ext", tau_ext, 3)?;
    put("f_hat", f_hat, 3)?;
    put("delta_hat", delta_hat, 3)?;
    put("cog", cog, 3)?;
    put("mass", mass, 1)?;
    put("inner_t", inner_t, 1)?;
    put("inner_input", inner_input, 4)?;
    put("inner_saturated", inner_saturated, 1)?;
    d.set_item("summary", summary_dict(py, &summary)?)?;
    d.set_item("rows", n)?;
    Ok(d)
}

pub(crate) fn summary_dict<'py>(
    py: Python<'py>,
    summary: &Summary,
) -> PyResult<Bound<'py, PyDict>> {
    let s = PyDict::new(py);
    s.set_item("position_rmse", summary.position_rmse.to_vec())?;
    s.set_item("position_max", summary.position_max.to_vec())?;
    s.set_item("attitude_rmse", summary.attitude_rmse.to_vec())?;
    s.set_item("attitude_max", summary.attitude_max.to_vec())?;
    s.set_item("position_settling", summary.position_settling)?;
    s.set_item("thrust_rms", summary.thrust_rms)?;
    s.set_item("torque_rms", summary.torque_rms.to_vec())?;
    s.set_item("estimate_rmse", summary.estimate_rmse.to_vec())?;
    s.set_item("estimate_settling", summary.estimate_settling)?;
    Ok(s)
}

/// Runs a scenario. `controller`: None (the scenario's own), a `NativeController`
/// (its configuration runs natively), or any object with `outer`/`inner` methods.
/// Returns a dict of numpy columns plus `summary`.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, record_inputs = false))]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    controller: Option<&Bound<'py, PyAny>>,
    record_inputs: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = SimOptions {
        record_inputs,
        ..Default::default()
    };
    let mut sc = scenario.inner.clone();
    let log = match controller {
        None => py
            .detach(|| sim::simulate_opts(&sc, &opts))
            .map_err(to_py)?,
        Some(obj) => {
            if let Ok(native) = obj.cast::<PyNativeController>() {
                sc.controller = native.borrow().config.clone();
                py.detach(|| sim::simulate_opts(&sc, &opts))
                    .map_err(to_py)?
            } else {
                for m in ["outer", "inner"] {
                    if !obj.hasattr(m)? {
                        return Err(controller_error(
                            py,
                            format!(
                                "controller object {} has no `{m}` method (needs outer(t, state, ref, dt) and inner(t, state, dt))",
                                obj.repr()?
                            ),
                            None,
                        ));
                    }
                }
                let name = obj.get_type().name()?.to_string();
                let mut pc = PyController {
                    obj: obj.clone().unbind(),
                    name,
                    error: None,
                };
                let r = py.detach(|| sim::simulate_with(&sc, &mut pc, &opts));
                match r {
                    Ok(log) => log,
                    Err(e) => {
                        let err = to_py(e);
                        if let Some(cause) = pc.error.take() {
                            err.set_cause(py, Some(cause));
                        }
                        return Err(err);
                    }
                }
            }
        }
    };
    log_to_dict(py, log)
}

/// Runs scenarios in parallel in Rust (rayon, GIL released); `workers` threads
/// (default: all cores). Returns a list of dicts as `simulate` does; raises the first
/// error (naming the scenario index), or with `return_errors` puts the exception object
/// in that item's place. With `summary_only` each dict holds only `summary` and `rows`.
#[pyfunction]
#[pyo3(signature = (scenarios, workers = None, return_errors = false, summary_only = false))]
pub(crate) fn run_batch<'py>(
    py: Python<'py>,
    scenarios: Vec<PyScenario>,
    workers: Option<usize>,
    return_errors: bool,
    summary_only: bool,
) -> PyResult<Bound<'py, PyList>> {
    if workers == Some(0) {
        return Err(PyValueError::new_err(
            "workers must be >= 1 (or None for all cores)",
        ));
    }
    let scs: Vec<Scenario> = scenarios.into_iter().map(|s| s.inner).collect();
    let results = py.detach(|| -> Result<Vec<uamkit_core::Result<Log>>, String> {
        let mut b = rayon::ThreadPoolBuilder::new();
        if let Some(w) = workers {
            b = b.num_threads(w);
        }
        let pool = b.build().map_err(|e| e.to_string())?;
        Ok(pool.install(|| sim::run_batch(&scs)))
    });
    let results = results.map_err(PyException::new_err)?;
    let out = PyList::empty(py);
    for (i, r) in results.into_iter().enumerate() {
        match r {
            Ok(log) if summary_only => {
                let d = PyDict::new(py);
                d.set_item("summary", summary_dict(py, &Summary::of(&log))?)?;
                d.set_item("rows", log.len())?;
                out.append(d)?;
            }
            Ok(log) => out.append(log_to_dict(py, log)?)?,
            Err(e) => {
                let err = to_py_prefixed(e, &format!("scenario #{i}: "));
                if return_errors {
                    out.append(err.value(py))?;
                } else {
                    return Err(err);
                }
            }
        }
    }
    Ok(out)
}
