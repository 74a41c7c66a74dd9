//! The controller catalogue: every gain of every controller declared once, by the
//! [`gains!`](crate::gains) macro, with its name, default, unit, doc, validity rule
//! (including the magnitude cap [`MAX_GAIN`]) and tuning range and scale.
//!
//! From one declaration come the gains struct (its fields, docs and serde/schemars
//! derives), its `Default`, its `validate()`, the `'static` table [`GainSpec`]s
//! (`GAINS`, the tuning metadata of [`crate::tuning`] and what the FMU and the bindings
//! read) and get/set by table index ([`Gains::get`], [`Gains::set`]). The registry of
//! controller kinds is [`crate::registry`]. No allocation: everything is `'static` data
//! or generated code.

use crate::{Error, Result};

/// The largest magnitude a controller gain may have: far above any useful gain (the
/// shipped ones are below 1e3), far below where the commands overflow `f64`.
pub const MAX_GAIN: f64 = 1e6;

/// What the magnitude cap accepts, in words (the `expected` of [`Error::GainTooLarge`]).
pub const MAX_GAIN_TEXT: &str = "a gain of magnitude <= 1e6 (larger gains overflow the commands)";

/// The validity rule of a real gain (per element of a vector). Every rule except
/// [`Rule::Any`] also requires a finite value of magnitude at most [`MAX_GAIN`], checked
/// after the rule itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Finite and `> 0`.
    Positive,
    /// Finite and `>= 0`.
    NonNegative,
    /// Finite, `> 0` and `< max`; `expected` words the whole range.
    PositiveBelow {
        /// The exclusive upper bound.
        max: f64,
        /// The accepted range in words, e.g. `a tilt in (0, π/2) rad`.
        expected: &'static str,
    },
    /// Finite and `> min`; `expected` words it.
    Above {
        /// The exclusive lower bound.
        min: f64,
        /// The accepted range in words.
        expected: &'static str,
    },
    /// No rule (switches and choices: every value of the type is valid).
    Any,
}

/// One end of an accepted range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The value.
    pub value: f64,
    /// Whether the value itself is excluded.
    pub exclusive: bool,
}

impl Rule {
    /// The lower end of the accepted range (`None` for [`Rule::Any`]).
    pub const fn min(self) -> Option<Bound> {
        match self {
            Rule::Positive | Rule::PositiveBelow { .. } => Some(Bound {
                value: 0.0,
                exclusive: true,
            }),
            Rule::NonNegative => Some(Bound {
                value: 0.0,
                exclusive: false,
            }),
            Rule::Above { min, .. } => Some(Bound {
                value: min,
                exclusive: true,
            }),
            Rule::Any => None,
        }
    }

    /// The upper end of the accepted range: the rule's own bound or the magnitude cap
    /// (`None` for [`Rule::Any`]).
    pub const fn max(self) -> Option<Bound> {
        match self {
            Rule::PositiveBelow { max, .. } if max <= MAX_GAIN => Some(Bound {
                value: max,
                exclusive: true,
            }),
            Rule::Any => None,
            _ => Some(Bound {
                value: MAX_GAIN,
                exclusive: false,
            }),
        }
    }

    /// Checks element `index` (`None` for a scalar) of the gain `field`: the rule, then
    /// the magnitude cap. The errors are the scenario's messages
    /// (``invalid value for `controller.rho1`: 0 (expected a finite number > 0)``).
    pub fn check(self, field: &'static str, index: Option<u8>, v: f64) -> Result<()> {
        self.check_rule(field, index, v)?;
        if self == Rule::Any {
            return Ok(());
        }
        check_magnitude(field, index, v)
    }

    /// Checks the rule alone (without the magnitude cap).
    pub fn check_rule(self, field: &'static str, index: Option<u8>, v: f64) -> Result<()> {
        let bad = |expected| Err(Error::invalid_gain(field, index, v, expected));
        match self {
            Rule::Positive if !(v.is_finite() && v > 0.0) => bad("a finite number > 0"),
            Rule::NonNegative if !(v.is_finite() && v >= 0.0) => bad("a finite number >= 0"),
            Rule::PositiveBelow { .. } if !(v.is_finite() && v > 0.0) => bad("a finite number > 0"),
            Rule::PositiveBelow { max, expected } if v >= max => bad(expected),
            Rule::Above { min, expected } if !(v.is_finite() && v > min) => bad(expected),
            _ => Ok(()),
        }
    }
}

/// Checks that element `index` of the gain `field` is at most [`MAX_GAIN`] in magnitude
/// ([`Error::GainTooLarge`] otherwise).
pub fn check_magnitude(field: &'static str, index: Option<u8>, v: f64) -> Result<()> {
    if crate::math::abs(v) > MAX_GAIN {
        return Err(Error::GainTooLarge {
            field,
            index,
            value: v,
        });
    }
    Ok(())
}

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

    /// Number of `f64` values (1 for a switch and a choice, 3 for a vector).
    pub const fn values(self) -> usize {
        match self {
            GainKind::Vector3 => 3,
            _ => 1,
        }
    }
}

/// The default search range and scale of a gain (`uamkit tune`, `docs/tuning.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tune {
    /// Lower end (per axis for a vector).
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// Search scale.
    pub scale: Scale,
    /// Searched by default.
    pub tuned: bool,
}

impl Tune {
    /// Searched by default over `[low, high]`, uniform in the logarithm.
    pub const fn log(low: f64, high: f64) -> Tune {
        Tune {
            low,
            high,
            scale: Scale::Log,
            tuned: true,
        }
    }

    /// Searched by default over `[low, high]`, uniform in the value.
    pub const fn linear(low: f64, high: f64) -> Tune {
        Tune {
            low,
            high,
            scale: Scale::Linear,
            tuned: true,
        }
    }

    /// The same range, not searched by default (vehicle limits).
    pub const fn fixed(self) -> Tune {
        Tune {
            tuned: false,
            ..self
        }
    }

    /// A switch or a choice: `[0, 1]`, linear, never tuned by default.
    pub const OPTION: Tune = Tune {
        low: 0.0,
        high: 1.0,
        scale: Scale::Linear,
        tuned: false,
    };
}

/// A gain's value, by its kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// [`GainKind::Float`].
    Float(f64),
    /// [`GainKind::Vector3`].
    Vector3([f64; 3]),
    /// [`GainKind::Switch`].
    Switch(bool),
    /// [`GainKind::Choice`]: the index into [`GainSpec::choices`].
    Choice(usize),
}

impl Value {
    /// The value's kind.
    pub const fn kind(&self) -> GainKind {
        match self {
            Value::Float(_) => GainKind::Float,
            Value::Vector3(_) => GainKind::Vector3,
            Value::Switch(_) => GainKind::Switch,
            Value::Choice(_) => GainKind::Choice,
        }
    }
}

/// One gain of a controller, as the catalogue declares it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSpec {
    /// The field name (`controller.NAME` in a scenario, the FMU variable's base name).
    pub name: &'static str,
    /// The field's doc comment, its lines joined by spaces.
    pub doc: &'static str,
    /// SI unit of the value (`"1"` for a dimensionless one; `""` for a switch, a choice
    /// and for the gains SPEC gives no unit: `ρ1`, `ε`, `ξ`, `ν`).
    pub unit: &'static str,
    /// Float, per-axis vector, switch or choice.
    pub kind: GainKind,
    /// The default value.
    pub default: Value,
    /// The validity rule (per element).
    pub rule: Rule,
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

impl GainSpec {
    /// Checks `v` against the gain's kind and rule; element errors name the element
    /// (`lambda[1]`). A value of the wrong kind or an unknown choice index is an
    /// [`Error::InvalidGain`] too.
    pub fn check(&self, v: &Value) -> Result<()> {
        match (*v, self.kind) {
            (Value::Float(x), GainKind::Float) => self.rule.check(self.name, None, x),
            (Value::Vector3(a), GainKind::Vector3) => {
                for (i, x) in a.iter().enumerate() {
                    self.rule.check(self.name, Some(i as u8), *x)?;
                }
                Ok(())
            }
            (Value::Switch(_), GainKind::Switch) => Ok(()),
            (Value::Choice(i), GainKind::Choice) if i < self.choices.len() => Ok(()),
            (Value::Choice(i), _) => Err(Error::invalid_gain(
                self.name,
                None,
                i as f64,
                "the index of one of its options",
            )),
            (_, kind) => Err(Error::invalid_gain(
                self.name,
                None,
                f64::NAN,
                match kind {
                    GainKind::Float => "a number",
                    GainKind::Vector3 => "three numbers",
                    GainKind::Switch => "true or false",
                    GainKind::Choice => "one of its options",
                },
            )),
        }
    }
}

/// A choice-valued gain type (e.g. [`crate::DerivativeForm`]): its options by index.
pub trait Choice: Sized + Copy {
    /// The options' serde names, by index.
    const NAMES: &'static [&'static str];
    /// The index of `self` into [`Choice::NAMES`].
    fn index(self) -> usize;
    /// The option at `index`, if any.
    fn from_index(index: usize) -> Option<Self>;
}

/// A gains struct generated by [`gains!`](crate::gains).
pub trait Gains: Clone + Default + PartialEq + core::fmt::Debug {
    /// The catalogue entries, in field order.
    const GAINS: &'static [GainSpec];
    /// Checks every gain's rule in field order; the first bad one is an error naming it.
    fn validate(&self) -> Result<()>;
    /// Checks every real gain against the magnitude cap [`MAX_GAIN`], in field order.
    fn check_magnitudes(&self) -> Result<()>;
    /// The whole catalogue rule: [`Gains::validate`], then [`Gains::check_magnitudes`]
    /// (what a scenario and the FMU accept).
    fn check(&self) -> Result<()> {
        self.validate()?;
        self.check_magnitudes()
    }
    /// The value of the gain at table index `i` (`None` past the end).
    fn get(&self, i: usize) -> Option<Value>;
    /// Sets the gain at table index `i` after checking the value's kind (not its rule:
    /// [`Gains::validate`] checks the whole struct).
    fn set(&mut self, i: usize, v: Value) -> Result<()>;
}

/// The catalogue entry called `name` of `table`, with its index.
pub fn find(table: &'static [GainSpec], name: &str) -> Option<(usize, &'static GainSpec)> {
    table.iter().enumerate().find(|(_, s)| s.name == name)
}

#[doc(hidden)]
pub mod __private {
    //! Helpers of the `gains!` expansion (not part of the API).
    use super::{Choice, Error, GainKind, Result, Rule, Value};

    /// A field's value as a [`Value`].
    pub trait AsValue: Sized {
        const KIND: GainKind;
        fn to_value(&self) -> Value;
        fn from_value(v: Value) -> Option<Self>;
        fn check_rule(&self, field: &'static str, rule: Rule) -> Result<()>;
        fn check_magnitude(&self, field: &'static str) -> Result<()>;
    }

    impl AsValue for f64 {
        const KIND: GainKind = GainKind::Float;
        fn to_value(&self) -> Value {
            Value::Float(*self)
        }
        fn from_value(v: Value) -> Option<Self> {
            match v {
                Value::Float(x) => Some(x),
                _ => None,
            }
        }
        #[inline]
        fn check_rule(&self, field: &'static str, rule: Rule) -> Result<()> {
            rule.check_rule(field, None, *self)
        }
        #[inline]
        fn check_magnitude(&self, field: &'static str) -> Result<()> {
            super::check_magnitude(field, None, *self)
        }
    }

    impl AsValue for [f64; 3] {
        const KIND: GainKind = GainKind::Vector3;
        fn to_value(&self) -> Value {
            Value::Vector3(*self)
        }
        fn from_value(v: Value) -> Option<Self> {
            match v {
                Value::Vector3(a) => Some(a),
                _ => None,
            }
        }
        #[inline]
        fn check_rule(&self, field: &'static str, rule: Rule) -> Result<()> {
            for (i, x) in self.iter().enumerate() {
                rule.check_rule(field, Some(i as u8), *x)?;
            }
            Ok(())
        }
        #[inline]
        fn check_magnitude(&self, field: &'static str) -> Result<()> {
            for (i, x) in self.iter().enumerate() {
                super::check_magnitude(field, Some(i as u8), *x)?;
            }
            Ok(())
        }
    }

    impl AsValue for bool {
        const KIND: GainKind = GainKind::Switch;
        fn to_value(&self) -> Value {
            Value::Switch(*self)
        }
        fn from_value(v: Value) -> Option<Self> {
            match v {
                Value::Switch(b) => Some(b),
                _ => None,
            }
        }
        fn check_rule(&self, _: &'static str, _: Rule) -> Result<()> {
            Ok(())
        }
        fn check_magnitude(&self, _: &'static str) -> Result<()> {
            Ok(())
        }
    }

    /// The choice wrapper of a [`Choice`] type (a separate impl per type would
    /// conflict with the ones above).
    #[derive(Debug)]
    pub struct ChoiceOf<T>(pub T);

    impl<T: Choice> ChoiceOf<T> {
        pub fn to_value(v: &T) -> Value {
            Value::Choice(v.index())
        }
        pub fn from_value(v: Value) -> Option<T> {
            match v {
                Value::Choice(i) => T::from_index(i),
                _ => None,
            }
        }
    }

    /// The default of a field as a [`Value`], in a `const` context.
    pub const fn float(x: f64) -> Value {
        Value::Float(x)
    }
    pub const fn vector3(a: [f64; 3]) -> Value {
        Value::Vector3(a)
    }
    pub const fn switch(b: bool) -> Value {
        Value::Switch(b)
    }

    /// The error of a [`super::Gains::set`] with a value of the wrong kind.
    pub fn wrong_kind(field: &'static str, v: Value) -> Error {
        let got = match v {
            Value::Float(x) => x,
            Value::Choice(i) => i as f64,
            _ => f64::NAN,
        };
        Error::invalid_gain(field, None, got, "a value of the gain's kind")
    }
}

/// Declares a gains struct and its catalogue entries, once.
///
/// ```ignore
/// gains! {
///     /// Gains of `MyController`.
///     pub struct MyGains {
///         /// `k_p`: position gain, 1/s.
///         k_p: float = 2.0, "1/s", Rule::Positive, Tune::log(0.2, 20.0);
///         /// Per-axis rate gains, N·m·s/rad.
///         k_d: vector = [1.0; 3], "N·m·s/rad", Rule::NonNegative, Tune::log(0.1, 10.0);
///         /// Feed-forward on.
///         feedforward: switch = true, "", Rule::Any, Tune::OPTION;
///         /// Step order of the dirty derivative.
///         derivative_form: (choice DerivativeForm) = DerivativeForm::OutputFirst, "",
///             Rule::Any, Tune::OPTION;
///     }
/// }
/// ```
///
/// Kinds: `float` (`f64`), `vector` (`[f64; 3]`), `switch` (`bool`) and
/// `(choice T)` (a [`Choice`] enum whose discriminants are its indices). The defaults
/// must be constant expressions. Generates the struct (serde: `default`,
/// `deny_unknown_fields`; schemars with the bounds of every rule), `Default`, the
/// inherent `validate()` and `GAINS`, and [`Gains`].
#[macro_export]
macro_rules! gains {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $kind:tt = $default:expr, $unit:literal, $rule:expr, $tune:expr;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
        #[cfg_attr(
            feature = "schemars",
            schemars(transform = $crate::catalogue::schema::bounds::<$name>)
        )]
        #[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
        pub struct $name {
            $(
                $(#[doc = $doc])*
                pub $field: $crate::__gain_type!($kind),
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $( $field: $default, )* }
            }
        }

        impl $name {
            /// The catalogue entries of the gains, in field order.
            pub const GAINS: &'static [$crate::catalogue::GainSpec] = &[
                $(
                    {
                        let tune: $crate::catalogue::Tune = $tune;
                        $crate::catalogue::GainSpec {
                            name: stringify!($field),
                            doc: concat!($($doc),*).trim_ascii(),
                            unit: $unit,
                            kind: $crate::__gain_kind!($kind),
                            default: $crate::__gain_value!($kind, $default),
                            rule: $rule,
                            low: tune.low,
                            high: tune.high,
                            scale: tune.scale,
                            tuned: tune.tuned,
                            choices: $crate::__gain_choices!($kind),
                        }
                    },
                )*
            ];

            /// Checks every gain's rule in field order; the first bad one is an
            /// [`crate::Error::InvalidGain`] naming it. (The magnitude cap is
            /// `check_magnitudes`; both: [`crate::catalogue::Gains::check`].)
            pub fn validate(&self) -> $crate::Result<()> {
                $( $crate::__gain_check!($kind, check_rule, self.$field, stringify!($field), $rule); )*
                Ok(())
            }

            /// Checks every real gain against the magnitude cap
            /// [`MAX_GAIN`](crate::catalogue::MAX_GAIN), in field order.
            pub fn check_magnitudes(&self) -> $crate::Result<()> {
                $( $crate::__gain_check!($kind, check_magnitude, self.$field, stringify!($field)); )*
                Ok(())
            }
        }

        impl $crate::catalogue::Gains for $name {
            const GAINS: &'static [$crate::catalogue::GainSpec] = $name::GAINS;

            fn validate(&self) -> $crate::Result<()> {
                $name::validate(self)
            }

            fn check_magnitudes(&self) -> $crate::Result<()> {
                $name::check_magnitudes(self)
            }

            fn get(&self, i: usize) -> Option<$crate::catalogue::Value> {
                let mut k = 0usize;
                $(
                    if i == k {
                        return Some($crate::__gain_to_value!($kind, self.$field));
                    }
                    k += 1;
                )*
                let _ = k;
                None
            }

            fn set(&mut self, i: usize, v: $crate::catalogue::Value) -> $crate::Result<()> {
                let mut k = 0usize;
                $(
                    if i == k {
                        return match $crate::__gain_from_value!($kind, v) {
                            Some(x) => {
                                self.$field = x;
                                Ok(())
                            }
                            None => Err($crate::catalogue::__private::wrong_kind(
                                stringify!($field),
                                v,
                            )),
                        };
                    }
                    k += 1;
                )*
                let _ = k;
                Err($crate::Error::invalid_gain(
                    "(index)",
                    None,
                    i as f64,
                    "an index into the gains table",
                ))
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_type {
    (float) => {
        f64
    };
    (vector) => {
        [f64; 3]
    };
    (switch) => {
        bool
    };
    ((choice $t:ty)) => {
        $t
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_kind {
    (float) => {
        $crate::catalogue::GainKind::Float
    };
    (vector) => {
        $crate::catalogue::GainKind::Vector3
    };
    (switch) => {
        $crate::catalogue::GainKind::Switch
    };
    ((choice $t:ty)) => {
        $crate::catalogue::GainKind::Choice
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_value {
    (float, $d:expr) => {
        $crate::catalogue::__private::float($d)
    };
    (vector, $d:expr) => {
        $crate::catalogue::__private::vector3($d)
    };
    (switch, $d:expr) => {
        $crate::catalogue::__private::switch($d)
    };
    ((choice $t:ty), $d:expr) => {
        $crate::catalogue::Value::Choice(($d) as usize)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_choices {
    ((choice $t:ty)) => {
        <$t as $crate::catalogue::Choice>::NAMES
    };
    ($other:tt) => {
        &[]
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_check {
    ((choice $t:ty), $method:ident, $v:expr, $($arg:expr),*) => {};
    ($kind:tt, $method:ident, $v:expr, $($arg:expr),*) => {
        $crate::catalogue::__private::AsValue::$method(&$v, $($arg),*)?
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_to_value {
    ((choice $t:ty), $v:expr) => {
        $crate::catalogue::__private::ChoiceOf::<$t>::to_value(&$v)
    };
    ($kind:tt, $v:expr) => {
        $crate::catalogue::__private::AsValue::to_value(&$v)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __gain_from_value {
    ((choice $t:ty), $v:expr) => {
        $crate::catalogue::__private::ChoiceOf::<$t>::from_value($v)
    };
    ($kind:tt, $v:expr) => {
        $crate::catalogue::__private::AsValue::from_value($v)
    };
}

#[cfg(feature = "schemars")]
pub mod schema {
    //! The bounds of the catalogue's rules in the JSON Schema of a gains struct.

    use super::{Bound, GainKind, Gains};

    /// Adds each gain's accepted range (`minimum`/`exclusiveMinimum`,
    /// `maximum`/`exclusiveMaximum`; on the `items` of a vector) to the schema of the
    /// gains struct `G` (a `schemars(transform)`).
    pub fn bounds<G: Gains>(schema: &mut schemars::Schema) {
        let Some(props) = schema.get_mut("properties").and_then(|p| p.as_object_mut()) else {
            return;
        };
        for spec in G::GAINS {
            let Some(prop) = props.get_mut(spec.name).and_then(|p| p.as_object_mut()) else {
                continue;
            };
            let target = match spec.kind {
                GainKind::Float => prop,
                GainKind::Vector3 => match prop.get_mut("items").and_then(|i| i.as_object_mut()) {
                    Some(items) => items,
                    None => continue,
                },
                GainKind::Switch | GainKind::Choice => continue,
            };
            let mut put = |b: Option<Bound>, inclusive: &str, exclusive: &str| {
                if let Some(b) = b {
                    let key = if b.exclusive { exclusive } else { inclusive };
                    target.insert(key.into(), b.value.into());
                }
            };
            put(spec.rule.min(), "minimum", "exclusiveMinimum");
            put(spec.rule.max(), "maximum", "exclusiveMaximum");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_word_their_bounds_and_check_the_cap_after_the_rule() {
        assert_eq!(
            Rule::Positive.min(),
            Some(Bound {
                value: 0.0,
                exclusive: true
            })
        );
        assert_eq!(
            Rule::NonNegative.max(),
            Some(Bound {
                value: MAX_GAIN,
                exclusive: false
            })
        );
        let tilt = Rule::PositiveBelow {
            max: 1.5,
            expected: "a tilt",
        };
        assert_eq!(
            tilt.max(),
            Some(Bound {
                value: 1.5,
                exclusive: true
            })
        );
        assert_eq!(Rule::Any.min(), None);
        let msg = |r: Rule, v: f64| r.check("g", None, v).unwrap_err().to_string();
        assert_eq!(
            msg(Rule::Positive, 0.0),
            "invalid value for `controller.g`: 0 (expected a finite number > 0)"
        );
        assert_eq!(
            msg(Rule::NonNegative, -2e6),
            "invalid value for `controller.g`: -2000000 (expected a finite number >= 0)"
        );
        assert_eq!(
            msg(Rule::NonNegative, 2e6),
            "invalid value for `controller.g`: 2e6 (expected a gain of magnitude <= 1e6 \
             (larger gains overflow the commands))"
        );
        assert_eq!(
            msg(tilt, 1.5),
            "invalid value for `controller.g`: 1.5 (expected a tilt)"
        );
        assert_eq!(
            msg(tilt, -1.0),
            "invalid value for `controller.g`: -1 (expected a finite number > 0)"
        );
        let above = Rule::Above {
            min: 1.0,
            expected: "> 1",
        };
        assert!(above.check("g", None, 1.0).is_err());
        assert!(above.check("g", None, MAX_GAIN).is_ok());
        assert!(Rule::Positive.check("g", None, MAX_GAIN).is_ok());
        assert!(Rule::Positive.check("g", None, f64::INFINITY).is_err());
        assert!(Rule::Any.check("g", None, f64::NAN).is_ok());
        assert_eq!(
            Rule::Positive
                .check("g", Some(2), 3e6)
                .unwrap_err()
                .to_string(),
            "invalid value for `controller.g[2]`: 3e6 (expected a gain of magnitude <= 1e6 \
             (larger gains overflow the commands))"
        );
    }
}
