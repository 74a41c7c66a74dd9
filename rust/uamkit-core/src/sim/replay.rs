//! Replaying recorded plant inputs open loop: the scenario's plant and disturbances
//! driven by a given input history, through the one [`Stepper`], with RK4 (the closed
//! loop's own steps when the intervals are its inner steps) or the adaptive
//! Dormand–Prince 5(4) integrator (a reference flow for accuracy studies, e.g. what a
//! Model Exchange master's integrator is compared with).

use super::{Setup, Stepper};
use crate::integrate::{DormandPrince, Stats};
use crate::math::Vec3;
use crate::plant::{Input, State, StateBounds};
use crate::scenario::Validated;
use crate::{Error, Result};

/// How a replay integrates each input interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integration {
    /// One RK4 step per interval, split at the events ([`Stepper::step`]).
    Rk4,
    /// Adaptive Dormand–Prince 5(4) per interval, split at the events
    /// ([`Stepper::step_adaptive`]).
    Adaptive(DormandPrince),
}

/// The input history of times `t` (s) and flat inputs `u` (`[f, τx, τy, τz]` per time, N
/// and N·m, e.g. a log's `inner_t` and `inner_input`). Errors unless `u` has 4 entries
/// per time.
pub fn history(t: &[f64], u: &[f64]) -> Result<Vec<(f64, Input)>> {
    if u.len() != 4 * t.len() {
        return Err(Error::invalid(
            "u",
            format!("{} entries", u.len()),
            format!(
                "4 per time ({} times: [f, tau_x, tau_y, tau_z] each)",
                t.len()
            ),
        ));
    }
    let input = |u: &[f64]| Input {
        thrust: u[0],
        torque: Vec3::new(u[1], u[2], u[3]),
    };
    Ok(t.iter()
        .zip(u.chunks_exact(4))
        .map(|(t, u)| (*t, input(u)))
        .collect())
}

/// Replays `inputs` through the plant of `v` from its initial state: `inputs[k] =
/// (t_k, u_k)` holds the plant input `u_k` (thrust N, body torques N·m, after the
/// actuators) on `[t_k, t_{k+1})`, the last one until `t_end` (s); the scenario's
/// disturbances act as in the closed loop. Returns the state at every `t_k` and at
/// `t_end` (`inputs.len() + 1` states) and the adaptive counters (zero for RK4).
///
/// Refused: no inputs, times not finite or not increasing, `t_end` not after the last
/// time, tolerances not finite and positive, an ideal-attitude plant (its attitude is an output of the closed loop's
/// controller, not a plant input) and a torque-actuated arm (its joint torques are not
/// in `inputs`).
pub fn replay(
    v: &Validated<'_>,
    inputs: &[(f64, Input)],
    t_end: f64,
    how: Integration,
    bounds: StateBounds,
) -> Result<(Vec<State>, Stats)> {
    let sc = v.scenario();
    if sc.plant.ideal_attitude {
        return Err(Error::invalid(
            "plant.ideal_attitude",
            true,
            "false for a replay (the ideal attitude is the controller's output)",
        ));
    }
    let Some(&(t0, _)) = inputs.first() else {
        return Err(Error::invalid("t", "[]", "at least one input time"));
    };
    for (k, w) in inputs.windows(2).enumerate() {
        if !w[1].0.is_finite() || w[1].0 <= w[0].0 {
            return Err(Error::invalid(
                format!("t[{}]", k + 1),
                w[1].0,
                format!("a finite time after t[{k}] = {}", w[0].0),
            ));
        }
    }
    let last = inputs[inputs.len() - 1].0;
    if !t0.is_finite() {
        return Err(Error::invalid("t[0]", t0, "a finite time"));
    }
    if !t_end.is_finite() || t_end <= last {
        return Err(Error::invalid(
            "t_end",
            t_end,
            format!("a finite time after the last input time {last}"),
        ));
    }
    if let Integration::Adaptive(dp) = &how {
        for (field, value) in [("rtol", dp.rtol), ("atol", dp.atol)] {
            if !value.is_finite() || value <= 0.0 {
                return Err(Error::invalid(field, value, "a finite tolerance > 0"));
            }
        }
    }
    let Setup {
        plant,
        mut disturbance,
        initial,
        ..
    } = Setup::from_validated(v)?;
    let events = disturbance.breakpoints();
    let mut stepper = Stepper::new(plant, initial, events, t0, t_end, bounds)?;
    if stepper.actuated() {
        return Err(Error::invalid(
            "arm.actuation",
            "\"torque\"",
            "\"prescribed\" for a replay (the joint torques are not among the inputs)",
        ));
    }
    let mut states = Vec::with_capacity(inputs.len() + 1);
    let mut stats = Stats::default();
    states.push(*stepper.state());
    for (k, (t, u)) in inputs.iter().enumerate() {
        let t1 = inputs.get(k + 1).map_or(t_end, |next| next.0);
        match &how {
            Integration::Rk4 => stepper.step(*t, t1, u, &mut disturbance)?,
            Integration::Adaptive(dp) => {
                stats += stepper.step_adaptive(*t, t1, u, &mut disturbance, dp)?;
            }
        }
        states.push(*stepper.state());
    }
    Ok((states, stats))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;
    use crate::scenario::Scenario;
    use crate::sim::{simulate_opts, Log, SimOptions};

    fn scenario(name: &str, duration: f64) -> Scenario {
        let mut sc = Scenario::builtin(name).unwrap();
        sc.duration = duration;
        sc
    }

    /// The closed loop's log with its inner inputs, and those inputs as a history.
    fn recorded(sc: &Scenario) -> (Vec<(f64, Input)>, Log) {
        let opts = SimOptions {
            record_inputs: true,
            ..SimOptions::default()
        };
        let log = simulate_opts(sc, &opts).unwrap();
        let inputs = log
            .inner_t
            .iter()
            .zip(log.inner_input.chunks_exact(4))
            .map(|(t, u)| {
                let torque = Vec3::new(u[1], u[2], u[3]);
                (
                    *t,
                    Input {
                        thrust: u[0],
                        torque,
                    },
                )
            })
            .collect();
        (inputs, log)
    }

    #[test]
    fn an_rk4_replay_of_the_inner_steps_is_the_closed_loop_bit_for_bit() {
        let sc = scenario("paper-attitude-s1", 3.0);
        let (inputs, log) = recorded(&sc);
        let v = sc.validated().unwrap();
        let (states, stats) = replay(
            &v,
            &inputs,
            sc.duration,
            Integration::Rk4,
            StateBounds::default(),
        )
        .unwrap();
        assert_eq!(stats, Stats::default());
        assert_eq!(states.len(), inputs.len() + 1);
        let per_log = inputs.len() / (log.t.len() - 1);
        assert_eq!(per_log, 10); // 1 kHz inner steps, 100 Hz log rows
        for (i, (x, q)) in log.x.chunks_exact(3).zip(log.q.chunks_exact(4)).enumerate() {
            let s = &states[i * per_log];
            assert_eq!(s.x.as_slice(), x, "row {i}");
            let q_s = s.q.quaternion();
            assert_eq!([q_s.w, q_s.i, q_s.j, q_s.k], q, "row {i}");
        }
    }

    #[test]
    fn an_adaptive_replay_differs_from_rk4_by_rk4_s_small_error() {
        let sc = scenario("paper-attitude-s1", 2.0);
        let (inputs, _) = recorded(&sc);
        let v = sc.validated().unwrap();
        let b = StateBounds::default();
        let (rk4, _) = replay(&v, &inputs, sc.duration, Integration::Rk4, b).unwrap();
        let dp = DormandPrince {
            rtol: 1e-12,
            atol: 1e-14,
            ..DormandPrince::default()
        };
        let (exact, stats) =
            replay(&v, &inputs, sc.duration, Integration::Adaptive(dp), b).unwrap();
        assert!(stats.accepted >= inputs.len() && stats.evaluations > 6 * stats.accepted);
        let e = (rk4.last().unwrap().x - exact.last().unwrap().x).norm();
        // RK4 at 1 ms: a local error of O(h^5) per step, far below a millimetre, not zero
        println!("|X_rk4 - X_dp| at {} s: {e:.3e} m", sc.duration);
        assert!(e > 0.0 && e < 1e-9, "{e}");
    }

    #[test]
    fn bad_input_histories_are_refused_by_field() {
        let sc = scenario("hover", 1.0);
        let v = sc.validated().unwrap();
        let u = Input::default();
        let b = StateBounds::default();
        type Case = (Vec<(f64, Input)>, f64, &'static str);
        let cases: [Case; 4] = [
            (vec![], 1.0, "invalid value for `t`: [] (expected at least one input time)"),
            (
                vec![(0.0, u), (0.5, u), (0.5, u)],
                1.0,
                "invalid value for `t[2]`: 0.5 (expected a finite time after t[1] = 0.5)",
            ),
            (
                vec![(0.0, u), (0.5, u)],
                0.5,
                "invalid value for `t_end`: 0.5 (expected a finite time after the last input time 0.5)",
            ),
            (
                vec![(f64::NAN, u)],
                1.0,
                "invalid value for `t[0]`: NaN (expected a finite time)",
            ),
        ];
        for (inputs, t_end, message) in cases {
            let e = replay(&v, &inputs, t_end, Integration::Rk4, b).unwrap_err();
            assert_eq!(e.to_string(), message);
        }
        let dp = DormandPrince {
            atol: 0.0,
            ..DormandPrince::default()
        };
        let e = replay(&v, &[(0.0, u)], 1.0, Integration::Adaptive(dp), b).unwrap_err();
        let message = "invalid value for `atol`: 0 (expected a finite tolerance > 0)";
        assert_eq!(e.to_string(), message);
        let mut ideal = scenario("hover", 1.0);
        ideal.plant.ideal_attitude = true;
        let e = replay(
            &ideal.validated().unwrap(),
            &[(0.0, u)],
            1.0,
            Integration::Rk4,
            b,
        );
        assert!(e
            .unwrap_err()
            .to_string()
            .starts_with("invalid value for `plant.ideal_attitude`: true"));
        let e = history(&[0.0, 1.0], &[0.0; 7]).unwrap_err().to_string();
        let message = "invalid value for `u`: 7 entries (expected 4 per time (2 times: \
                       [f, tau_x, tau_y, tau_z] each))";
        assert_eq!(e, message);
    }
}
