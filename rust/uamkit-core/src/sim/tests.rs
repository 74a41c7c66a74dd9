//! Closed-loop tests of the simulator.

use super::*;
use crate::metrics::Summary;

fn short(name: &str, duration: f64) -> Scenario {
    let mut sc = Scenario::builtin(name).unwrap();
    sc.duration = duration;
    sc
}

#[test]
fn hover_holds_with_both_controllers() {
    for ctrl in ["proposed", "baseline"] {
        let sc = short("hover", 10.0).with_controller(ctrl).unwrap();
        let log = simulate(&sc).unwrap();
        assert_eq!(log.len(), 1001);
        let k = log.len() - 1;
        let x = Log::vec3(&log.x, k);
        assert!(
            (x - Vec3::new(0.0, 0.0, 1.0)).norm() < 0.02,
            "{ctrl}: {x:?}"
        );
        assert!(Log::vec3(&log.euler, k).norm() < 0.01, "{ctrl}");
    }
}

#[test]
fn paper_scenarios_finish_and_proposed_tracks() {
    for name in ["paper-position", "paper-attitude-s1", "paper-attitude-s2"] {
        for ctrl in ["proposed", "baseline"] {
            let sc = short(name, 10.0).with_controller(ctrl).unwrap();
            let log = simulate(&sc).unwrap_or_else(|e| panic!("{name}/{ctrl}: {e}"));
            assert_eq!(log.len(), 1001);
            let s = Summary::of(&log);
            assert!(
                s.position_rmse.iter().all(|v| v.is_finite() && *v < 1.0),
                "{name}/{ctrl}: {s:?}"
            );
        }
    }
}

#[test]
fn ablation_switches_change_the_result() {
    let base = short("paper-attitude-s1", 5.0);
    let full = Summary::of(&simulate(&base).unwrap()).attitude_rmse;
    for key in ["controller.filter", "controller.dob", "controller.adaptive"] {
        let sc = base.with_override(key, "false").unwrap();
        let r = Summary::of(&simulate(&sc).unwrap()).attitude_rmse;
        let d: f64 = (0..3).map(|i| (r[i] - full[i]).abs()).sum();
        assert!(d > 1e-6, "{key} had no effect: {r:?} vs {full:?}");
    }
}

#[test]
fn divergence_names_time_and_state() {
    // A destabilising (negative) DOB bound is rejected by validation ...
    let sc = short("hover", 2.0);
    assert!(sc.with_override("controller.rho_a", "-1").is_err());
    // ... while an absurd outer period makes the loop blow up: it must stop with an error.
    let mut sc = short("paper-attitude-s1", 10.0);
    sc.rates = crate::scenario::Rates {
        inner_dt: 0.02,
        outer_dt: 0.2,
        log_dt: 0.2,
    };
    match simulate(&sc) {
        Err(Error::Divergence { t, state, .. }) => assert!(t > 0.0 && !state.is_empty()),
        other => panic!("expected divergence, got {:?}", other.map(|l| l.len())),
    }
}

#[test]
fn record_inputs_has_one_row_per_inner_step() {
    let sc = short("paper-attitude-s1", 0.5);
    let log = simulate_opts(
        &sc,
        &SimOptions {
            record_inputs: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(log.inner_t.len(), 500);
    assert_eq!(log.inner_input.len(), 2000);
    // The logged row input is the first inner input of its interval.
    assert_eq!(log.thrust[1], log.inner_input[40]);
}

#[test]
fn batch_equals_sequential() {
    let scs: Vec<Scenario> = ["paper-attitude-s1", "paper-attitude-s2", "hover"]
        .iter()
        .map(|n| short(n, 1.0))
        .collect();
    let par = run_batch(&scs);
    for (sc, r) in scs.iter().zip(par) {
        assert_eq!(r.unwrap(), simulate(sc).unwrap());
    }
}
