//! [`config_enum!`]: the scenario-facing configuration enum of a controller registry,
//! one variant per registry entry ([`super::ControllerConfig`] from
//! [`uamkit_control::for_each_controller!`], [`super::ArmControllerConfig`] from
//! [`uamkit_control::for_each_arm_controller!`]), so that the two are one code.

/// Generates the enum `$Enum` (serde-tagged by `type`, each variant the registry entry's
/// gains struct, its doc the entry's doc comment) and its methods: `NAMES`, `from_name`,
/// `name`, `gains`, `validate` (the catalogue's rules, then the magnitude cap: the two
/// parts `validate_rules` and `check_magnitudes`), `build` and `build_validated`.
///
/// The header names the enum with its doc, the `kind` word of an unknown-name error, the
/// controller trait `build` returns, the dotted `field` prefix of `build`'s errors, the
/// `part` counted by `crate::checks::note` (if any) and the parameters of `build` with the
/// arguments they add to `Controller::new(gains, ...)`; then come the registry's entries.
macro_rules! config_enum {
    // `Controller::new(gains, args...)` of one entry.
    (@new $ctrl:path, $gains:expr, ($($arg:expr),*)) => {
        <$ctrl>::new($gains $(, $arg)*)
    };
    (
        $(#[doc = $enum_doc:literal])*
        enum $Enum:ident {
            kind: $kind:literal,
            builds: $Trait:ident,
            field: $field:path,
            $(part: $part:literal,)?
            build($($param:ident: $param_ty:ty),*) => new$args:tt $(,)?
        }
        $(
            $(#[doc = $doc:literal])*
            $variant:ident { name: $name:literal, code: $code:literal, label: $label:literal,
                gains: $gains:path, controller: $ctrl:path $(,)? },
        )*
    ) => {
        $(#[doc = $enum_doc])*
        #[derive(Debug, Clone, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[cfg_attr(feature = "serde", serde(tag = "type"))]
        pub enum $Enum {
            $(
                $(#[doc = $doc])*
                #[cfg_attr(feature = "serde", serde(rename = $name))]
                $variant($gains),
            )*
        }

        impl $Enum {
            #[doc = concat!("The accepted `type` names (the registry's of the ", $kind, "s).")]
            pub const NAMES: &'static [&'static str] = &[$($name),*];

            #[doc = concat!("Default configuration of the ", $kind, " called `name`.")]
            pub fn from_name(name: &str) -> crate::Result<Self> {
                match name {
                    $( $name => Ok($Enum::$variant(<$gains>::default())), )*
                    _ => Err(crate::Error::Unknown {
                        kind: $kind.into(),
                        name: name.into(),
                        known: Self::NAMES.join(", "),
                    }),
                }
            }

            /// The `type` name.
            pub fn name(&self) -> &'static str {
                match self {
                    $( $Enum::$variant(_) => $name, )*
                }
            }

            #[doc = concat!("The catalogue of the gains of this ", $kind, " type, in field order.")]
            pub fn gains(&self) -> &'static [GainSpec] {
                match self {
                    $( $Enum::$variant(_) => <$gains>::GAINS, )*
                }
            }

            /// Checks every gain with the catalogue's rules, then the magnitude cap
            /// ([`MAX_GAIN`](uamkit_control::catalogue::MAX_GAIN)); `field` is the dotted
            /// prefix used in error messages.
            pub fn validate(&self, field: &str) -> crate::Result<()> {
                self.validate_rules(field)?;
                self.check_magnitudes(field)
            }

            #[doc = concat!("[`", stringify!($Enum), "::validate`] in two parts, the rules of every gain then")]
            /// the magnitude cap of every gain (a scenario checks the cap after its
            /// other fields).
            pub(crate) fn validate_rules(&self, field: &str) -> crate::Result<()> {
                $(crate::checks::note($part);)?
                let r = match self {
                    $( $Enum::$variant(g) => Gains::validate(g), )*
                };
                r.map_err(|e| from_control(e, field))
            }

            #[doc = concat!("The magnitude cap part of [`", stringify!($Enum), "::validate`].")]
            pub(crate) fn check_magnitudes(&self, field: &str) -> crate::Result<()> {
                let r = match self {
                    $( $Enum::$variant(g) => Gains::check_magnitudes(g), )*
                };
                r.map_err(|e| from_control(e, field))
            }

            #[doc = concat!("Builds the ", $kind, " (validates first).")]
            pub fn build(&self, $($param: $param_ty),*) -> crate::Result<Box<dyn $Trait>> {
                self.validate($field)?;
                Ok(self.build_validated($($param),*))
            }

            #[doc = concat!("[`", stringify!($Enum), "::build`] of gains already validated (a run validates")]
            /// its scenario once).
            pub(crate) fn build_validated(&self, $($param: $param_ty),*) -> Box<dyn $Trait> {
                match self {
                    $( $Enum::$variant(g) => Box::new(config_enum!(@new $ctrl, g.clone(), $args)), )*
                }
            }
        }
    };
}
