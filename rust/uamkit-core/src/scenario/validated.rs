//! A scenario that passed [`Scenario::validate`], so a run validates it once (issue 23).
//!
//! [`Scenario::validated`] checks every field and keeps the run's [`Schedule`]; the run's
//! parts are then built from it without checking the same fields again
//! ([`crate::sim::Setup::from_validated`], [`Validated::controller`],
//! [`crate::sim::Parts::run_validated`]). The public constructors of the parts
//! (`Plant::new`, `Actuators::new`, `TrajectoryConfig::build`, …) keep validating for
//! direct users.
//!
//! ```
//! use uamkit_core::scenario::Scenario;
//! let mut sc = Scenario::builtin("hover").unwrap();
//! sc.duration = 0.5;
//! let v = sc.validated().unwrap();
//! assert_eq!(v.schedule().outer_steps, 50);
//! sc.rates.outer_dt = 0.0015;
//! assert_eq!(sc.validated().unwrap_err(), sc.validate().unwrap_err());
//! ```

use super::Scenario;
use crate::clock::schedule::Schedule;
use crate::control::{Controller, Nominal};
use crate::sensors::SensorSpec;
use crate::Result;

/// A borrowed scenario that passed [`Scenario::validate`], with its schedule. Only
/// [`Scenario::validated`] makes one.
#[derive(Debug, Clone, Copy)]
pub struct Validated<'a> {
    scenario: &'a Scenario,
    schedule: Schedule,
}

impl Scenario {
    /// Checks every field (as [`Scenario::validate`], the same errors in the same order)
    /// and returns the scenario as validated, with its run's schedule.
    pub fn validated(&self) -> Result<Validated<'_>> {
        let schedule = self.check()?;
        Ok(Validated {
            scenario: self,
            schedule,
        })
    }
}

impl<'a> Validated<'a> {
    /// The scenario.
    pub fn scenario(&self) -> &'a Scenario {
        self.scenario
    }

    /// The run's tick counts (from the validated rates and duration).
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The scenario's controller for `nominal`, without validating its gains again.
    pub fn controller(&self, nominal: &Nominal) -> Box<dyn Controller> {
        self.scenario.controller.build_validated(nominal)
    }

    /// Whether `spec` is this scenario's (validated) sensor spec: the sensors of parts
    /// built from it, which need no second check.
    pub(crate) fn vouches_for(&self, spec: &SensorSpec) -> bool {
        self.scenario
            .sensors
            .as_ref()
            .is_some_and(|c| c.resolve() == *spec)
    }
}

#[cfg(test)]
mod tests {
    use crate::checks;
    use crate::scenario::Scenario;

    /// The parts a scenario's validation covers, each counted by [`checks::note`].
    const PARTS: [&str; 9] = [
        "rates",
        "plant",
        "actuators",
        "arm",
        "payload",
        "disturbance",
        "trajectory",
        "sensors",
        "controller",
    ];

    /// How often each of [`PARTS`] was validated since the last [`checks::take`].
    fn counts() -> Vec<(&'static str, usize)> {
        let seen = checks::take();
        PARTS
            .iter()
            .map(|p| (*p, seen.iter().filter(|s| *s == p).count()))
            .collect()
    }

    fn once() -> Vec<(&'static str, usize)> {
        PARTS.iter().map(|p| (*p, 1)).collect()
    }

    /// Every part present: wind, rotors, sensors; short.
    fn full() -> Scenario {
        let mut sc = Scenario::builtin("gusty-circle")
            .unwrap()
            .with_override("plant.actuators.type", "\"rotors\"")
            .unwrap();
        sc.sensors = Scenario::builtin("paper-attitude-s1-mocap")
            .unwrap()
            .sensors;
        assert!(sc.sensors.is_some() && sc.disturbance.wind.is_some());
        sc.duration = 0.1;
        sc
    }

    #[test]
    fn a_run_validates_each_part_of_its_scenario_once() {
        let sc = full();
        checks::take();
        sc.validate().unwrap();
        assert_eq!(counts(), once(), "Scenario::validate itself");
        crate::sim::simulate(&sc).unwrap();
        assert_eq!(counts(), once(), "sim::simulate");
        let mut log = crate::sim::Log::default();
        crate::sim::simulate_into(&sc, None, &Default::default(), &mut log).unwrap();
        assert_eq!(counts(), once(), "sim::simulate_into");
        crate::sim::Setup::new(&sc).unwrap();
        assert_eq!(counts(), once(), "sim::Setup::new");
    }

    #[test]
    fn the_public_constructors_still_validate() {
        let sc = full();
        checks::take();
        crate::plant::Plant::new(&sc.plant, &sc.arm, &sc.payload).unwrap();
        crate::plant::Actuators::new(&sc.plant.actuators).unwrap();
        sc.disturbance.build_for(sc.duration).unwrap();
        sc.trajectory.build().unwrap();
        let seen = checks::take();
        for part in [
            "plant",
            "payload",
            "arm",
            "actuators",
            "disturbance",
            "trajectory",
        ] {
            assert!(seen.contains(&part), "{part} not validated: {seen:?}");
        }
        // And a bad field is still refused by them, word for word as by the scenario.
        let mut bad = sc.clone();
        bad.plant.body_mass = -1.0;
        let e = crate::plant::Plant::new(&bad.plant, &bad.arm, &bad.payload).unwrap_err();
        assert_eq!(e, bad.validate().unwrap_err());
        assert_eq!(e, crate::sim::Setup::new(&bad).unwrap_err());
    }
}
