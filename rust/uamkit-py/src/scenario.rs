//! `Scenario`, its reference (`RefPoint`, `reference`) and the arm geometry.

use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use uamkit_core::control::ControllerConfig;
use uamkit_core::scenario::Scenario;
use uamkit_core::trajectory::RefPoint;

use crate::controllers::PyNativeController;
use crate::convert::{arr3, finite, vec3_arg};
use crate::errors::to_py;

/// A validated simulation scenario (see `uamkit.load_scenario`).
#[pyclass(module = "uamkit._core", name = "Scenario", frozen, from_py_object)]
#[derive(Clone)]
pub(crate) struct PyScenario {
    pub(crate) inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Parses and validates a scenario from TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::from_toml(text).map_err(to_py)?,
        })
    }

    /// Reads and validates a scenario file.
    #[staticmethod]
    fn from_path(path: std::path::PathBuf) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::from_path(&path).map_err(to_py)?,
        })
    }

    /// Parses and validates a scenario from a dict of plain Python values (nested dicts
    /// for tables; lists, tuples or numpy arrays for arrays; `float`, `int`, `bool`,
    /// `str`), the same tree as the TOML file: it is written out as TOML and read by
    /// `from_toml`, so the validation and its errors are those of a file.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let root = toml_of_py(d.as_any(), "", 0)?;
        let text = toml::to_string(&root).map_err(|e| {
            to_py(uamkit_core::Error::Parse(format!(
                "the dict is not a scenario table: {e}"
            )))
        })?;
        Ok(PyScenario {
            inner: Scenario::from_toml(&text).map_err(to_py)?,
        })
    }

    /// The scenario as a dict of plain Python values, every field written out (defaults
    /// included); round-trips through `from_dict`.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let root = toml::Value::try_from(&self.inner)
            .map_err(|e| to_py(uamkit_core::Error::Parse(e.to_string())))?;
        py_of_toml(py, &root)
    }

    /// A shipped scenario by name.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: Scenario::builtin(name).map_err(to_py)?,
        })
    }

    /// Scenario name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// One-line description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }

    /// The controller type name (`proposed`, `baseline`, ...).
    #[getter]
    fn controller(&self) -> &'static str {
        self.inner.controller.name()
    }

    /// The scenario as TOML text (round-trips through `from_toml`).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// A copy with one dotted key set to a TOML value (`"1.5"`, `"[1, 2, 3]"`, `"true"`).
    fn with_override(&self, key: &str, value: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: self.inner.with_override(key, value).map_err(to_py)?,
        })
    }

    /// A copy running the named controller: another type starts from its defaults, the
    /// scenario's own type keeps its gains.
    fn with_controller(&self, name: &str) -> PyResult<Self> {
        Ok(PyScenario {
            inner: self.inner.with_controller(name).map_err(to_py)?,
        })
    }

    /// The override rule of every front end: the controller type first (`controller`, a
    /// name or a `NativeController` whose gains are taken, or a `controller.type`
    /// override), then every `(dotted key, TOML value)` override, then one validation.
    #[pyo3(signature = (controller = None, overrides = Vec::new()))]
    fn with_overrides(
        &self,
        controller: Option<&Bound<'_, PyAny>>,
        overrides: Vec<(String, String)>,
    ) -> PyResult<Self> {
        let mut base = self.inner.clone();
        let mut name: Option<String> = None;
        if let Some(c) = controller {
            if let Ok(native) = c.cast::<PyNativeController>() {
                base.controller = native.borrow().config.clone();
            } else if let Ok(s) = c.extract::<String>() {
                name = Some(s);
            } else {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "controller must be a name or a NativeController, got {}",
                    c.get_type().name()?
                )));
            }
        }
        Ok(PyScenario {
            inner: base
                .with_overrides(name.as_deref(), &overrides)
                .map_err(to_py)?,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, duration={}, controller={:?})",
            self.inner.name,
            self.inner.duration,
            self.inner.controller.name()
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

/// The deepest nesting of tables and arrays `Scenario.from_dict` follows (a scenario needs
/// well under 10; sums of disturbance profiles nest one level per sum).
const MAX_DEPTH: usize = 64;

/// `v` (at the dotted `path`, for errors) as a TOML value: a dict is a table (string
/// keys), a list, tuple or anything with `tolist()` (numpy arrays) an array, and `bool`,
/// `int`, `float` and `str` (numpy scalars included) the scalars. `None` and any other
/// object are a `ScenarioError` naming the path, and so is nesting deeper than
/// [`MAX_DEPTH`] (a dict or list that contains itself).
fn toml_of_py(v: &Bound<'_, PyAny>, path: &str, depth: usize) -> PyResult<toml::Value> {
    let sub = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    let field = if path.is_empty() { "scenario" } else { path };
    let invalid =
        |what: String, expected: &str| to_py(uamkit_core::Error::invalid(field, what, expected));
    if depth > MAX_DEPTH {
        return Err(invalid(
            "(nested too deeply)".into(),
            &format!("at most {MAX_DEPTH} levels of tables and arrays (a dict or list containing itself?)"),
        ));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, item) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                invalid(
                    k.repr().map_or_else(|_| "?".into(), |r| r.to_string()),
                    "string keys",
                )
            })?;
            let value = toml_of_py(&item, &sub(&key), depth + 1)?;
            table.insert(key, value);
        }
        return Ok(toml::Value::Table(table));
    }
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| invalid(v.to_string(), "an integer within the 64-bit range"));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut items = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            items.push(toml_of_py(&item?, &format!("{field}[{i}]"), depth + 1)?);
        }
        return Ok(toml::Value::Array(items));
    }
    // numpy arrays and scalars (`np.float64` is a float already; `np.int64`, `np.bool_`
    // and arrays are not): their `tolist()` is plain Python.
    if !v.is_none() {
        if let Ok(plain) = v.call_method0("tolist") {
            if !plain.is(v) {
                return toml_of_py(&plain, path, depth + 1);
            }
        }
    }
    let what = v.repr().map_or_else(|_| "?".into(), |r| r.to_string());
    Err(invalid(
        what,
        "a dict, list, tuple, numpy array, bool, int, float or str (TOML has no None)",
    ))
}

/// A TOML value as plain Python: tables → `dict`, arrays → `list`, scalars → `float`,
/// `int`, `bool`, `str` (a date-time → its TOML text).
fn py_of_toml<'py>(py: Python<'py>, v: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        toml::Value::Table(t) => {
            let d = PyDict::new(py);
            for (k, item) in t {
                d.set_item(k, py_of_toml(py, item)?)?;
            }
            d.into_any()
        }
        toml::Value::Array(a) => {
            let items: PyResult<Vec<Bound<'py, PyAny>>> =
                a.iter().map(|item| py_of_toml(py, item)).collect();
            PyList::new(py, items?)?.into_any()
        }
        toml::Value::Float(f) => PyFloat::new(py, *f).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
    })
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

// ---------------------------------------------------------------- references

/// One reference sample handed to Python controllers: `pos`, `vel`, `acc` (m, m/s, m/s²,
/// world frame) and `yaw` (rad).
#[pyclass(module = "uamkit._core", name = "RefPoint", frozen)]
pub(crate) struct PyRefPoint {
    pub(crate) inner: RefPoint,
}

#[pymethods]
impl PyRefPoint {
    #[new]
    #[pyo3(signature = (pos, vel = None, acc = None, yaw = 0.0))]
    fn new(
        pos: &Bound<'_, PyAny>,
        vel: Option<&Bound<'_, PyAny>>,
        acc: Option<&Bound<'_, PyAny>>,
        yaw: f64,
    ) -> PyResult<Self> {
        let opt = |name: &str, v: Option<&Bound<'_, PyAny>>| {
            v.map_or(Ok(uamkit_core::math::Vec3::zeros()), |v| vec3_arg(name, v))
        };
        Ok(PyRefPoint {
            inner: RefPoint {
                pos: vec3_arg("pos", pos)?,
                vel: opt("vel", vel)?,
                acc: opt("acc", acc)?,
                yaw: finite("yaw", yaw, "angle in rad")?,
            },
        })
    }
    /// Reference position `X_d`, m (W).
    #[getter]
    fn pos<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.pos)
    }
    /// Reference velocity, m/s (W).
    #[getter]
    fn vel<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.vel)
    }
    /// Reference acceleration, m/s² (W).
    #[getter]
    fn acc<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr3(py, &self.inner.acc)
    }
    /// Reference yaw `ψ_d`, rad.
    #[getter]
    fn yaw(&self) -> f64 {
        self.inner.yaw
    }
    fn __repr__(&self) -> String {
        let r = &self.inner;
        format!(
            "RefPoint(pos={:?}, vel={:?}, acc={:?}, yaw={})",
            r.pos.as_slice(),
            r.vel.as_slice(),
            r.acc.as_slice(),
            r.yaw
        )
    }
}

/// The scenario's reference at time `t` (s).
#[pyfunction]
pub(crate) fn reference(scenario: &PyScenario, t: f64) -> PyResult<PyRefPoint> {
    let t = finite("t", t, "time in s")?;
    let tr = scenario.inner.trajectory.build().map_err(to_py)?;
    Ok(PyRefPoint { inner: tr.eval(t) })
}

/// Body-frame positions (m) of the arm's mount point and frame origins at time `t` (s).
#[pyfunction]
pub(crate) fn arm_points<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    t: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let t = finite("t", t, "time in s")?;
    let arm = uamkit_core::arm::ArmModel::new(&scenario.inner.arm).map_err(to_py)?;
    let k = arm.kinematics(t);
    let mut flat = arm.mount_point().as_slice().to_vec();
    for o in &k.origins[..k.frames] {
        flat.extend_from_slice(o.as_slice());
    }
    let n = flat.len() / 3;
    Ok(flat.into_pyarray(py).reshape([n, 3])?.into_any())
}
