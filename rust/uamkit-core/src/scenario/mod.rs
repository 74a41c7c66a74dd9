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
    (
        "paper-attitude-s1-actuated",
        include_str!("../../scenarios/paper-attitude-s1-actuated.toml"),
    ),
    (
        "hover-reach",
        include_str!("../../scenarios/hover-reach.toml"),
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
        check_kept(&given, &kept, "")?;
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
    /// [`Scenario::validated`] also keeps the result for the run.
    pub fn validate(&self) -> Result<()> {
        self.check().map(|_| ())
    }

    /// [`Scenario::validate`], returning the run's schedule (the rates and the duration
    /// are checked first, by [`crate::clock::schedule::Schedule::new`]).
    fn check(&self) -> Result<crate::clock::schedule::Schedule> {
        let schedule = self.schedule()?;
        self.plant.validate("plant")?;
        self.arm.validate("arm")?;
        if self.arm.actuation == crate::arm::Actuation::Torque {
            crate::plant::floating::check_plant_for_torque(&self.plant)?;
        }
        self.payload.validate()?;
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
        self.controller.check_magnitudes("controller")?;
        Ok(schedule)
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

/// Errors on what serde drops without a word, comparing `given` (the text as written)
/// with `kept` (the parsed scenario written back); `path` is the dotted path of `given`:
/// - an array whose length differs: a fixed-length field given too many elements;
/// - a key besides `type` in a tagged table whose kind has no fields (`[trajectory]
///   type = "paper"`, kept as `type` alone): serde ignores those keys (serde issue
///   2123), every other unknown key it refuses itself.
fn check_kept(given: &toml::Value, kept: &toml::Value, path: &str) -> Result<()> {
    let join = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    match (given, kept) {
        (toml::Value::Table(g), toml::Value::Table(k)) => {
            if k.len() == 1 && k.contains_key("type") {
                if let Some(key) = g.keys().find(|key| *key != "type") {
                    return Err(Error::Unknown {
                        kind: "scenario key".into(),
                        name: join(key),
                        known: "type".into(),
                    });
                }
            }
            for (key, gv) in g {
                if let Some(kv) = k.get(key) {
                    check_kept(gv, kv, &join(key))?;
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
                check_kept(gv, kv, &format!("{path}[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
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

mod data;
mod overrides;
mod validated;
pub use overrides::{literal, OverrideValue};
pub use validated::Validated;

#[cfg(test)]
mod tests;
