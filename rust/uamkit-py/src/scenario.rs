//! `Scenario`, its reference (`RefPoint`, `reference`) and the arm geometry.

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use uamkit_core::control::ControllerConfig;
use uamkit_core::scenario::Scenario;

use crate::convert::{finite, floats, real};
use crate::errors::to_py;
use crate::refpoint::PyRefPoint;

/// A validated simulation scenario (see `uamkit.load_scenario`).
#[pyclass(module = "uamkit._core", name = "Scenario", frozen, from_py_object)]
#[derive(Clone)]
pub(crate) struct PyScenario {
    pub(crate) inner: Scenario,
}

/// Names of the shipped scenarios.
#[pyfunction]
pub(crate) fn builtin_scenarios() -> Vec<&'static str> {
    Scenario::builtin_names()
}

/// The JSON Schema (draft 2020-12) of a scenario, as pretty-printed JSON text: generated
/// from the Rust configuration types (`schemars`), the doc comments as descriptions (with
/// their units), the serde defaults as `default`. Describes the TOML file and
/// `Scenario.to_dict()` alike.
#[pyfunction]
pub(crate) fn scenario_schema() -> String {
    let schema = schemars::schema_for!(Scenario);
    format!("{:#}", schema.as_value())
}

/// Known controller type names.
#[pyfunction]
pub(crate) fn controller_names() -> Vec<&'static str> {
    ControllerConfig::NAMES.to_vec()
}

/// The scenario's reference at time `t` (s).
#[pyfunction]
pub(crate) fn reference(scenario: &PyScenario, t: &Bound<'_, PyAny>) -> PyResult<PyRefPoint> {
    let t = finite("t", real("t", t)?, "time in s")?;
    let tr = scenario.inner.trajectory.build().map_err(to_py)?;
    Ok(PyRefPoint { inner: tr.eval(t) })
}

/// Body-frame positions (m) of the arm's mount point and frame origins at time `t` (s):
/// the joints at their trajectory's value at `t`, or at `theta` (rad, one per joint) if
/// given — the logged angles of a torque-actuated arm (SPEC §11).
#[pyfunction]
#[pyo3(signature = (scenario, t, theta=None))]
pub(crate) fn arm_points<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    t: &Bound<'py, PyAny>,
    theta: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let t = finite("t", real("t", t)?, "time in s")?;
    let arm = uamkit_core::arm::ArmModel::new(&scenario.inner.arm).map_err(to_py)?;
    let k = match theta {
        None => arm.kinematics(t),
        Some(theta) => {
            let angles = floats("theta", theta)?;
            let n = scenario.inner.arm.joint_count();
            if angles.len() != n {
                return Err(PyValueError::new_err(format!(
                    "theta must have one angle per joint ({n}), got {}",
                    angles.len()
                )));
            }
            let mut js = uamkit_core::arm::JointState {
                n,
                ..Default::default()
            };
            for (j, a) in angles.iter().enumerate() {
                js.q[j] = finite(&format!("theta[{j}]"), *a, "an angle in rad")?;
            }
            arm.kinematics_at(&js)
        }
    };
    let mut flat = arm.mount_point().as_slice().to_vec();
    for o in &k.origins[..k.frames] {
        flat.extend_from_slice(o.as_slice());
    }
    let n = flat.len() / 3;
    Ok(flat.into_pyarray(py).reshape([n, 3])?.into_any())
}
