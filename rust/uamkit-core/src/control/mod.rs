//! Controllers (SPEC §5): the [`uamkit_control`] crate re-exported — one interface
//! ([`Controller`]), an outer (position) update at the outer rate (100 Hz by default) that
//! returns the total thrust and an attitude reference, and an inner (attitude) update at
//! the inner rate (1 kHz) that returns body torques — plus the scenario-facing
//! [`ControllerConfig`] that selects and configures a controller from data.
//!
//! Every controller is discrete-time with explicit internal state, [`Controller::reset`]
//! and snapshot/restore ([`Controller::save_state`], [`Controller::restore_state`]); no
//! update allocates.

#[macro_use]
mod config_enum;
pub mod arm;

pub use arm::ArmControllerConfig;
pub use uamkit_control::catalogue::MAX_GAIN_TEXT;
pub use uamkit_control::*;

/// [`config_enum!`] for the flight registry.
macro_rules! controller_config {
    ($($entries:tt)*) => {
        config_enum! {
            /// A controller and its gains, as data (TOML `[controller] type = "..."`).
            enum ControllerConfig {
                kind: "controller",
                builds: Controller,
                field: uamkit_control::FIELD_PREFIX,
                part: "controller",
                build(nominal: &Nominal) => new(*nominal),
            }
            $($entries)*
        }
    };
}

uamkit_control::for_each_controller!(controller_config);

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig::Proposed(ProposedGains::default())
    }
}

/// The catalogue table of `docs/controllers.md`: one section per controller of the
/// registry, one row per gain with its kind, default, unit, accepted range (the rule and
/// the magnitude cap), tuning range and scale, and doc
/// (`cargo run -p uamkit-control --example catalogue` prints it).
pub fn catalogue_markdown() -> String {
    let mut out = String::new();
    uamkit_control::markdown::write_catalogue(&mut out, uamkit_control::registry::KINDS)
        .expect("writing to a String cannot fail");
    out
}

/// A control-crate error as a core error, gain names under the dotted prefix `field`:
/// an invalid gain becomes [`crate::Error::Invalid`] (`field.name[i]`); every other error
/// is raised by a running controller and becomes [`crate::Error::Controller`] with
/// `t = NaN`, which the closed loop replaces by the time of the failing update.
pub fn from_control(e: uamkit_control::Error, field: &str) -> crate::Error {
    match e {
        uamkit_control::Error::InvalidGain {
            field: name,
            index,
            value,
            expected,
        } => crate::Error::invalid(gain_path(field, name, index), value, expected),
        uamkit_control::Error::GainTooLarge {
            field: name,
            index,
            value,
        } => crate::Error::invalid(
            gain_path(field, name, index),
            format!("{value:e}"),
            MAX_GAIN_TEXT,
        ),
        other => crate::Error::Controller {
            t: f64::NAN,
            message: other.to_string(),
        },
    }
}

/// The dotted path of a gain in error messages: `field.name`, `field.name[i]` for the
/// entry `i` of a vector gain.
fn gain_path(field: &str, name: &str, index: Option<u8>) -> String {
    match index {
        Some(i) => format!("{field}.{name}[{i}]"),
        None => format!("{field}.{name}"),
    }
}

impl From<uamkit_control::Error> for crate::Error {
    /// [`from_control`] with the scenario's `controller` prefix.
    fn from(e: uamkit_control::Error) -> Self {
        from_control(e, uamkit_control::FIELD_PREFIX)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_docs_catalogue_table_is_the_catalogue() {
        let doc = include_str!("../../../../docs/controllers.md");
        let begin = "<!-- catalogue: begin -->\n";
        let end = "<!-- catalogue: end -->";
        let a = doc.find(begin).expect("the begin marker") + begin.len();
        let b = doc.find(end).expect("the end marker");
        assert_eq!(
            &doc[a..b],
            catalogue_markdown(),
            "docs/controllers.md is out of date: regenerate the catalogue table with \
             `cargo run -p uamkit-control --example catalogue`"
        );
        // Every gain of every controller is a row of its section.
        for k in uamkit_control::registry::KINDS {
            let section = &doc[doc.find(&format!("### `{}`", k.name)).unwrap()..];
            for g in k.gains {
                assert!(section.contains(&format!("| `{}` |", g.name)), "{}", g.name);
            }
        }
    }

    #[test]
    fn the_scenario_docs_list_the_catalogue() {
        // docs/scenarios.md (rendered from the schema) has one section per controller,
        // whose rows are the catalogue's gains, in field order, with their ranges.
        let doc = include_str!("../../../../docs/scenarios.md");
        for k in uamkit_control::registry::KINDS {
            let head = format!("#### `controller` with `type = \"{}\"`", k.name);
            let at = doc
                .find(&head)
                .unwrap_or_else(|| panic!("no section {head}"));
            let section = &doc[at + head.len()..];
            let section = &section[..section.find("\n#").unwrap_or(section.len())];
            let rows: Vec<&str> = section
                .lines()
                .filter_map(|l| l.strip_prefix("| `controller."))
                .filter_map(|l| l.split('`').next())
                .collect();
            let names: Vec<&str> = k.gains.iter().map(|g| g.name).collect();
            assert_eq!(rows, names, "docs/scenarios.md, {}", k.name);
        }
        assert!(doc.contains("| `controller.rho1` | number | `0.6` | > 0.0, ≤ 1000000.0 |"));
    }

    #[cfg(feature = "schema")]
    #[test]
    fn the_schema_lists_the_catalogue_with_its_bounds() {
        let schema = schemars::schema_for!(ControllerConfig);
        let v = schema.as_value();
        for k in uamkit_control::registry::KINDS {
            let variant = v["oneOf"]
                .as_array()
                .unwrap()
                .iter()
                .find(|o| o["properties"]["type"]["const"] == k.name)
                .unwrap_or_else(|| panic!("no variant {}", k.name));
            // The struct's fields are inlined beside the `type` tag.
            let props = variant["properties"].as_object().unwrap();
            let names: Vec<&str> = props
                .keys()
                .map(String::as_str)
                .filter(|k| *k != "type")
                .collect();
            let want: Vec<&str> = k.gains.iter().map(|g| g.name).collect();
            assert_eq!(names, want, "{}", k.name);
            for g in k.gains {
                let p = &props[g.name];
                let p = if p["type"] == "array" { &p["items"] } else { p };
                for (bound, inclusive, exclusive) in [
                    (g.rule.min(), "minimum", "exclusiveMinimum"),
                    (g.rule.max(), "maximum", "exclusiveMaximum"),
                ] {
                    if let Some(b) = bound {
                        let key = if b.exclusive { exclusive } else { inclusive };
                        assert_eq!(p[key].as_f64(), Some(b.value), "{}.{}", k.name, g.name);
                    }
                }
            }
        }
    }

    #[test]
    fn the_config_is_the_registry() {
        let names: Vec<&str> = uamkit_control::registry::KINDS
            .iter()
            .map(|k| k.name)
            .collect();
        assert_eq!(ControllerConfig::NAMES, names.as_slice());
        for k in uamkit_control::registry::KINDS {
            let c = ControllerConfig::from_name(k.name).unwrap();
            assert_eq!(c.gains(), k.gains);
            c.validate("controller").unwrap();
        }
        // The cap of the catalogue, after the rules, with the scenario's message.
        let c = ControllerConfig::Proposed(ProposedGains {
            rho1: 2e6,
            ..Default::default()
        });
        assert_eq!(
            c.validate("controller").unwrap_err().to_string(),
            "invalid value for `controller.rho1`: 2e6 (expected a gain of magnitude <= 1e6 \
             (larger gains overflow the commands))"
        );
    }

    #[test]
    fn names_round_trip() {
        for name in ControllerConfig::NAMES {
            assert_eq!(ControllerConfig::from_name(name).unwrap().name(), *name);
        }
        let e = ControllerConfig::from_name("lqr").unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown controller `lqr` (known: proposed, baseline, se3, pid)"
        );
    }

    #[test]
    fn control_errors_keep_their_messages() {
        let cfg = ControllerConfig::Proposed(ProposedGains {
            rho1: -1.0,
            ..Default::default()
        });
        let e = cfg.validate("controller").unwrap_err();
        assert_eq!(
            e,
            crate::Error::invalid("controller.rho1", -1.0, "a finite number > 0")
        );
        assert_eq!(
            e.to_string(),
            "invalid value for `controller.rho1`: -1 (expected a finite number > 0)"
        );
        // The control crate prints the same text on its own.
        let ControllerConfig::Proposed(g) = cfg else {
            unreachable!()
        };
        assert_eq!(g.validate().unwrap_err().to_string(), e.to_string());
        let cfg = ControllerConfig::Pid(PidGains {
            rate_i_max: [1.0, -2.0, 1.0],
            ..Default::default()
        });
        assert_eq!(
            cfg.validate("x.controller").unwrap_err().to_string(),
            "invalid value for `x.controller.rate_i_max[1]`: -2 (expected a finite number >= 0)"
        );
        assert!(cfg
            .build(&Nominal {
                mass: 1.0,
                inertia: crate::math::Vec3::new(0.01, 0.01, 0.02),
                gravity: 9.81
            })
            .is_err());
        // Runtime errors become controller errors (the loop fills in the time).
        let e: crate::Error = uamkit_control::Error::StateLength {
            expected: 16,
            got: 2,
        }
        .into();
        match e {
            crate::Error::Controller { t, message } => {
                assert!(t.is_nan());
                assert_eq!(message, "controller state has 2 values, expected 16");
            }
            other => panic!("{other:?}"),
        }
    }
}
