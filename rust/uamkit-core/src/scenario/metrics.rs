//! The `[metrics]` table of a scenario (SPEC §6b): the window the study metrics are
//! evaluated over.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The `[metrics]` table: where the metrics of a run start. Absent, or `from = 0`,
/// every metric is over the whole run (the paper's metrics).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// Start `T0` of the metric window, s, in [0, duration): every RMSE, maximum and
    /// effort metric, the chatter and the saturation are over the rows (inner steps)
    /// with `t ≥ T0` only, so that a study can exclude the start-up transient; the
    /// settling times stay measured from `t = 0`.
    pub from: f64,
}

impl MetricsConfig {
    /// Whether this is the default window (the whole run): then a scenario's TOML
    /// leaves the table out, as before it existed.
    pub fn is_default(&self) -> bool {
        self.from == 0.0
    }

    /// Checks the window against the run's `duration` (s); the error names
    /// `{field}.from`, the value and the accepted range.
    pub fn validate(&self, field: &str, duration: f64) -> Result<()> {
        if !(self.from.is_finite() && self.from >= 0.0 && self.from < duration) {
            return Err(Error::invalid(
                format!("{field}.from"),
                self.from,
                format!("a time in [0, {duration}) s (before the end of the run)"),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn the_window_is_checked_against_the_duration() {
        let ok = |from: f64| MetricsConfig { from }.validate("metrics", 50.0);
        assert!(ok(0.0).is_ok() && ok(5.0).is_ok() && ok(49.99).is_ok());
        for bad in [50.0, 60.0, -0.5, f64::NAN, f64::INFINITY] {
            let e = ok(bad).unwrap_err().to_string();
            assert!(e.contains("metrics.from"), "{e}");
            assert!(
                e.contains("a time in [0, 50) s (before the end of the run)"),
                "{e}"
            );
        }
    }

    #[test]
    fn a_scenario_reads_writes_and_overrides_the_window() {
        let sc = Scenario::builtin("hover").unwrap();
        assert_eq!(sc.metrics, MetricsConfig::default());
        // The default window writes no table: every shipped scenario's TOML as before.
        assert!(!sc.to_toml().contains("[metrics]"));
        let w = sc.with_override("metrics.from", "1.5").unwrap();
        assert_eq!(w.metrics.from, 1.5);
        assert!(w.to_toml().contains("[metrics]"));
        assert_eq!(Scenario::from_toml(&w.to_toml()).unwrap(), w);
        let e = sc
            .with_override("metrics.from", "1e9")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("metrics.from") && e.contains("1000000000"),
            "{e}"
        );
        let e = sc.with_override("metrics.to", "1").unwrap_err().to_string();
        assert!(e.contains("metrics.to"), "{e}");
        let text = format!("{}\n[metrics]\nfrom = -1.0\n", sc.to_toml());
        let e = Scenario::from_toml(&text).unwrap_err().to_string();
        assert!(e.contains("metrics.from") && e.contains("-1"), "{e}");
    }
}
