//! The registry of controller kinds: the one list of the native controllers, each with
//! its scenario name, its FMU code, a short label, its gains struct (whose catalogue is
//! its [`crate::catalogue::Gains::GAINS`]) and its controller type (built by
//! `Controller::new(gains, nominal)`).
//!
//! [`for_each_controller!`](crate::for_each_controller) hands the list to a macro of the
//! caller, which generates what needs one arm per controller (the scenario's
//! `ControllerConfig`, the FMU's controller enum); [`KINDS`] is the same list as data.
//! Adding a controller is one file (its gains declared with [`gains!`](crate::gains)
//! and its [`crate::Controller`] impl) plus one entry here (`docs/controllers.md`).

use crate::catalogue::GainSpec;

/// Calls the macro `$callback` with the list of controller kinds, one entry each:
///
/// ```text
/// /// doc (the variant's doc comment)
/// Variant { name: "scenario-name", code: 1, label: "Label",
///           gains: path::ToGains, controller: path::ToController },
/// ```
///
/// `code` is the value of the FMU's `controller` parameter (1, 2, ... in list order);
/// `label` names the controller in the FMU's variable descriptions.
#[macro_export]
macro_rules! for_each_controller {
    ($callback:ident) => {
        $callback! {
            /// The paper's proposed controller (SPEC §5a).
            Proposed { name: "proposed", code: 1, label: "Proposed",
                       gains: $crate::ProposedGains, controller: $crate::Proposed },
            /// The reconstructed baseline "\[23\]" (SPEC §5b).
            Baseline { name: "baseline", code: 2, label: "Baseline",
                       gains: $crate::BaselineGains, controller: $crate::Baseline },
            /// Geometric tracking control on SE(3) (Lee, Leok, McClamroch 2010; SPEC §5c).
            Se3 { name: "se3", code: 3, label: "SE(3)",
                  gains: $crate::Se3Gains, controller: $crate::Se3 },
            /// PX4-style cascaded P/PID (SPEC §5c).
            Pid { name: "pid", code: 4, label: "PID",
                  gains: $crate::PidGains, controller: $crate::Pid },
        }
    };
}

/// One controller kind of the registry, as data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerKind {
    /// The scenario name (`controller.type`).
    pub name: &'static str,
    /// The value of the FMU's `controller` parameter.
    pub code: u8,
    /// The short label of the FMU's variable descriptions (`SE(3)`).
    pub label: &'static str,
    /// The one-line description (the registry entry's doc comment).
    pub title: &'static str,
    /// The catalogue of its gains, in field order.
    pub gains: &'static [GainSpec],
}

/// The entries of a `for_each_*controller!` list as a `&'static [ControllerKind]`
/// expression (the callback both registries build their `KINDS` with).
macro_rules! kinds_array {
    ($($(#[doc = $doc:literal])* $variant:ident { name: $name:literal, code: $code:literal,
        label: $label:literal, gains: $gains:path, controller: $ctrl:path $(,)? },)*) => {
        &[
            $(
                $crate::registry::ControllerKind {
                    name: $name,
                    code: $code,
                    label: $label,
                    title: concat!($($doc),*).trim_ascii(),
                    gains: <$gains as $crate::catalogue::Gains>::GAINS,
                },
            )*
        ]
    };
}
pub(crate) use kinds_array;

/// Every controller kind, in registry order.
pub const KINDS: &[ControllerKind] = for_each_controller!(kinds_array);

/// The kind called `name` in `kinds` (a registry's `KINDS`), if any.
pub fn find(kinds: &'static [ControllerKind], name: &str) -> Option<&'static ControllerKind> {
    kinds.iter().find(|k| k.name == name)
}

/// The kind with the code `code` in `kinds`, if any.
pub fn find_code(kinds: &'static [ControllerKind], code: u8) -> Option<&'static ControllerKind> {
    kinds.iter().find(|k| k.code == code)
}

/// The controller kind called `name`, if any.
pub fn kind(name: &str) -> Option<&'static ControllerKind> {
    find(KINDS, name)
}

/// The controller kind with the FMU code `code`, if any.
pub fn by_code(code: u8) -> Option<&'static ControllerKind> {
    find_code(KINDS, code)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::catalogue::{GainKind, Value};

    #[test]
    fn the_registry_lists_each_controller_once_with_codes_in_order() {
        let names: Vec<&str> = KINDS.iter().map(|k| k.name).collect();
        assert_eq!(names, ["proposed", "baseline", "se3", "pid"]);
        for (i, k) in KINDS.iter().enumerate() {
            assert_eq!(usize::from(k.code), i + 1, "{}", k.name);
            assert_eq!(kind(k.name), Some(k));
            assert_eq!(by_code(k.code), Some(k));
            assert!(!k.title.is_empty() && !k.label.is_empty());
        }
        assert_eq!(kind("lqr"), None);
        assert_eq!(by_code(0), None);
        assert_eq!(
            KINDS[2].title,
            "Geometric tracking control on SE(3) (Lee, Leok, McClamroch 2010; SPEC §5c)."
        );
    }

    #[test]
    fn a_gain_shared_by_two_controllers_is_declared_alike() {
        // The FMU has one variable per gain name: its unit, kind, default and rule must
        // not depend on the controller (within each list: flight and arm gains are
        // separate variables).
        for kinds in [KINDS, crate::arm::KINDS] {
            for (a, b) in kinds.iter().flat_map(|a| kinds.iter().map(move |b| (a, b))) {
                for ga in a.gains {
                    if let Some(gb) = b.gains.iter().find(|g| g.name == ga.name) {
                        assert_eq!(
                            (ga.unit, ga.kind, ga.default, ga.rule, ga.choices),
                            (gb.unit, gb.kind, gb.default, gb.rule, gb.choices),
                            "{} of {} and {}",
                            ga.name,
                            a.name,
                            b.name
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn every_default_has_its_kind_and_validates() {
        for k in KINDS.iter().chain(crate::arm::KINDS) {
            for g in k.gains {
                assert_eq!(g.default.kind(), g.kind, "{}.{}", k.name, g.name);
                g.check(&g.default)
                    .unwrap_or_else(|e| panic!("{}.{}: {e}", k.name, g.name));
                if let Value::Choice(i) = g.default {
                    assert!(i < g.choices.len());
                }
                assert_eq!(g.kind == GainKind::Choice, !g.choices.is_empty());
                assert!(!g.doc.is_empty(), "{}.{} has no doc", k.name, g.name);
            }
        }
    }
}
