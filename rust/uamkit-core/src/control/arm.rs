//! The scenario-facing arm controller (SPEC §11): [`ArmControllerConfig`] selects and
//! configures one of [`uamkit_control::arm`]'s controllers from data
//! (`[arm.controller] type = "joint-pd"`), generated from the arm registry
//! ([`uamkit_control::for_each_arm_controller!`]) as [`super::ControllerConfig`] is from
//! the flight registry.

use super::from_control;
pub use uamkit_control::arm::*;
use uamkit_control::{GainSpec, Gains};

macro_rules! arm_controller_config {
    ($(
        $(#[doc = $doc:literal])*
        $variant:ident {
            name: $name:literal,
            code: $code:literal,
            label: $label:literal,
            gains: $gains:path,
            controller: $ctrl:path $(,)?
        },
    )*) => {
        /// An arm controller and its gains, as data (TOML `[arm.controller] type = "..."`).
        #[derive(Debug, Clone, PartialEq)]
        #[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
        #[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
        #[cfg_attr(feature = "serde", serde(tag = "type"))]
        pub enum ArmControllerConfig {
            $(
                $(#[doc = $doc])*
                #[cfg_attr(feature = "serde", serde(rename = $name))]
                $variant($gains),
            )*
        }

        impl ArmControllerConfig {
            /// The accepted `type` names (the arm registry's).
            pub const NAMES: &'static [&'static str] = &[$($name),*];

            /// Default configuration of the arm controller called `name`.
            pub fn from_name(name: &str) -> crate::Result<Self> {
                match name {
                    $( $name => Ok(ArmControllerConfig::$variant(<$gains>::default())), )*
                    _ => Err(crate::Error::Unknown {
                        kind: "arm controller".into(),
                        name: name.into(),
                        known: Self::NAMES.join(", "),
                    }),
                }
            }

            /// The `type` name.
            pub fn name(&self) -> &'static str {
                match self {
                    $( ArmControllerConfig::$variant(_) => $name, )*
                }
            }

            /// The catalogue of the gains of this arm-controller type, in field order.
            pub fn gains(&self) -> &'static [GainSpec] {
                match self {
                    $( ArmControllerConfig::$variant(_) => <$gains>::GAINS, )*
                }
            }

            /// Checks every gain with the catalogue's rules and the magnitude cap; `field`
            /// is the dotted prefix of the messages (`arm.controller`).
            pub fn validate(&self, field: &str) -> crate::Result<()> {
                let r = match self {
                    $( ArmControllerConfig::$variant(g) => Gains::check(g), )*
                };
                r.map_err(|e| from_control(e, field))
            }

            /// Builds the arm controller (validates first).
            pub fn build(&self) -> crate::Result<Box<dyn ArmController>> {
                self.validate(FIELD_PREFIX)?;
                Ok(self.build_validated())
            }

            /// [`ArmControllerConfig::build`] of gains already validated (the arm
            /// controller of a validated scenario).
            pub(crate) fn build_validated(&self) -> Box<dyn ArmController> {
                match self {
                    $( ArmControllerConfig::$variant(g) => Box::new(<$ctrl>::new(g.clone())), )*
                }
            }
        }
    };
}

uamkit_control::for_each_arm_controller!(arm_controller_config);

impl Default for ArmControllerConfig {
    /// `joint-pd` with its default gains (SPEC §11).
    fn default() -> Self {
        ArmControllerConfig::JointPd(JointPdGains::default())
    }
}

impl ArmControllerConfig {
    /// Whether this is the default (it is then left out of a written scenario).
    pub fn is_default(&self) -> bool {
        *self == ArmControllerConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_registry_entry_is_a_config_with_its_name() {
        assert_eq!(ArmControllerConfig::NAMES, &["joint-pd", "computed-torque"]);
        for name in ArmControllerConfig::NAMES {
            let c = ArmControllerConfig::from_name(name).unwrap();
            assert_eq!(c.name(), *name);
            assert!(!c.gains().is_empty());
            c.build().unwrap();
        }
        let e = ArmControllerConfig::from_name("pd")
            .unwrap_err()
            .to_string();
        assert!(e.contains("joint-pd, computed-torque"), "{e}");
        assert_eq!(ArmControllerConfig::default().name(), "joint-pd");
    }

    #[test]
    fn a_bad_gain_is_named_under_arm_controller() {
        let c = ArmControllerConfig::JointPd(JointPdGains {
            k_p: -1.0,
            ..JointPdGains::default()
        });
        let e = c.validate(FIELD_PREFIX).unwrap_err().to_string();
        assert!(e.contains("arm.controller.k_p"), "{e}");
        assert!(c.build().is_err());
    }
}
