//! Tuning metadata of the gains structs: per gain its unit, kind, documented default
//! search range and scale, and whether it is tuned by default (`uamkit tune`,
//! `docs/tuning.md`).
//!
//! One `const` table per gains struct ([`PROPOSED`], [`BASELINE`], [`SE3`], [`PID`]),
//! in the struct's field order; the names are the serde field names (the scenario's
//! `controller.*` keys). A per-axis vector ([`GainKind::Vector3`]) is searched per axis
//! (`lambda[0]`, `lambda[1]`, `lambda[2]`), each over the same range. Switches
//! ([`GainKind::Switch`]), choices ([`GainKind::Choice`]: the derivative form) and the
//! vehicle limits of [`PID`] are listed but not tuned by default. No allocation: the tables are `'static` data.

/// How a gain is searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// Uniform in the value (bounded quantities, ranges within one decade).
    Linear,
    /// Uniform in the logarithm (positive gains spanning decades); needs `low > 0`.
    Log,
}

impl Scale {
    /// `"linear"` or `"log"`.
    pub const fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
        }
    }
}

/// The shape of a gain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainKind {
    /// One real number.
    Float,
    /// Three real numbers, one per axis (W axes or body axes, see the field's docs).
    Vector3,
    /// An on/off switch (`low = 0`, `high = 1`; never tuned by default).
    Switch,
    /// One of the named options in [`GainSpec::choices`] (never tuned by default).
    Choice,
}

impl GainKind {
    /// `"float"`, `"vector3"`, `"switch"` or `"choice"`.
    pub const fn name(self) -> &'static str {
        match self {
            GainKind::Float => "float",
            GainKind::Vector3 => "vector3",
            GainKind::Switch => "switch",
            GainKind::Choice => "choice",
        }
    }
}

/// Tuning metadata of one gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSpec {
    /// The serde field name (`controller.NAME` in a scenario).
    pub name: &'static str,
    /// SI unit of the value (`"1"` for a dimensionless one; `""` for a switch and for
    /// the gains SPEC gives no unit: `ρ1`, `ε`, `ξ`, `ν`).
    pub unit: &'static str,
    /// Float, per-axis vector or switch.
    pub kind: GainKind,
    /// Lower end of the default search range (per axis for a vector).
    pub low: f64,
    /// Upper end of the default search range.
    pub high: f64,
    /// Search scale.
    pub scale: Scale,
    /// Searched by default (`false` for switches, choices and vehicle limits).
    pub tuned: bool,
    /// The options of a [`GainKind::Choice`] (their serde names; empty otherwise).
    pub choices: &'static [&'static str],
}

const fn g(
    name: &'static str,
    unit: &'static str,
    kind: GainKind,
    low: f64,
    high: f64,
) -> GainSpec {
    GainSpec {
        name,
        unit,
        kind,
        low,
        high,
        scale: Scale::Log,
        tuned: true,
        choices: &[],
    }
}

const fn fixed(mut s: GainSpec) -> GainSpec {
    s.tuned = false;
    s
}

const fn linear(mut s: GainSpec) -> GainSpec {
    s.scale = Scale::Linear;
    s
}

const fn switch(name: &'static str) -> GainSpec {
    GainSpec {
        name,
        unit: "",
        kind: GainKind::Switch,
        low: 0.0,
        high: 1.0,
        scale: Scale::Linear,
        tuned: false,
        choices: &[],
    }
}

/// The step order of the `Φ̇_r` dirty derivative ([`crate::DerivativeForm`]).
const DERIVATIVE_FORM: GainSpec = GainSpec {
    name: "derivative_form",
    unit: "",
    kind: GainKind::Choice,
    low: 0.0,
    high: 1.0,
    scale: Scale::Linear,
    tuned: false,
    choices: &["output-first", "advance-first"],
};

use GainKind::{Float, Vector3};

/// [`crate::ProposedGains`]: ranges one decade either side of the paper's gains, the
/// robust and DOB bounds from 0 (linear) where 0 is allowed.
pub const PROPOSED: &[GainSpec] = &[
    g("lambda", "1/s", Vector3, 0.3, 30.0),
    g("beta", "m/s²", Float, 0.05, 15.0),
    g("rho1", "", Float, 0.06, 6.0),
    g("epsilon", "", Float, 0.01, 1.0),
    g("k_angle", "1/s", Vector3, 0.6, 60.0),
    g("k_rate", "N·m·s/rad", Vector3, 0.6, 60.0),
    g("xi", "", Float, 0.002, 0.2),
    g("nu", "", Float, 0.001, 0.1),
    g("rho_l", "rad/s", Float, 0.0001, 0.01),
    linear(g("rho_a", "N·m", Float, 0.0, 1.0)),
    g("alpha", "s", Float, 0.002, 0.05),
    g("tau_d", "s", Float, 0.01, 0.25),
    DERIVATIVE_FORM,
    switch("filter"),
    switch("dob"),
    switch("adaptive"),
];

/// [`crate::BaselineGains`]: the same ranges as the proposed controller's shared gains.
pub const BASELINE: &[GainSpec] = &[
    g("lambda", "1/s", Vector3, 0.3, 30.0),
    g("rho1", "", Float, 0.06, 6.0),
    g("epsilon", "", Float, 0.01, 1.0),
    g("lambda_att", "1/s", Vector3, 0.6, 60.0),
    g("k_att", "N·m·s/rad", Vector3, 0.6, 60.0),
    g("xi", "", Float, 0.002, 0.2),
    g("tau_d", "s", Float, 0.01, 0.25),
    DERIVATIVE_FORM,
];

/// [`crate::Se3Gains`]: about a decade either side of the gain rule's defaults
/// (`k_x = 26.1`, `k_v = 17.4`, `k_R ≈ 19–33`, `k_Ω ≈ 1.3–2.2`).
pub const SE3: &[GainSpec] = &[
    g("k_x", "N/m", Float, 2.0, 200.0),
    g("k_v", "N·s/m", Float, 1.5, 150.0),
    g("k_r", "N·m/rad", Vector3, 2.0, 300.0),
    g("k_omega", "N·m·s/rad", Vector3, 0.1, 20.0),
    g("tau_d", "s", Float, 0.01, 0.25),
    DERIVATIVE_FORM,
    switch("rate_feedforward"),
];

/// [`crate::PidGains`]: the loop gains are tuned; the speed, tilt, thrust, rate and
/// integrator limits describe the vehicle and are not tuned by default.
pub const PID: &[GainSpec] = &[
    g("pos_p", "1/s", Vector3, 0.15, 15.0),
    g("vel_p", "1/s", Vector3, 0.4, 40.0),
    g("vel_i", "1/s²", Vector3, 0.2, 20.0),
    g("vel_d", "1", Vector3, 0.01, 1.0),
    fixed(g("vel_i_max", "m/s²", Vector3, 0.2, 20.0)),
    g("vel_d_tau", "s", Float, 0.005, 0.5),
    fixed(g("vel_max_xy", "m/s", Float, 0.5, 50.0)),
    fixed(g("vel_max_z", "m/s", Float, 0.2, 20.0)),
    fixed(linear(g("tilt_max", "rad", Float, 0.1, 1.5))),
    fixed(linear(g("thrust_min", "1", Float, 0.0, 0.9))),
    fixed(linear(g("thrust_max", "1", Float, 1.1, 4.0))),
    g("att_p", "1/s", Vector3, 1.0, 100.0),
    fixed(g("rate_max", "rad/s", Vector3, 0.4, 40.0)),
    g("rate_p", "1/s", Vector3, 4.0, 400.0),
    g("rate_i", "1/s²", Vector3, 40.0, 4000.0),
    g("rate_d", "1", Vector3, 0.01, 1.0),
    fixed(g("rate_i_max", "N·m", Vector3, 0.1, 10.0)),
    g("rate_d_tau", "s", Float, 0.0005, 0.05),
    g("tau_d", "s", Float, 0.01, 0.25),
    DERIVATIVE_FORM,
];

/// The table of a native controller by its scenario name (`"proposed"`, `"baseline"`,
/// `"se3"`, `"pid"`), `None` for an unknown name.
pub fn gain_table(controller: &str) -> Option<&'static [GainSpec]> {
    match controller {
        "proposed" => Some(PROPOSED),
        "baseline" => Some(BASELINE),
        "se3" => Some(SE3),
        "pid" => Some(PID),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BaselineGains, DerivativeForm, PidGains, ProposedGains, Se3Gains};

    /// A field's default as up to three numbers (a switch as 0/1).
    #[derive(Debug, Clone, Copy)]
    enum V {
        F(f64),
        A([f64; 3]),
        B(bool),
        C(DerivativeForm),
    }

    /// The serde name of a derivative form (as in a scenario).
    fn form_name(f: DerivativeForm) -> &'static str {
        match f {
            DerivativeForm::OutputFirst => "output-first",
            DerivativeForm::AdvanceFirst => "advance-first",
        }
    }

    fn check(table: &[GainSpec], fields: &[(&str, V)]) {
        let names: Vec<&str> = table.iter().map(|s| s.name).collect();
        let expected: Vec<&str> = fields.iter().map(|(n, _)| *n).collect();
        assert_eq!(
            names, expected,
            "the table lists exactly the struct's fields, in order"
        );
        for (spec, (_, value)) in table.iter().zip(fields) {
            assert!(spec.low < spec.high, "{}: empty range", spec.name);
            assert!(
                spec.scale == Scale::Linear || spec.low > 0.0,
                "{}: log range",
                spec.name
            );
            let values: Vec<f64> = match (*value, spec.kind) {
                (V::F(x), GainKind::Float) => vec![x],
                (V::A(a), GainKind::Vector3) => a.to_vec(),
                (V::B(b), GainKind::Switch) => {
                    assert!(
                        !spec.tuned,
                        "{}: a switch is not tuned by default",
                        spec.name
                    );
                    vec![f64::from(u8::from(b))]
                }
                (V::C(c), GainKind::Choice) => {
                    assert!(
                        !spec.tuned,
                        "{}: a choice is not tuned by default",
                        spec.name
                    );
                    let all = [DerivativeForm::OutputFirst, DerivativeForm::AdvanceFirst];
                    let names: Vec<&str> = all.into_iter().map(form_name).collect();
                    assert_eq!(
                        spec.choices,
                        names.as_slice(),
                        "{}: every option",
                        spec.name
                    );
                    assert!(spec.choices.contains(&form_name(c)));
                    vec![]
                }
                (v, k) => panic!("{}: kind {k:?} does not match the field {v:?}", spec.name),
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
    }

    // Each test destructures the struct without `..`: a new field fails to compile here
    // until the table lists it.
    #[test]
    fn proposed_table_matches_the_struct() {
        let ProposedGains {
            lambda,
            beta,
            rho1,
            epsilon,
            k_angle,
            k_rate,
            xi,
            nu,
            rho_l,
            rho_a,
            alpha,
            tau_d,
            derivative_form,
            filter,
            dob,
            adaptive,
        } = ProposedGains::default();
        check(
            PROPOSED,
            &[
                ("lambda", V::A(lambda)),
                ("beta", V::F(beta)),
                ("rho1", V::F(rho1)),
                ("epsilon", V::F(epsilon)),
                ("k_angle", V::A(k_angle)),
                ("k_rate", V::A(k_rate)),
                ("xi", V::F(xi)),
                ("nu", V::F(nu)),
                ("rho_l", V::F(rho_l)),
                ("rho_a", V::F(rho_a)),
                ("alpha", V::F(alpha)),
                ("tau_d", V::F(tau_d)),
                ("derivative_form", V::C(derivative_form)),
                ("filter", V::B(filter)),
                ("dob", V::B(dob)),
                ("adaptive", V::B(adaptive)),
            ],
        );
    }

    #[test]
    fn baseline_table_matches_the_struct() {
        let BaselineGains {
            lambda,
            rho1,
            epsilon,
            lambda_att,
            k_att,
            xi,
            tau_d,
            derivative_form,
        } = BaselineGains::default();
        check(
            BASELINE,
            &[
                ("lambda", V::A(lambda)),
                ("rho1", V::F(rho1)),
                ("epsilon", V::F(epsilon)),
                ("lambda_att", V::A(lambda_att)),
                ("k_att", V::A(k_att)),
                ("xi", V::F(xi)),
                ("tau_d", V::F(tau_d)),
                ("derivative_form", V::C(derivative_form)),
            ],
        );
    }

    #[test]
    fn se3_table_matches_the_struct() {
        let Se3Gains {
            k_x,
            k_v,
            k_r,
            k_omega,
            tau_d,
            derivative_form,
            rate_feedforward,
        } = Se3Gains::default();
        check(
            SE3,
            &[
                ("k_x", V::F(k_x)),
                ("k_v", V::F(k_v)),
                ("k_r", V::A(k_r)),
                ("k_omega", V::A(k_omega)),
                ("tau_d", V::F(tau_d)),
                ("derivative_form", V::C(derivative_form)),
                ("rate_feedforward", V::B(rate_feedforward)),
            ],
        );
    }

    #[test]
    fn pid_table_matches_the_struct() {
        let PidGains {
            pos_p,
            vel_p,
            vel_i,
            vel_d,
            vel_i_max,
            vel_d_tau,
            vel_max_xy,
            vel_max_z,
            tilt_max,
            thrust_min,
            thrust_max,
            att_p,
            rate_max,
            rate_p,
            rate_i,
            rate_d,
            rate_i_max,
            rate_d_tau,
            tau_d,
            derivative_form,
        } = PidGains::default();
        check(
            PID,
            &[
                ("pos_p", V::A(pos_p)),
                ("vel_p", V::A(vel_p)),
                ("vel_i", V::A(vel_i)),
                ("vel_d", V::A(vel_d)),
                ("vel_i_max", V::A(vel_i_max)),
                ("vel_d_tau", V::F(vel_d_tau)),
                ("vel_max_xy", V::F(vel_max_xy)),
                ("vel_max_z", V::F(vel_max_z)),
                ("tilt_max", V::F(tilt_max)),
                ("thrust_min", V::F(thrust_min)),
                ("thrust_max", V::F(thrust_max)),
                ("att_p", V::A(att_p)),
                ("rate_max", V::A(rate_max)),
                ("rate_p", V::A(rate_p)),
                ("rate_i", V::A(rate_i)),
                ("rate_d", V::A(rate_d)),
                ("rate_i_max", V::A(rate_i_max)),
                ("rate_d_tau", V::F(rate_d_tau)),
                ("tau_d", V::F(tau_d)),
                ("derivative_form", V::C(derivative_form)),
            ],
        );
    }

    #[test]
    fn tables_by_name() {
        assert_eq!(gain_table("proposed"), Some(PROPOSED));
        assert_eq!(gain_table("baseline"), Some(BASELINE));
        assert_eq!(gain_table("se3"), Some(SE3));
        assert_eq!(gain_table("pid").map(<[GainSpec]>::len), Some(20));
        assert_eq!(gain_table("lqr"), None);
        assert_ne!(PROPOSED, BASELINE);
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
