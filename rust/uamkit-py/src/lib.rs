//! Thin pyo3 bindings of `uamkit-core` (module `uamkit._core`).
//!
//! Everything here converts between Python and Rust and maps errors; the physics,
//! control and bookkeeping live in the core crate. Long runs release the GIL; log
//! columns are handed to numpy without copying (`PyArray::from_vec` takes the buffer).
//!
//! Layout: [`errors`] (core error → the `uamkit.errors` exceptions), [`convert`] (vectors,
//! states, inputs, TOML literals), [`scenario`] (`Scenario`, arm geometry) and
//! [`scenario_methods`] (its Python methods), [`refpoint`] (`RefPoint`), [`replay`] (open-loop input replay), [`plant`]
//! (`Plant`), [`sensors`] (`Sensors`), [`controllers`] (Python controllers),
//! [`arm_controllers`] (Python arm controllers), [`native`]
//! (`NativeController`), [`simulate`] (`simulate`, `run_batch`, log → dict), [`interrupt`] (how
//! runs answer signals), [`tuning`] (gain metadata) and [`math`] (Euler/quaternion
//! helpers).

mod arm_controllers;
mod controllers;
mod convert;
mod envs;
mod errors;
mod interrupt;
mod math;
mod native;
mod parts;
mod plant;
mod refpoint;
mod replay;
mod scenario;
mod scenario_methods;
mod sensors;
mod simulate;
mod tuning;

use pyo3::prelude::*;

#[pymodule]
mod _core {
    use super::*;

    #[pymodule_export]
    use crate::scenario::{
        arm_points, builtin_scenarios, controller_names, reference, scenario_schema, PyScenario,
    };

    #[pymodule_export]
    use crate::refpoint::PyRefPoint;

    #[pymodule_export]
    use crate::native::PyNativeController;

    #[pymodule_export]
    use crate::plant::PyPlant;

    #[pymodule_export]
    use crate::envs::PyFleet;

    #[pymodule_export]
    use crate::sensors::PySensors;

    #[pymodule_export]
    use crate::convert::to_toml_literal;

    #[pymodule_export]
    use crate::simulate::{columns, run_batch, simulate};

    #[pymodule_export]
    use crate::replay::replay;

    #[pymodule_export]
    use crate::tuning::gain_metadata;

    #[pymodule_export]
    use crate::math::{euler_from_quat, quat_from_euler_py};

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        // The exception classes live in Python (`uamkit.errors`); re-exported here.
        crate::errors::add_exceptions(m)?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
