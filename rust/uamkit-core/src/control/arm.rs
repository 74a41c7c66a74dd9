//! The scenario-facing arm controller (SPEC §11): [`ArmControllerConfig`] selects and
//! configures one of [`uamkit_control::arm`]'s controllers from data
//! (`[arm.controller] type = "joint-pd"`), generated from the arm registry
//! ([`uamkit_control::for_each_arm_controller!`]) as [`super::ControllerConfig`] is from
//! the flight registry.

use super::from_control;
pub use uamkit_control::arm::*;
use uamkit_control::{GainSpec, Gains};

/// [`config_enum!`] for the arm registry.
macro_rules! arm_controller_config {
    ($($entries:tt)*) => {
        config_enum! {
            /// An arm controller and its gains, as data (TOML `[arm.controller] type = "..."`).
            enum ArmControllerConfig {
                kind: "arm controller",
                builds: ArmController,
                field: FIELD_PREFIX,
                build() => new(),
            }
            $($entries)*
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
