//! The one override rule of every front end ([`Scenario::with_overrides`]): dotted keys
//! set to TOML values in the scenario's value tree, then one deserialisation and one
//! validation ([`Scenario::from_value`]). The values come as TOML text (the CLI's
//! `--set`, [`Scenario::with_overrides`]) or as values ([`OverrideValue::new`], what the
//! Python binding converts Python values to); both go through
//! [`Scenario::with_override_values`], so the rule and its errors are one.

use super::Scenario;
use crate::control::{ArmControllerConfig, ControllerConfig};
use crate::{Error, Result};

/// One override's value: the TOML value and how errors show it (the text as given, or
/// the TOML literal of a value given as data).
#[derive(Debug, Clone, PartialEq)]
pub struct OverrideValue {
    /// The value.
    pub value: toml::Value,
    /// How errors show it.
    pub text: String,
}

impl OverrideValue {
    /// From TOML text (`1.5`, `[1, 2, 3]`, `true`, `"s"`; a bare word is a string),
    /// shown as given (trimmed).
    pub fn parse(text: &str) -> Self {
        let text = text.trim();
        OverrideValue {
            value: parse_value(text),
            text: text.to_string(),
        }
    }

    /// From a value, shown as its TOML literal ([`literal`]).
    pub fn new(value: toml::Value) -> Self {
        OverrideValue {
            text: literal(&value),
            value,
        }
    }
}

/// The TOML literal of `v`: a float in Rust's shortest round-trip form (`2.0`, `1e-5`)
/// or `nan`, `inf`, `-inf`; an integer, `true`/`false`, a quoted string, `[a, b]` for an
/// array, an inline table for a table. Parsing it gives `v` back.
pub fn literal(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(f) if f.is_finite() => format!("{f:?}"),
        toml::Value::Float(f) if f.is_nan() => "nan".into(),
        toml::Value::Float(f) if *f > 0.0 => "inf".into(),
        toml::Value::Float(_) => "-inf".into(),
        toml::Value::Integer(i) => i.to_string(),
        toml::Value::Boolean(b) => b.to_string(),
        toml::Value::Array(items) => {
            let items: Vec<String> = items.iter().map(literal).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

impl Scenario {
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
        let values: Vec<(&str, OverrideValue)> = overrides
            .iter()
            .map(|(k, v)| (k.as_ref(), OverrideValue::parse(v.as_ref())))
            .collect();
        self.with_override_values(controller, &values)
    }

    /// [`Scenario::with_overrides`] with the values as values (no TOML text): the same
    /// rule, the same errors (each value shown by its [`OverrideValue::text`]).
    pub fn with_override_values<K: AsRef<str>>(
        &self,
        controller: Option<&str>,
        overrides: &[(K, OverrideValue)],
    ) -> Result<Scenario> {
        let mut root = toml::Value::try_from(self).map_err(|e| Error::Parse(e.to_string()))?;
        write_arm_defaults(self, &mut root)?;
        let mut ty: Option<String> = controller.map(str::to_string);
        let mut rest: Vec<(&str, &OverrideValue)> = Vec::with_capacity(overrides.len());
        for (i, (k, v)) in overrides.iter().enumerate() {
            let k = k.as_ref().trim();
            if overrides[..i].iter().any(|(p, _)| p.as_ref().trim() == k) {
                return Err(Error::invalid("key", k, "each key given once"));
            }
            if k == "controller.type" {
                let name = match &v.value {
                    toml::Value::String(s) => s.clone(),
                    _ => return Err(Error::invalid(k, &v.text, "a controller name")),
                };
                if let Some(prev) = ty.as_deref().filter(|p| *p != name) {
                    return Err(Error::invalid(
                        k,
                        &name,
                        format!("the controller type chosen already ({prev}), or none"),
                    ));
                }
                ty = Some(name);
            } else if k == "arm.controller.type" {
                // Another arm controller starts from its defaults, as `controller.type`.
                let name = match &v.value {
                    toml::Value::String(s) => s.clone(),
                    _ => return Err(Error::invalid(k, &v.text, "an arm controller name")),
                };
                if name != self.arm.controller.name() {
                    let fresh = ArmControllerConfig::from_name(&name).map_err(|e| match e {
                        Error::Unknown { name, known, .. } => Error::Unknown {
                            kind: "arm.controller.type".into(),
                            name,
                            known,
                        },
                        other => other,
                    })?;
                    let arm = root
                        .as_table_mut()
                        .and_then(|t| t.get_mut("arm"))
                        .and_then(|a| a.as_table_mut())
                        .expect("a scenario has an [arm] table");
                    arm.insert(
                        "controller".into(),
                        toml::Value::try_from(&fresh).map_err(|e| Error::Parse(e.to_string()))?,
                    );
                }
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
            wanted.push(set_key(&mut root, k, &v.value)?);
        }
        match Self::from_value(root) {
            Err(Error::Parse(msg)) => {
                // Blame the first override that fails on its own.
                for ((k, v), w) in rest.iter().zip(&wanted) {
                    let mut one = typed.clone();
                    set_key(&mut one, k, &v.value)?;
                    if let Err(Error::Parse(what)) = Self::from_value(one) {
                        return Err(Error::invalid(*k, &v.text, format!("{w} ({what})")));
                    }
                }
                Err(Error::Parse(msg))
            }
            other => other,
        }
    }
}

/// Writes the scenario's `[arm.drive]` and `[arm.controller]` into `root` when its TOML
/// left them out (at their defaults), so an override of one of their keys
/// (`arm.controller.k_p`, `arm.drive.torque_max`) starts from the values in force — the
/// default controller's `type` and gains, the default drives — as `controller.*` does.
fn write_arm_defaults(scenario: &Scenario, root: &mut toml::Value) -> Result<()> {
    let arm = root
        .as_table_mut()
        .and_then(|t| t.get_mut("arm"))
        .and_then(|a| a.as_table_mut())
        .expect("a scenario has an [arm] table");
    if !arm.contains_key("drive") {
        let drive =
            toml::Value::try_from(&scenario.arm.drive).map_err(|e| Error::Parse(e.to_string()))?;
        arm.insert("drive".into(), drive);
    }
    if !arm.contains_key("controller") {
        let controller = toml::Value::try_from(&scenario.arm.controller)
            .map_err(|e| Error::Parse(e.to_string()))?;
        arm.insert("controller".into(), controller);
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

/// The `[arm]` keys of the actuated arm (SPEC §11), left out of a written scenario at their
/// defaults: like the optional tables, a missing one (or a key below it) is created.
const OPTIONAL_ARM_KEYS: &[&str] = &["actuation", "link_inertias", "drive", "controller"];

/// Whether the key `parts[..=depth]` may be created when missing.
fn optional(parts: &[&str], depth: usize) -> bool {
    OPTIONAL_TABLES.contains(&parts[0])
        || (parts[0] == "arm" && depth >= 1 && OPTIONAL_ARM_KEYS.contains(&parts[1]))
}

/// Sets the dotted `key` of `root` to the TOML `value`; returns what the field held, in
/// words (for errors). The key must exist.
fn set_key(root: &mut toml::Value, key: &str, value: &toml::Value) -> Result<&'static str> {
    let parsed = value.clone();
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
        if !table.contains_key(name) && optional(&parts, depth) {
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

/// `name[i][j]` → `("name", [i, j])`; `None` if the brackets are malformed.
pub(super) fn split_indices(part: &str) -> Option<(&str, Vec<usize>)> {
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
