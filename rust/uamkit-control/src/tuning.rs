//! Tuning metadata of the gains structs: per gain its unit, kind, documented default
//! search range and scale, and whether it is tuned by default (`uamkit tune`,
//! `docs/tuning.md`).
//!
//! The tables are the catalogue's ([`crate::catalogue`]): each gains struct declares its
//! gains once with [`gains!`](crate::gains), and [`PROPOSED`], [`BASELINE`], [`SE3`] and
//! [`PID`] are their `GAINS`, in the struct's field order; the names are the serde field
//! names (the scenario's `controller.*` keys). A per-axis vector ([`GainKind::Vector3`])
//! is searched per axis (`lambda[0]`, `lambda[1]`, `lambda[2]`), each over the same
//! range. Switches ([`GainKind::Switch`]), choices ([`GainKind::Choice`]: the derivative
//! form) and the vehicle limits of [`PID`] are listed but not tuned by default. No
//! allocation: the tables are `'static` data.

pub use crate::catalogue::{GainKind, GainSpec, Scale};

/// [`crate::ProposedGains`]: ranges one decade either side of the paper's gains, the
/// DOB bound from 0 (linear).
pub const PROPOSED: &[GainSpec] = crate::ProposedGains::GAINS;

/// [`crate::BaselineGains`]: the same ranges as the proposed controller's shared gains.
pub const BASELINE: &[GainSpec] = crate::BaselineGains::GAINS;

/// [`crate::Se3Gains`]: about a decade either side of the gain rule's defaults.
pub const SE3: &[GainSpec] = crate::Se3Gains::GAINS;

/// [`crate::PidGains`]: the loop gains are tuned; the vehicle limits are not by default.
pub const PID: &[GainSpec] = crate::PidGains::GAINS;

/// [`crate::arm::JointPdGains`]: a decade either side of the defaults.
pub const JOINT_PD: &[GainSpec] = crate::arm::JointPdGains::GAINS;

/// [`crate::arm::ComputedTorqueGains`]: `ω_n` a decade either side, `ζ` 0.3–2.
pub const COMPUTED_TORQUE: &[GainSpec] = crate::arm::ComputedTorqueGains::GAINS;

/// The table of a native controller by its scenario name: a flight controller's
/// (`"proposed"`, `"baseline"`, `"se3"`, `"pid"`: [`crate::registry`]) or an arm
/// controller's (`"joint-pd"`, `"computed-torque"`: [`crate::arm::KINDS`]; the two lists
/// share no name), `None` for an unknown name.
pub fn gain_table(controller: &str) -> Option<&'static [GainSpec]> {
    crate::registry::kind(controller)
        .or_else(|| crate::arm::kind(controller))
        .map(|k| k.gains)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{ComputedTorqueGains, JointPdGains};
    use crate::catalogue::{Choice, Gains, Value};
    use crate::registry::KINDS;
    use crate::{BaselineGains, DerivativeForm, PidGains, ProposedGains, Se3Gains};

    /// The table against the struct's own `Default` through get-by-index, and each
    /// default within its search range.
    fn check<G: Gains>(table: &[GainSpec]) {
        assert_eq!(table, G::GAINS);
        let d = G::default();
        d.validate().unwrap();
        for (i, spec) in table.iter().enumerate() {
            assert!(spec.low < spec.high, "{}: empty range", spec.name);
            assert!(
                spec.scale == Scale::Linear || spec.low > 0.0,
                "{}: log range",
                spec.name
            );
            let value = d.get(i).unwrap();
            assert_eq!(value, spec.default, "{}: the default", spec.name);
            let values: Vec<f64> = match value {
                Value::Float(x) => vec![x],
                Value::Vector3(a) => a.to_vec(),
                Value::Switch(b) => {
                    assert!(!spec.tuned, "{}: a switch is not tuned", spec.name);
                    vec![f64::from(u8::from(b))]
                }
                Value::Choice(c) => {
                    assert!(!spec.tuned, "{}: a choice is not tuned", spec.name);
                    assert_eq!(spec.choices, DerivativeForm::NAMES);
                    assert!(c < spec.choices.len());
                    vec![]
                }
            };
            for x in values {
                assert!(
                    spec.low <= x && x <= spec.high,
                    "{}: default {x} outside [{}, {}]",
                    spec.name,
                    spec.low,
                    spec.high
                );
            }
        }
        assert_eq!(d.get(table.len()), None);
    }

    #[test]
    fn tables_are_the_catalogue_and_hold_the_defaults() {
        check::<ProposedGains>(PROPOSED);
        check::<BaselineGains>(BASELINE);
        check::<Se3Gains>(SE3);
        check::<PidGains>(PID);
        check::<JointPdGains>(JOINT_PD);
        check::<ComputedTorqueGains>(COMPUTED_TORQUE);
    }

    #[test]
    fn tables_by_name() {
        assert_eq!(gain_table("proposed"), Some(PROPOSED));
        assert_eq!(gain_table("baseline"), Some(BASELINE));
        assert_eq!(gain_table("se3"), Some(SE3));
        assert_eq!(gain_table("pid").map(<[GainSpec]>::len), Some(20));
        assert_eq!(gain_table("lqr"), None);
        assert_ne!(PROPOSED, BASELINE);
        for k in KINDS.iter().chain(crate::arm::KINDS) {
            assert_eq!(gain_table(k.name), Some(k.gains));
        }
        assert_eq!(gain_table("joint-pd"), Some(JOINT_PD));
        assert_eq!(gain_table("computed-torque"), Some(COMPUTED_TORQUE));
    }

    #[test]
    fn the_published_metadata_is_unchanged() {
        // What `gain_metadata` published before the catalogue (name, unit, kind, range,
        // scale, tuned), spot-checked gain by gain on every kind of entry.
        let row = |s: &GainSpec| {
            (
                s.name,
                s.unit,
                s.kind.name(),
                s.low,
                s.high,
                s.scale.name(),
                s.tuned,
            )
        };
        let published = [
            (
                &PROPOSED[0],
                ("lambda", "1/s", "vector3", 0.3, 30.0, "log", true),
            ),
            (
                &PROPOSED[9],
                ("rho_a", "N·m", "float", 0.0, 1.0, "linear", true),
            ),
            (
                &PROPOSED[12],
                ("derivative_form", "", "choice", 0.0, 1.0, "linear", false),
            ),
            (
                &PROPOSED[15],
                ("adaptive", "", "switch", 0.0, 1.0, "linear", false),
            ),
            (
                &SE3[2],
                ("k_r", "N·m/rad", "vector3", 2.0, 300.0, "log", true),
            ),
            (&PID[3], ("vel_d", "1", "vector3", 0.01, 1.0, "log", true)),
            (
                &PID[4],
                ("vel_i_max", "m/s²", "vector3", 0.2, 20.0, "log", false),
            ),
            (
                &PID[8],
                ("tilt_max", "rad", "float", 0.1, 1.5, "linear", false),
            ),
            (
                &PID[10],
                ("thrust_max", "1", "float", 1.1, 4.0, "linear", false),
            ),
            (
                &BASELINE[4],
                ("k_att", "N·m·s/rad", "vector3", 0.6, 60.0, "log", true),
            ),
        ];
        for (spec, want) in published {
            assert_eq!(row(spec), want, "{}", spec.name);
        }
        let tuned: usize = [PROPOSED, BASELINE, SE3, PID]
            .iter()
            .map(|t| t.iter().filter(|s| s.tuned).count())
            .sum();
        assert_eq!(tuned, 12 + 7 + 5 + 11);
    }

    #[test]
    fn names_are_the_ones_the_bindings_publish() {
        assert_eq!([Scale::Linear.name(), Scale::Log.name()], ["linear", "log"]);
        let kinds = [
            GainKind::Float,
            GainKind::Vector3,
            GainKind::Switch,
            GainKind::Choice,
        ];
        assert_eq!(
            kinds.map(GainKind::name),
            ["float", "vector3", "switch", "choice"]
        );
    }
}
