//! The Python methods of `Scenario` (overrides, controllers, TOML and dict forms). Apart
//! from the struct ([`crate::scenario`]) because they take `NativeController`s, whose
//! constructor takes a `Scenario`.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyList, PyString};

use uamkit_core::scenario::Scenario;

use crate::convert::{override_values, scenario_value};
use crate::errors::to_py;
use crate::native::PyNativeController;
use crate::scenario::PyScenario;

impl PyScenario {
    /// The scenario an override call starts from and the controller type it asks for:
    /// `controller` a name (returned), a `NativeController` (its configuration, gains
    /// included, taken) or `None`.
    fn typed(&self, controller: Option<&Bound<'_, PyAny>>) -> PyResult<(Scenario, Option<String>)> {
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
        Ok((base, name))
    }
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
    /// `str`), the same tree as the TOML file, converted value by value
    /// (`convert::scenario_value`) and validated as a file is; errors name the field.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let root = scenario_value("", d.as_any(), 0)?;
        Ok(PyScenario {
            inner: Scenario::from_data(root).map_err(to_py)?,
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
        let (base, name) = self.typed(controller)?;
        Ok(PyScenario {
            inner: base
                .with_overrides(name.as_deref(), &overrides)
                .map_err(to_py)?,
        })
    }

    /// [`Self::with_overrides`] with Python values (`[(dotted key, value)]`, e.g.
    /// `[("plant.body_mass", 2.0)]`), converted straight to scenario values
    /// (`convert::scenario_value`, the key naming the field): the same rule and errors,
    /// no TOML text.
    #[pyo3(signature = (controller = None, overrides = Vec::new()))]
    fn with_override_values(
        &self,
        controller: Option<&Bound<'_, PyAny>>,
        overrides: Vec<(Bound<'_, PyAny>, Bound<'_, PyAny>)>,
    ) -> PyResult<Self> {
        if controller.is_none() && overrides.is_empty() {
            // Nothing to change: a `Scenario` object is validated when it is made.
            return Ok(self.clone());
        }
        let (base, name) = self.typed(controller)?;
        let values = override_values(overrides, str::to_string)?;
        Ok(PyScenario {
            inner: base
                .with_override_values(name.as_deref(), &values)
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
