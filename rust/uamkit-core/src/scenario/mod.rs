//! Scenarios as data (SPEC §6): plant, arm, payload, disturbances, trajectory, controller
//! and gains, rates and duration, read from TOML and validated field by field.
//!
//! ```
//! use uamkit_core::scenario::Scenario;
//! let sc = Scenario::builtin("paper-position").unwrap();
//! assert!(sc.plant.ideal_attitude);
//! // Overrides use dotted keys and TOML values; bad ones name the field.
//! let sc2 = sc.with_override("controller.beta", "2.0").unwrap();
//! let err = sc.with_override("plant.body_mass", "-1").unwrap_err();
//! assert!(err.to_string().contains("plant.body_mass"));
//! # let _ = sc2;
//! ```

use serde::{Deserialize, Serialize};

use crate::arm::ArmConfig;
use crate::control::ControllerConfig;
use crate::disturbance::DisturbanceConfig;
use crate::plant::{Payload, PlantConfig};
use crate::sensors::SensorsConfig;
use crate::trajectory::{check_finite3, TrajectoryConfig};
use crate::{Error, Result};

pub use crate::clock::schedule::Rates;
pub use metrics::MetricsConfig;

mod metrics;

/// Initial state (SPEC §6 default: at rest at the origin, level).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct Initial {
    /// Position of O, m (W).
    pub position: [f64; 3],
    /// Velocity of O, m/s (W).
    pub velocity: [f64; 3],
    /// ZYX Euler angles, rad.
    pub euler: [f64; 3],
    /// Body rates, rad/s (B).
    pub omega: [f64; 3],
}

/// A complete, validated simulation scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Duration `T`, s.
    pub duration: f64,
    /// Step sizes.
    #[serde(default)]
    pub rates: Rates,
    /// Plant parameters.
    #[serde(default)]
    pub plant: PlantConfig,
    /// The arm.
    #[serde(default)]
    pub arm: ArmConfig,
    /// The payload.
    #[serde(default)]
    pub payload: Payload,
    /// External disturbances.
    #[serde(default)]
    pub disturbance: DisturbanceConfig,
    /// Position reference.
    #[serde(default = "paper_trajectory")]
    pub trajectory: TrajectoryConfig,
    /// Controller and gains.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Initial state.
    #[serde(default)]
    pub initial: Initial,
    /// Sensors between the plant and the controllers (SPEC §10); absent, the controllers
    /// see the true state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<SensorsConfig>,
    /// The window of the metrics (SPEC §6b); absent, every metric is over the whole run.
    #[serde(default, skip_serializing_if = "MetricsConfig::is_default")]
    pub metrics: MetricsConfig,
}

fn paper_trajectory() -> TrajectoryConfig {
    TrajectoryConfig::Paper
}

/// The shipped scenarios: `(name, TOML text)`.
pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-position",
        include_str!("../../scenarios/paper-position.toml"),
    ),
    (
        "paper-attitude-s1",
        include_str!("../../scenarios/paper-attitude-s1.toml"),
    ),
    (
        "paper-attitude-s2",
        include_str!("../../scenarios/paper-attitude-s2.toml"),
    ),
    (
        "paper-attitude-s1-mocap",
        include_str!("../../scenarios/paper-attitude-s1-mocap.toml"),
    ),
    (
        "paper-attitude-s2-mocap",
        include_str!("../../scenarios/paper-attitude-s2-mocap.toml"),
    ),
    (
        "paper-attitude-s1-gnss",
        include_str!("../../scenarios/paper-attitude-s1-gnss.toml"),
    ),
    ("hover", include_str!("../../scenarios/hover.toml")),
    (
        "gusty-circle",
        include_str!("../../scenarios/gusty-circle.toml"),
    ),
    (
        "waypoints-grasp",
        include_str!("../../scenarios/waypoints-grasp.toml"),
    ),
];

impl Scenario {
    /// Names of the shipped scenarios.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A shipped scenario by name.
    pub fn builtin(name: &str) -> Result<Scenario> {
        let (_, text) = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| Error::Unknown {
                kind: "scenario".into(),
                name: name.into(),
                known: Self::builtin_names().join(", "),
            })?;
        Self::from_toml(text)
    }

    /// Parses and validates a scenario from TOML text.
    ///
    /// Every fixed-length array (`plant.body_inertia`, `initial.position`,
    /// `arm.mount.position`, `disturbance.wind.mean`, …) must have exactly its length:
    /// serde reads the first `N` elements of a longer array and would drop the rest, so
    /// the parsed scenario is compared with the text and an array that lost elements is
    /// an error naming the field, the value and the expected length.
    pub fn from_toml(text: &str) -> Result<Scenario> {
        let sc: Scenario =
            toml::from_str(text).map_err(|e| Error::Parse(parse_message(text, &e)))?;
        let given: toml::Value =
            toml::from_str(text).map_err(|e| Error::Parse(parse_message(text, &e)))?;
        let kept = toml::Value::try_from(&sc).map_err(|e| Error::Parse(e.to_string()))?;
        check_lengths(&given, &kept, "")?;
        sc.validate()?;
        Ok(sc)
    }

    /// Reads a scenario file (TOML).
    pub fn from_path(path: &std::path::Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml(&text)
    }

    /// Serialises to TOML (round-trips through [`Scenario::from_toml`]).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// The run's tick counts (inner steps per outer period, outer periods per log row and
    /// in the run), validating the rates and the duration.
    pub fn schedule(&self) -> Result<crate::clock::schedule::Schedule> {
        crate::clock::schedule::Schedule::new(&self.rates, self.duration)
    }

    /// Checks every field; errors name the field, the value and the accepted range.
    pub fn validate(&self) -> Result<()> {
        self.rates.validate(Some(self.duration))?;
        self.plant.validate("plant")?;
        self.arm.validate("arm")?;
        if !(self.payload.mass.is_finite() && self.payload.mass >= 0.0) {
            return Err(Error::invalid(
                "payload.mass",
                self.payload.mass,
                "a finite mass >= 0 kg",
            ));
        }
        if !(self.payload.t_grasp.is_finite() && self.payload.t_grasp >= 0.0) {
            return Err(Error::invalid(
                "payload.t_grasp",
                self.payload.t_grasp,
                "a finite time >= 0 s",
            ));
        }
        self.disturbance.validate("disturbance")?;
        self.trajectory.validate("trajectory")?;
        self.controller.validate_rules("controller")?;
        let i = &self.initial;
        check_finite3("initial.position", &i.position)?;
        check_finite3("initial.velocity", &i.velocity)?;
        check_finite3("initial.euler", &i.euler)?;
        check_finite3("initial.omega", &i.omega)?;
        // A state already beyond the divergence bounds would "diverge" at t = 0.
        let b = crate::plant::StateBounds::default();
        check_within("initial.position", &i.position, b.position, "m")?;
        check_within("initial.velocity", &i.velocity, b.velocity, "m/s")?;
        check_within("initial.omega", &i.omega, b.rate, "rad/s")?;
        if let Some(s) = &self.sensors {
            s.validate("sensors", self.rates.inner_dt)?;
        }
        self.metrics.validate("metrics", self.duration)?;
        self.controller.check_magnitudes("controller")
    }

    /// A copy running the controller `name` (`proposed`, `baseline`, …), by the override
    /// rule of [`Scenario::with_overrides`]: a different type starts from that type's
    /// defaults, the type the scenario already has keeps its gains.
    pub fn with_controller(&self, name: &str) -> Result<Scenario> {
        self.with_overrides::<&str, &str>(Some(name), &[])
    }

    /// A copy with one dotted `key` set to `value` (see [`Scenario::with_overrides`]).
    pub fn with_override(&self, key: &str, value: &str) -> Result<Scenario> {
        self.with_overrides(None, &[(key, value)])
    }

    /// The one override rule of every front end (Python, CLI, sweep, batch).
    ///
    /// 1. The controller type is chosen first: `controller` if given, else a
    ///    `controller.type` entry of `overrides` (giving both with different types is an
    ///    error). A type other than the scenario's starts from its defaults; the type the
    ///    scenario already has keeps the scenario's gains.
    /// 2. Every other override is then set, each `key` a dotted path and each `value` a
    ///    TOML value (`1.5`, `[1, 2, 3]`, `true`, `"at-body-origin"`; a bare word is
    ///    taken as a string). Array elements are addressed by index:
    ///    `disturbance.force.value[0]`, `arm.dh[1].a`. The key must exist (every field is
    ///    written out, defaults included); a key given twice is an error.
    /// 3. The result is validated once, so the order of the overrides never matters
    ///    (e.g. `rates.outer_dt` and `rates.log_dt` may be raised in either order).
    ///
    /// A value of the wrong type is reported against its own key.
    pub fn with_overrides<K: AsRef<str>, V: AsRef<str>>(
        &self,
        controller: Option<&str>,
        overrides: &[(K, V)],
    ) -> Result<Scenario> {
        let mut root = toml::Value::try_from(self).map_err(|e| Error::Parse(e.to_string()))?;
        let mut ty: Option<String> = controller.map(str::to_string);
        let mut rest: Vec<(&str, &str)> = Vec::with_capacity(overrides.len());
        for (i, (k, v)) in overrides.iter().enumerate() {
            let (k, v) = (k.as_ref().trim(), v.as_ref().trim());
            if overrides[..i].iter().any(|(p, _)| p.as_ref().trim() == k) {
                return Err(Error::invalid("key", k, "each key given once"));
            }
            if k == "controller.type" {
                let name = match parse_value(v) {
                    toml::Value::String(s) => s,
                    _ => return Err(Error::invalid(k, v, "a controller name")),
                };
                if let Some(prev) = ty.as_deref().filter(|p| *p != name) {
                    return Err(Error::invalid(
                        k,
                        &name,
                        format!("the controller type chosen already ({prev}), or none"),
                    ));
                }
                ty = Some(name);
            } else {
                rest.push((k, v));
            }
        }
        if let Some(name) = ty.as_deref() {
            if name != self.controller.name() {
                let fresh = ControllerConfig::from_name(name).map_err(|e| match e {
                    // Named as the override key when the type came from one.
                    Error::Unknown { name, known, .. } if controller.is_none() => Error::Unknown {
                        kind: "controller.type".into(),
                        name,
                        known,
                    },
                    other => other,
                })?;
                let table = root.as_table_mut().expect("a scenario is a table");
                table.insert(
                    "controller".into(),
                    toml::Value::try_from(&fresh).map_err(|e| Error::Parse(e.to_string()))?,
                );
            }
        }
        let typed = root.clone();
        let mut wanted = Vec::with_capacity(rest.len());
        for (k, v) in &rest {
            wanted.push(set_key(&mut root, k, v)?);
        }
        match Self::from_value(root) {
            Err(Error::Parse(msg)) => {
                // Blame the first override that fails on its own.
                for ((k, v), w) in rest.iter().zip(&wanted) {
                    let mut one = typed.clone();
                    set_key(&mut one, k, v)?;
                    if let Err(Error::Parse(m)) = Self::from_value(one) {
                        let what = m.split_once("): ").map_or(m.as_str(), |(_, w)| w);
                        return Err(Error::invalid(*k, v, format!("{w} ({what})")));
                    }
                }
                Err(Error::Parse(msg))
            }
            other => other,
        }
    }

    /// Deserialises and validates a scenario from a TOML value tree.
    fn from_value(root: toml::Value) -> Result<Scenario> {
        let text = toml::to_string(&root).map_err(|e| Error::Parse(e.to_string()))?;
        Self::from_toml(&text)
    }
}

/// The largest magnitude a controller gain may have (the catalogue's,
/// [`uamkit_control::catalogue::MAX_GAIN`], checked by [`ControllerConfig::validate`]).
pub use crate::control::MAX_GAIN;

/// Each component of `v` (finite, checked before) is within the divergence `bound`.
fn check_within(field: &str, v: &[f64; 3], bound: f64, unit: &str) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        if x.abs() > bound {
            return Err(Error::invalid(
                format!("{field}[{i}]"),
                x,
                format!("|value| <= {bound:e} {unit} (the divergence bound of a run)"),
            ));
        }
    }
    Ok(())
}

/// `value` as TOML (`1.5`, `[1, 2]`, `true`, `"s"`); a bare word is a string.
fn parse_value(value: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").expect("just parsed"),
        Err(_) => toml::Value::String(value.to_string()),
    }
}

/// The top-level tables a scenario's TOML may leave out (written only when set), whose
/// keys an override may still name.
const OPTIONAL_TABLES: &[&str] = &["sensors", "metrics"];

/// Sets the dotted `key` of `root` to the TOML `value`; returns what the field held, in
/// words (for errors). The key must exist.
fn set_key(root: &mut toml::Value, key: &str, value: &str) -> Result<&'static str> {
    let parsed = parse_value(value);
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(Error::invalid(
            "key",
            key,
            "a dotted path such as `plant.body_mass`",
        ));
    }
    let mut node = root;
    for (depth, part) in parts.iter().enumerate() {
        let path = parts[..=depth].join(".");
        // `name` or `name[i]` (also `name[i][j]`): a table key, then array indices.
        let (name, indices) = split_indices(part)
            .ok_or_else(|| Error::invalid("key", key, "indices as `name[0]`"))?;
        let table = node
            .as_table_mut()
            .ok_or_else(|| Error::invalid(&path, "(not a table)", "a key of a table"))?;
        if !table.contains_key(name) && OPTIONAL_TABLES.contains(&parts[0]) {
            // The `[sensors]` table and its sub-tables are optional, their fields default
            // to the profile's, and so is `[metrics]`: a missing one is created
            // (deserialisation then rejects unknown names against the key).
            let fresh = if depth + 1 < parts.len() {
                toml::Value::Table(toml::Table::new())
            } else {
                parsed.clone()
            };
            table.insert(name.to_string(), fresh);
        }
        if !table.contains_key(name) {
            let known: Vec<&str> = table.keys().map(|k| k.as_str()).collect();
            return Err(Error::Unknown {
                kind: "scenario key".into(),
                name: path,
                known: known.join(", "),
            });
        }
        node = table.get_mut(name).expect("checked");
        for i in indices {
            let array = node
                .as_array_mut()
                .ok_or_else(|| Error::invalid(&path, "(not an array)", "no index"))?;
            let n = array.len();
            node = array.get_mut(i).ok_or_else(|| {
                Error::invalid(&path, i, format!("an index below the length {n}"))
            })?;
        }
    }
    let wanted = type_word(node);
    // Keep floats floats: `2` given for a float field becomes 2.0.
    *node = match (&*node, parsed) {
        (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
        (toml::Value::Array(old), toml::Value::Array(new))
            if !old.is_empty() && old.iter().all(|v| v.is_float()) =>
        {
            toml::Value::Array(
                new.into_iter()
                    .map(|v| match v {
                        toml::Value::Integer(i) => toml::Value::Float(i as f64),
                        v => v,
                    })
                    .collect(),
            )
        }
        (_, v) => v,
    };
    Ok(wanted)
}

/// Errors on the first array of `given` (the text as written) whose length differs from
/// the same array in `kept` (the parsed scenario written back): a fixed-length field that
/// was given too many elements. `path` is the dotted path of `given`.
fn check_lengths(given: &toml::Value, kept: &toml::Value, path: &str) -> Result<()> {
    match (given, kept) {
        (toml::Value::Table(g), toml::Value::Table(k)) => {
            for (key, gv) in g {
                if let Some(kv) = k.get(key) {
                    let sub = if path.is_empty() {
                        key.clone()
                    } else {
                        format!("{path}.{key}")
                    };
                    check_lengths(gv, kv, &sub)?;
                }
            }
            Ok(())
        }
        (toml::Value::Array(g), toml::Value::Array(k)) => {
            if g.len() != k.len() {
                return Err(Error::invalid(
                    path,
                    given,
                    format!("an array of exactly {} entries (got {})", k.len(), g.len()),
                ));
            }
            for (i, (gv, kv)) in g.iter().zip(k).enumerate() {
                check_lengths(gv, kv, &format!("{path}[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// `name[i][j]` → `("name", [i, j])`; `None` if the brackets are malformed.
fn split_indices(part: &str) -> Option<(&str, Vec<usize>)> {
    let Some(open) = part.find('[') else {
        return Some((part, Vec::new()));
    };
    let (name, mut rest) = part.split_at(open);
    let mut out = Vec::new();
    while !rest.is_empty() {
        let inner = rest.strip_prefix('[')?;
        let close = inner.find(']')?;
        out.push(inner[..close].trim().parse().ok()?);
        rest = &inner[close + 1..];
    }
    (!name.is_empty()).then_some((name, out))
}

/// The most characters of a source line a parse error quotes.
pub const EXCERPT_CHARS: usize = 60;

/// `line` trimmed, cut to [`EXCERPT_CHARS`] characters (`…` marks a cut).
fn excerpt(line: &str) -> String {
    let line = line.trim();
    match line.char_indices().nth(EXCERPT_CHARS) {
        Some((cut, _)) => format!("{}…", &line[..cut]),
        None => line.to_string(),
    }
}

/// Where the key `name` of an "unknown field `name`" error is written: serde reports
/// unknown keys of a tagged table (the controller's gains, a trajectory) at the table's
/// header, so the key is looked for at the start of a line from the span on, up to the
/// next table header.
fn unknown_key_at(text: &str, span: &std::ops::Range<usize>, msg: &str) -> Option<usize> {
    let name = msg.strip_prefix("unknown field `")?.split('`').next()?;
    let region = text.get(span.start..)?;
    let mut offset = span.start;
    for (i, line) in region.split_inclusive('\n').enumerate() {
        let body = line.trim_start();
        if i > 0 && body.starts_with('[') {
            break;
        }
        if let Some(rest) = body.strip_prefix(name) {
            if rest.trim_start().starts_with('=') {
                return Some(offset + (line.len() - body.len()));
            }
        }
        offset += line.len();
    }
    None
}

/// `line L, column C (`excerpt`): message` for a TOML or schema error in `text`; the
/// excerpt of the line is at most [`EXCERPT_CHARS`] characters.
fn parse_message(text: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    match e.span() {
        Some(span) => {
            let at = unknown_key_at(text, &span, &msg).unwrap_or(span.start);
            let mut at = at.min(text.len());
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            let before = &text[..at];
            let line = before.matches('\n').count() + 1;
            let start = before.rfind('\n').map_or(0, |i| i + 1);
            let column = before[start..].chars().count() + 1;
            let source = excerpt(text[start..].lines().next().unwrap_or(""));
            format!("line {line}, column {column} (`{source}`): {msg}")
        }
        None => msg,
    }
}

/// What kind of TOML value the field holds, in words (for override errors).
fn type_word(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::Float(_) => "a number",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::String(_) => "a string of an accepted value",
        toml::Value::Array(_) => "an array like [1.0, 2.0, 3.0]",
        toml::Value::Table(_) => "a table",
        toml::Value::Datetime(_) => "a date-time",
    }
}

#[cfg(test)]
mod tests;
