//! `replay`: recorded plant inputs through the scenario's plant, open loop (the core's
//! `sim::replay`).

use numpy::{IntoPyArray, PyArray2, PyArrayMethods};
use pyo3::prelude::*;

use uamkit_core::integrate::DormandPrince;
use uamkit_core::plant::StateBounds;
use uamkit_core::sim::replay::{history, replay as run_replay, Integration};

use crate::convert::floats;
use crate::errors::to_py;
use crate::scenario::PyScenario;

/// Replays the plant inputs `u` (flat `[f, τx, τy, τz]` per time, N and N·m after the
/// actuators, each held from its time `t[k]` (s) to the next, the last to `t_end`)
/// through the plant of `scenario` with its disturbances, from its initial state. RK4
/// per interval, or with `rtol`/`atol` the adaptive Dormand–Prince 5(4) integrator.
/// Returns the states (`len(t) + 1`, 13) at every `t[k]` and at `t_end`, and the number
/// of right-hand-side evaluations (0 for RK4). The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (scenario, t, u, t_end, rtol = None, atol = None))]
pub(crate) fn replay<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    t: &Bound<'py, PyAny>,
    u: &Bound<'py, PyAny>,
    t_end: f64,
    rtol: Option<f64>,
    atol: Option<f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, usize)> {
    let t = floats("t", t)?;
    let u = floats("u", u)?;
    let inputs = history(&t, &u).map_err(to_py)?;
    let how = match (rtol, atol) {
        (None, None) => Integration::Rk4,
        (rtol, atol) => {
            let d = DormandPrince::default();
            Integration::Adaptive(DormandPrince {
                rtol: rtol.unwrap_or(d.rtol),
                atol: atol.unwrap_or(d.atol),
                ..d
            })
        }
    };
    let sc = &scenario.inner;
    let out = py.detach(|| {
        let v = sc.validated()?;
        run_replay(&v, &inputs, t_end, how, StateBounds::default())
    });
    let (states, stats) = out.map_err(to_py)?;
    let rows: Vec<f64> = states
        .iter()
        .flat_map(|s| s.to_vector().as_slice().to_vec())
        .collect();
    let n = states.len();
    let arr = rows.into_pyarray(py).reshape([n, 13])?;
    Ok((arr, stats.evaluations))
}
