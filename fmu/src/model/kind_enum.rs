//! [`kind_enum!`]: the controller model's concrete enum over the kinds of a controller
//! registry, one variant per entry ([`super::controller::Ctrl`] from
//! [`uamkit_core::control::for_each_controller!`], [`super::controller::ArmCtrl`] from
//! [`uamkit_core::control::for_each_arm_controller!`]), so that the two are one code.

use uamkit_core::control::registry::ControllerKind;

/// Generates the enum `$Enum` (each variant the registry entry's controller, its doc the
/// entry's doc comment) and its methods: `as_dyn`, `as_dyn_mut`, `code`, `build` (the
/// kind selected by the `$param` parameter's code, its gains read from the instance's
/// values by `$read`), `internal_state` and `set_internal_state`.
///
/// The header names the enum with its attributes, the `kind` word of the docs, the
/// controller trait, the FMU parameter that selects the kind, the registry's `KINDS`, the
/// gains reader (`fn(&[f64]) -> Result<G, String>`) and the parameters of `build` with the
/// arguments they add to `Controller::new(gains, ...)`; then come the registry's entries.
macro_rules! kind_enum {
    // `Controller::new(gains, args...)` of one entry.
    (@new $ctrl:path, $gains:expr, ($($arg:expr),*)) => {
        <$ctrl>::new($gains $(, $arg)*)
    };
    (
        $(#[$enum_meta:meta])*
        enum $Enum:ident {
            kind: $kind:literal,
            trait: $Trait:ident,
            param: $param:literal,
            kinds: $kinds:expr,
            read: $read:path,
            build($($arg:ident: $arg_ty:ty),*) => new$args:tt $(,)?
        }
        $(
            $(#[doc = $doc:literal])*
            $variant:ident { name: $name:literal, code: $code:literal, label: $label:literal,
                gains: $gains:path, controller: $ctrl:path $(,)? },
        )*
    ) => {
        $(#[$enum_meta])*
        #[derive(Debug, Clone)]
        pub enum $Enum {
            $( $(#[doc = $doc])* $variant($ctrl), )*
        }

        impl $Enum {
            #[doc = concat!("The ", $kind, " through its interface.")]
            pub fn as_dyn(&self) -> &dyn $Trait {
                match self {
                    $( $Enum::$variant(c) => c, )*
                }
            }

            #[doc = concat!("The ", $kind, " through its interface, mutably.")]
            pub fn as_dyn_mut(&mut self) -> &mut dyn $Trait {
                match self {
                    $( $Enum::$variant(c) => c, )*
                }
            }

            #[doc = concat!("The value of the `", $param, "` parameter that selects this ", $kind, ".")]
            pub fn code(&self) -> u8 {
                match self {
                    $( $Enum::$variant(_) => $code, )*
                }
            }

            #[doc = concat!("The ", $kind, " selected by the `", $param, "` parameter (`code`), with its")]
            /// gains read from `values`.
            pub fn build(code: f64, values: &[f64], $($arg: $arg_ty),*) -> Result<$Enum, String> {
                $(
                    if code == f64::from($code) {
                        let g: $gains = $read(values)?;
                        return Ok($Enum::$variant(kind_enum!(@new $ctrl, g, $args)));
                    }
                )*
                Err($crate::model::kind_enum::unknown_code($param, code, $kinds))
            }

            #[doc = concat!("The ", $kind, "'s internal state (`", stringify!($Trait), "::save_state`).")]
            pub fn internal_state(&self) -> Vec<f64> {
                let c = self.as_dyn();
                let mut s = vec![0.0; c.state_len()];
                c.save_state(&mut s);
                s
            }

            #[doc = concat!("Restores [`", stringify!($Enum), "::internal_state`] (`", stringify!($Trait), "::restore_state`:")]
            /// exact length, finite values).
            pub fn set_internal_state(&mut self, s: &[f64]) -> Result<(), String> {
                self.as_dyn_mut()
                    .restore_state(s)
                    .map_err(|e| e.to_string())
            }
        }
    };
}

/// The error of a `param` value `code` that selects none of `kinds`: every accepted
/// `code = name`, the last after "or".
pub fn unknown_code(param: &str, code: f64, kinds: &[ControllerKind]) -> String {
    let known: Vec<String> = kinds
        .iter()
        .map(|k| format!("{} = {}", k.code, k.name))
        .collect();
    let (last, rest) = known.split_last().expect("a controller kind");
    let expected = if rest.is_empty() {
        last.clone()
    } else {
        format!("{} or {last}", rest.join(", "))
    };
    format!("invalid value for `{param}`: {code} (expected {expected})")
}

#[cfg(test)]
mod tests {
    use super::super::controller::{ArmCtrl, Ctrl};
    use uamkit_core::control::Nominal;
    use uamkit_core::math::Vec3;

    #[test]
    fn an_unknown_code_names_the_parameter_and_every_kind() {
        let nominal = Nominal {
            mass: 1.0,
            inertia: Vec3::new(0.1, 0.1, 0.2),
            gravity: 9.81,
        };
        let e = Ctrl::build(7.0, &[], nominal).unwrap_err();
        assert_eq!(
            e,
            "invalid value for `controller`: 7 (expected 1 = proposed, 2 = baseline, 3 = se3 or 4 = pid)"
        );
        let e = ArmCtrl::build(0.5, &[]).unwrap_err();
        assert_eq!(
            e,
            "invalid value for `arm_controller`: 0.5 (expected 1 = joint-pd or 2 = computed-torque)"
        );
    }
}
