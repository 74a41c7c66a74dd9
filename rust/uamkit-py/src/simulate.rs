//! `simulate`, `run_batch` and the conversion of logs and summaries to dicts.

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyInt, PyList};

use uamkit_core::metrics::Summary;
use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{self, Cancel, Log, SimOptions};

use uamkit_core::control::Controller;
use uamkit_core::uamkit_control::arm::ArmController;

use crate::arm_controllers::PyArmController;
use crate::controllers::{python_failure, PyController};
use crate::errors::{controller_error, to_py, to_py_prefixed};
use crate::interrupt::{interruptible, is_control_flow, on_calling_thread, Signals};
use crate::interrupt::{take, ErrorSlot};
use crate::native::PyNativeController;
use crate::parts::{AnyLoads, AnyReference, PyPart};
use crate::scenario::PyScenario;

pub(crate) fn log_to_dict<'py>(py: Python<'py>, log: Log) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = log.len();
    let summary = Summary::of(&log);
    // Names and widths come from the core's column table (`uamkit_core::sim::COLUMNS`).
    for (name, width, data) in log.into_columns() {
        let rows = data.len() / width;
        let arr = data.into_pyarray(py);
        if width == 1 {
            d.set_item(name, arr)?;
        } else {
            d.set_item(name, arr.reshape([rows, width])?)?;
        }
    }
    // A prescribed arm logs no per-joint column: each is there with no component
    // (`rows × 0`), so every log has every column of the table.
    for c in sim::COLUMNS.iter().filter(|c| c.per_joint) {
        if !d.contains(c.name)? {
            let empty = numpy::PyArray2::<f64>::zeros(py, [n, 0], false);
            d.set_item(c.name, empty)?;
        }
    }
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
    s.set_item("torque_variation", summary.torque_variation.to_vec())?;
    s.set_item("torque_diff_rms", summary.torque_diff_rms.to_vec())?;
    s.set_item("saturation_fraction", summary.saturation_fraction)?;
    s.set_item("saturation_longest", summary.saturation_longest)?;
    s.set_item("joint_rmse", summary.joint_rmse)?;
    s.set_item("joint_torque_peak", summary.joint_torque_peak)?;
    s.set_item(
        "joint_saturation_fraction",
        summary.joint_saturation_fraction,
    )?;
    Ok(s)
}

/// Runs a scenario. `controller`: None (the scenario's own), a `NativeController`
/// (its configuration runs natively), or any object with `outer`/`inner` methods.
/// `reference`: None (the scenario's trajectory) or a callable `t -> RefPoint`;
/// `disturbance`: None (the scenario's) or a callable `(t, state) -> (f_ext, tau_ext)`
/// (N in W, N·m in B), evaluated at the RK4 stage times; `arm_controller`: None (the
/// scenario's `arm.controller`) or an object with an `update` method
/// ([`crate::arm_controllers`]) for a torque-actuated arm. Returns a dict of numpy columns
/// plus `summary`.
#[pyfunction]
#[pyo3(signature = (scenario, controller = None, record_inputs = false, reference = None, disturbance = None, arm_controller = None))]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    controller: Option<&Bound<'py, PyAny>>,
    record_inputs: bool,
    reference: Option<&Bound<'py, PyAny>>,
    disturbance: Option<&Bound<'py, PyAny>>,
    arm_controller: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut sc = scenario.inner.clone();
    let opts = SimOptions {
        record_inputs,
        cancel: Cancel::new(),
        ..Default::default()
    }
    .for_scenario(&sc);
    let signals = Signals::new(opts.cancel.clone());
    let mut pc: Option<PyController> = None;
    if let Some(obj) = controller {
        if let Ok(native) = obj.cast::<PyNativeController>() {
            sc.controller = native.borrow().config.clone();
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
            pc = Some(PyController::new(obj, signals.clone())?);
        }
    }
    let mut arm_pc = match arm_controller {
        None => None,
        Some(_) if sc.arm.actuation.is_prescribed() => {
            return Err(PyValueError::new_err(
                "arm_controller drives a torque-actuated arm; this scenario has \
                 arm.actuation = \"prescribed\" (set arm.actuation = \"torque\" or pass \
                 arm_controller=None)",
            ))
        }
        Some(obj) => Some(PyArmController::new(obj, signals.clone())?),
    };
    for (name, f) in [("reference", reference), ("disturbance", disturbance)] {
        if let Some(f) = f {
            if !f.is_callable() {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "{name} must be callable, got {}",
                    f.get_type().name()?
                )));
            }
        }
    }
    // Validated once for the run: the parts, the controller and the loop trust it.
    let v = sc.validated().map_err(to_py)?;
    let sim::Parts {
        plant,
        actuators,
        initial,
        reference: trajectory,
        loads: dist,
        nominal,
        sensors,
    } = sim::Parts::from_validated(&v).map_err(to_py)?;
    let slot = ErrorSlot::default();
    let parts = sim::Parts {
        plant,
        actuators,
        initial,
        reference: match reference {
            None => AnyReference::Builtin(trajectory),
            Some(f) => AnyReference::Python(PyPart::new(f, &slot, &signals)),
        },
        loads: match disturbance {
            None => AnyLoads::Builtin(dist),
            Some(f) => AnyLoads::Python(PyPart::new(f, &slot, &signals)),
        },
        nominal,
        sensors,
    };
    let calls_python =
        pc.is_some() || arm_pc.is_some() || reference.is_some() || disturbance.is_some();
    let mut own;
    let ctrl: &mut dyn Controller = match pc.as_mut() {
        Some(c) => c,
        None => {
            own = v.controller(&nominal);
            own.as_mut()
        }
    };
    let mut log = Log::default();
    let cancel = opts.cancel.clone();
    let arm = arm_pc.as_mut().map(|a| a as &mut dyn ArmController);
    let run = || parts.run_validated(ctrl, arm, &v, &opts, &mut log);
    // Python callbacks run on this thread, where signal handlers can act while they block
    // (see `crate::interrupt`); native work runs beside a polling thread.
    let r = if calls_python {
        on_calling_thread(py, &signals, run)?
    } else {
        interruptible(py, &cancel, run)?
    };
    // A reference or disturbance callable that raised: its exception, as itself, before
    // anything else (it came first: a controller failing afterwards saw the NaN it left).
    if let Some(c) = take(&slot) {
        return Err(c);
    }
    // The arm controller's `reset()` may have failed with no update after it.
    let r = match (r, arm_pc.as_ref()) {
        (Ok(()), Some(a)) if a.error.is_some() => Err(uamkit_core::Error::Controller {
            t: 0.0,
            message: String::new(),
        }),
        (r, _) => r,
    };
    // The last row's `estimates()` may have failed after the last update.
    let r = match (r, pc.as_mut()) {
        (Ok(()), Some(c)) => match c.take_error() {
            Some(e) => {
                c.error = Some(e);
                Err(uamkit_core::Error::Controller {
                    t: sc.duration,
                    message: String::new(),
                })
            }
            None => Ok(()),
        },
        (r, _) => r,
    };
    match r {
        Ok(()) => log_to_dict(py, log),
        Err(e) => {
            // A failed Python part (controller, reference, disturbance): its exception
            // (kept by the binding) is raised as the cause, with its message; a
            // KeyboardInterrupt or SystemExit raised inside it propagates as itself.
            let cause = pc
                .as_mut()
                .and_then(|c| c.take_error())
                .or_else(|| arm_pc.as_mut().and_then(|a| a.error.take()));
            if let Some(c) = &cause {
                if is_control_flow(py, c) {
                    return Err(c.clone_ref(py));
                }
            }
            let e = match &cause {
                Some(c) => python_failure(e, c),
                None => e,
            };
            let diverged = matches!(e, uamkit_core::Error::Divergence { .. });
            let err = to_py(e);
            if let Some(cause) = cause {
                err.set_cause(py, Some(cause));
            }
            if diverged {
                // The log up to the divergence (uamkit.simulate wraps it in a Result).
                err.value(py).setattr("result", log_to_dict(py, log)?)?;
            }
            Err(err)
        }
    }
}

/// Most worker threads a batch may ask for (far above any machine's cores; a larger
/// number only spends memory and time creating threads).
pub(crate) const MAX_WORKERS: u64 = 1024;

/// Most scenarios one `run_batch` call takes (the callers that run more, sweeps and
/// campaigns, give them in chunks); checked before any scenario is read.
pub(crate) const MAX_BATCH: usize = 100_000;

/// The `workers` argument: `None` (all cores) or an integer from 1 to [`MAX_WORKERS`];
/// anything else is one error naming the field, the value and the range.
fn workers_of(workers: Option<&Bound<'_, PyAny>>) -> PyResult<Option<usize>> {
    let Some(w) = workers.filter(|w| !w.is_none()) else {
        return Ok(None);
    };
    let range = format!("an integer from 1 to {MAX_WORKERS} (or None for all cores)");
    if !w.is_instance_of::<PyInt>() || w.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "workers must be {range}, got {}",
            w.repr()?
        )));
    }
    match w.extract::<u64>() {
        Ok(n) if (1..=MAX_WORKERS).contains(&n) => Ok(Some(n as usize)),
        _ => Err(PyValueError::new_err(format!(
            "workers must be {range}, got {}",
            w.repr()?
        ))),
    }
}

/// Runs scenarios in parallel in Rust (rayon, GIL released); `workers` threads
/// (default: all cores; at most [`MAX_WORKERS`]). Returns a list of dicts as `simulate`
/// does; raises the first error (naming the scenario index), or with `return_errors`
/// puts the exception object in that item's place. With `summary_only` each dict holds
/// only `summary` and `rows`. `indices`: the number each scenario's error is named by
/// (default: its position), for callers that run a part of their items here. At most
/// [`MAX_BATCH`] scenarios per call.
#[pyfunction]
#[pyo3(signature = (scenarios, workers = None, return_errors = false, summary_only = false, indices = None))]
pub(crate) fn run_batch<'py>(
    py: Python<'py>,
    scenarios: &Bound<'py, PyAny>,
    workers: Option<&Bound<'py, PyAny>>,
    return_errors: bool,
    summary_only: bool,
    indices: Option<Vec<usize>>,
) -> PyResult<Bound<'py, PyList>> {
    let workers = workers_of(workers)?;
    let n = scenarios.len().map_err(|_| {
        PyTypeError::new_err(format!(
            "scenarios must be a list of Scenario objects, got {}",
            scenarios
                .get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    if n > MAX_BATCH {
        return Err(PyValueError::new_err(format!(
            "scenarios must hold at most {MAX_BATCH} scenarios per call (run more in chunks), got {n}"
        )));
    }
    let scenarios: Vec<PyScenario> = scenarios.extract()?;
    if let Some(ix) = &indices {
        if ix.len() != scenarios.len() {
            return Err(PyValueError::new_err(format!(
                "indices must have one entry per scenario ({}), got {}",
                scenarios.len(),
                ix.len()
            )));
        }
    }
    let scs: Vec<Scenario> = scenarios.into_iter().map(|s| s.inner).collect();
    let cancel = Cancel::new();
    let results = interruptible(
        py,
        &cancel,
        || -> Result<Vec<uamkit_core::Result<Log>>, String> {
            let mut b = rayon::ThreadPoolBuilder::new();
            if let Some(w) = workers {
                b = b.num_threads(w);
            }
            let pool = b.build().map_err(|e| e.to_string())?;
            Ok(pool.install(|| sim::run_batch_cancellable(&scs, &cancel)))
        },
    )?;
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
                let n = indices.as_ref().map_or(i, |ix| ix[i]);
                let err = to_py_prefixed(e, &format!("scenario #{n}: "));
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

/// The logged columns, from the core's one table (`uamkit_core::sim::COLUMNS`), in log
/// order: dicts of `name`, `width`, `unit` (SI), `frame` (`W`, `B`, `B→W` or `-`), `doc`
/// and `components`, the names of the components in files and tables: `[name]` for a
/// scalar, `x_x, x_y, x_z` for a vector, `q_w, q_x, q_y, q_z` for the scalar-first
/// quaternion, `euler_phi, euler_theta, euler_psi` for ZYX Euler angles; and `per_joint`:
/// a column of the torque-actuated arm (SPEC §11) with one component per joint (`width`
/// 0, `components` those of every possible joint, `theta_1` … `theta_8`; a log of `n`
/// joints has the first `n`, a prescribed arm none).
#[pyfunction]
pub(crate) fn columns(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for c in sim::COLUMNS {
        let d = PyDict::new(py);
        d.set_item("name", c.name)?;
        d.set_item("width", c.width)?;
        d.set_item("unit", c.unit)?;
        d.set_item("frame", c.frame)?;
        d.set_item("doc", c.doc)?;
        d.set_item("components", c.component_names())?;
        d.set_item("per_joint", c.per_joint)?;
        out.append(d)?;
    }
    Ok(out)
}
