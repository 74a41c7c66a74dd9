//! Closed-loop tests of the simulator.

use super::*;
use crate::metrics::Summary;
use crate::Error;

fn short(name: &str, duration: f64) -> Scenario {
    let mut sc = Scenario::builtin(name).unwrap();
    sc.duration = duration;
    sc
}

/// The closed loop of `sc`'s own parts and controller through the generic path.
fn fly<R: Reference, L: LoadModel>(parts: Parts<R, L>, sc: &Scenario) -> Log {
    let mut ctrl = sc.controller.build(&parts.nominal).unwrap();
    parts
        .run(
            ctrl.as_mut(),
            &sc.rates,
            sc.duration,
            &SimOptions::default(),
        )
        .unwrap()
}

#[test]
fn hover_holds_with_every_controller() {
    // Starts 1 m below the hover point. (controller, final position error, final tilt,
    // largest error after 5 s; m, rad, m): the standard controllers settle within 5 s.
    for (ctrl, pos, level, settled) in [
        ("proposed", 0.02, 0.01, f64::INFINITY),
        ("baseline", 0.02, 0.01, f64::INFINITY),
        ("se3", 1e-3, 1e-3, 0.02),
        ("pid", 1e-3, 1e-3, 0.02),
    ] {
        let sc = short("hover", 10.0).with_controller(ctrl).unwrap();
        let log = simulate(&sc).unwrap();
        assert_eq!(log.len(), 1001);
        assert!(max_error_after(&log, 5.0) < settled, "{ctrl}");
        let k = log.len() - 1;
        let x = Log::vec3(&log.x, k);
        assert!((x - Vec3::new(0.0, 0.0, 1.0)).norm() < pos, "{ctrl}: {x:?}");
        assert!(Log::vec3(&log.euler, k).norm() < level, "{ctrl}");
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
        Err(Error::Divergence { t, variable, .. }) => assert!(t > 0.0 && !variable.is_empty()),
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
#[cfg(feature = "parallel")] // `run_batch` runs on rayon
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

/// Largest `|X - X_d|` over the rows with `t >= t0`, m.
fn max_error_after(log: &Log, t0: f64) -> f64 {
    (0..log.len())
        .filter(|&k| log.t[k] >= t0)
        .map(|k| (Log::vec3(&log.x, k) - Log::vec3(&log.x_ref, k)).norm())
        .fold(0.0, f64::max)
}

#[test]
fn standard_controllers_track_the_paper_trajectory() {
    // paper-attitude-s1 for 20 s: 1 kg payload on the moving arm (CoG shift), constant
    // F_ext and τ_ext. The start is 0.5 m below X_d(0), so z's RMSE is the transient
    // (measured: se3 x/y/z 0.033/0.003/0.073 m, pid 0.017/0.004/0.075 m). After 10 s
    // se3 keeps the offset of its missing integral action (≈ 0.035 m), pid has none.
    for (ctrl, steady) in [("se3", 0.05), ("pid", 0.01)] {
        let sc = short("paper-attitude-s1", 20.0)
            .with_controller(ctrl)
            .unwrap();
        let log = simulate(&sc).unwrap();
        let s = Summary::of(&log);
        assert!(s.position_rmse.iter().all(|v| *v < 0.1), "{ctrl}: {s:?}");
        assert!(s.attitude_rmse.iter().all(|v| *v < 0.03), "{ctrl}: {s:?}");
        let late = max_error_after(&log, 10.0);
        assert!(late < steady, "{ctrl}: {late}");
        // The other paper scenarios run too (ideal attitude; time-varying moment).
        for name in ["paper-position", "paper-attitude-s2"] {
            let sc = short(name, 5.0).with_controller(ctrl).unwrap();
            let s = Summary::of(&simulate(&sc).unwrap());
            assert!(
                s.position_rmse.iter().all(|v| *v < 0.2),
                "{name}/{ctrl}: {s:?}"
            );
        }
    }
}

#[test]
fn pid_integrator_removes_a_constant_force_offset() {
    let f = [1.0, -0.6, 0.4];
    let mut sc = short("hover", 20.0);
    sc.disturbance.force = crate::disturbance::Profile::Constant { value: f };
    let f = Vec3::from(f);
    let end = |ctrl: &str| {
        let log = simulate(&sc.with_controller(ctrl).unwrap()).unwrap();
        let k = log.len() - 1;
        Log::vec3(&log.x, k) - Log::vec3(&log.x_ref, k)
    };
    let e_pid = end("pid");
    assert!(e_pid.norm() < 1e-3, "{e_pid:?}");
    // Without integral action the SE(3) controller settles at e_x = F_ext / k_x.
    let e_se3 = end("se3");
    let want = f / crate::control::Se3Gains::default().k_x;
    assert!(
        (e_se3 - want).norm() < 0.05 * want.norm(),
        "{e_se3:?} vs {want:?}"
    );
}

#[test]
fn standard_controllers_reset_between_runs() {
    let opts = SimOptions::default();
    for name in ["se3", "pid"] {
        let sc = short("paper-attitude-s1", 2.0)
            .with_controller(name)
            .unwrap();
        let setup = Setup::new(&sc).unwrap();
        let mut ctrl = sc.controller.build(&setup.nominal).unwrap();
        let first = simulate_with(&sc, ctrl.as_mut(), &opts).unwrap();
        // A different run in between leaves state behind; reset() must clear it.
        let other = short("paper-attitude-s2", 3.0);
        simulate_with(&other, ctrl.as_mut(), &opts).unwrap();
        let again = simulate_with(&sc, ctrl.as_mut(), &opts).unwrap();
        assert_eq!(first, again, "{name}");
        assert_eq!(first, simulate(&sc).unwrap(), "{name}");
    }
}

#[test]
fn standard_controller_options_change_the_result() {
    let cases = [
        ("se3", "controller.rate_feedforward", "false"),
        ("se3", "controller.k_x", "10.0"),
        ("pid", "controller.vel_i", "[0.0, 0.0, 0.0]"),
        ("pid", "controller.rate_d", "[0.0, 0.0, 0.0]"),
    ];
    for (ctrl, key, value) in cases {
        let base = short("paper-attitude-s1", 2.0)
            .with_controller(ctrl)
            .unwrap();
        let full = Summary::of(&simulate(&base).unwrap());
        let sc = base.with_override(key, value).unwrap();
        let r = Summary::of(&simulate(&sc).unwrap());
        let d: f64 = (0..3)
            .map(|i| (r.attitude_rmse[i] - full.attitude_rmse[i]).abs())
            .sum();
        assert!(d > 1e-6, "{ctrl} {key} had no effect");
    }
}

#[test]
fn standard_controllers_as_data() {
    let text = "name = 'x'\nduration = 1.0\n[controller]\ntype = 'se3'\nk_x = 20.0\n";
    let sc = Scenario::from_toml(text).unwrap();
    assert_eq!(sc.controller.name(), "se3");
    assert_eq!(Scenario::from_toml(&sc.to_toml()).unwrap(), sc);
    let sc = short("hover", 1.0).with_controller("pid").unwrap();
    assert_eq!(Scenario::from_toml(&sc.to_toml()).unwrap(), sc);
    for (ctrl, key, value) in [
        ("se3", "controller.k_x", "-1"),
        ("se3", "controller.k_r", "[1.0, 0.0, 1.0]"),
        ("pid", "controller.tilt_max", "2.0"),
        ("pid", "controller.vel_i_max", "[1.0, -1.0, 1.0]"),
    ] {
        let e = short("hover", 1.0)
            .with_controller(ctrl)
            .unwrap()
            .with_override(key, value)
            .unwrap_err()
            .to_string();
        let field = match key {
            "controller.k_r" => "controller.k_r[1]",
            "controller.vel_i_max" => "controller.vel_i_max[1]",
            k => k,
        };
        assert!(e.contains(field), "{key}: {e}");
    }
    let e =
        Scenario::from_toml("name = 'x'\nduration = 1.0\n[controller]\ntype = 'pid'\nbogus = 1\n")
            .unwrap_err()
            .to_string();
    assert!(e.contains("bogus"), "{e}");
}

#[test]
fn the_docs_list_the_logged_columns() {
    // docs/model.md carries the column table between its markers, generated from COLUMNS.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/model.md");
    let text = std::fs::read_to_string(path).unwrap();
    let begin = "<!-- columns:begin -->\n";
    let end = "<!-- columns:end -->";
    let a = text.find(begin).expect("begin marker") + begin.len();
    let b = text.find(end).expect("end marker");
    let table = columns_markdown();
    if std::env::var("UAMKIT_BLESS").is_ok() {
        let new = format!("{}{}{}", &text[..a], table, &text[b..]);
        std::fs::write(path, new).unwrap();
        return;
    }
    assert_eq!(
        &text[a..b],
        table,
        "docs/model.md is out of date: run `UAMKIT_BLESS=1 cargo test -p uamkit-core the_docs_list`"
    );
}

#[test]
fn log_columns_follow_the_table() {
    let log = simulate(&short("hover", 0.05)).unwrap();
    let cols = log.columns();
    // A prescribed arm: every column but the per-joint ones (SPEC §11).
    let table: Vec<_> = COLUMNS.iter().filter(|c| !c.per_joint).collect();
    assert!(table.len() < COLUMNS.len());
    assert_eq!(cols.len(), table.len());
    for ((name, width, data), c) in cols.iter().zip(&table) {
        assert_eq!((*name, *width), (c.name, c.width));
        assert_eq!(data.len(), log.len() * c.width, "{name}");
    }
    let header = log.to_csv().lines().next().unwrap().to_string();
    let n: usize = table.iter().map(|c| c.width).sum();
    assert_eq!(header.split(',').count(), n);
}

#[test]
fn custom_reference_and_loads_plug_into_the_loop() {
    // The scenario's own parts through the generic path reproduce simulate bit for bit ...
    let sc = short("paper-attitude-s1", 1.0);
    let direct = simulate(&sc).unwrap();
    let generic = fly(Parts::from_scenario(&sc).unwrap(), &sc);
    assert_eq!(direct, generic);
    // ... and a closure reference with loads of our own is flown: hover at 2 m against a
    // constant 1 N push along x.
    let sc = short("hover", 10.0);
    let parts = Parts::from_scenario(&sc)
        .unwrap()
        .with_reference(|_t: f64| crate::trajectory::RefPoint::fixed(Vec3::new(0.0, 0.0, 2.0), 0.0))
        .with_loads(FnLoads::new(
            |_t: f64, _s: &State| (Vec3::new(1.0, 0.0, 0.0), Vec3::zeros()),
            vec![],
        ));
    let log = fly(parts, &sc);
    let k = log.len() - 1;
    assert!((Log::vec3(&log.x, k) - Vec3::new(0.0, 0.0, 2.0)).norm() < 0.05);
    assert_eq!(Log::vec3(&log.f_ext, k), Vec3::new(1.0, 0.0, 0.0));
}

#[test]
fn a_failed_run_keeps_the_rows_before_the_failure() {
    let mut sc = short("paper-attitude-s1", 10.0);
    sc.rates = crate::scenario::Rates {
        inner_dt: 0.02,
        outer_dt: 0.2,
        log_dt: 0.2,
    };
    let mut log = Log::default();
    let err = simulate_into(&sc, None, &SimOptions::default(), &mut log).unwrap_err();
    let Error::Divergence { t, .. } = err else {
        panic!("expected divergence, got {err:?}")
    };
    assert!(!log.is_empty());
    assert!(*log.t.last().unwrap() <= t);
}

#[test]
fn the_log_is_allocated_once_with_exactly_its_rows_and_taken_apart_without_loss() {
    // A row every 2 outer periods and the inputs recorded: 0.1 s is 6 rows, 100 records.
    let mut sc = short("hover", 0.1);
    sc.rates.log_dt = 0.02;
    let opts = SimOptions {
        record_inputs: true,
        ..Default::default()
    };
    let log = simulate_opts(&sc, &opts).unwrap();
    assert_eq!((log.len(), log.inner_t.len()), (6, 100));
    // Reserved up front for exactly what the run writes: no column grew or has room left.
    for (name, _, data) in log.columns() {
        let col = COLUMNS.iter().find(|c| c.name == name).unwrap();
        assert_eq!((col.data)(&log).capacity(), data.len(), "{name}");
    }
    assert_eq!(log.inner_t.capacity(), 100);
    assert_eq!(log.inner_input.capacity(), 400);
    assert_eq!(log.inner_saturated.capacity(), 100);
    // Row k of a width-3 column is its elements 3k .. 3k+3.
    for k in 0..log.len() {
        assert_eq!(
            Log::vec3(&log.x, k),
            Vec3::new(log.x[3 * k], log.x[3 * k + 1], log.x[3 * k + 2])
        );
    }
    let cols: Vec<(&str, usize, Vec<f64>)> = log
        .columns()
        .into_iter()
        .map(|(n, w, d)| (n, w, d.to_vec()))
        .collect();
    // The CSV holds every value of every row, bit for bit, under the component names.
    let csv = log.to_csv();
    let mut lines = csv.lines();
    let header: Vec<String> = COLUMNS
        .iter()
        .filter(|c| !c.per_joint)
        .flat_map(|c| c.component_names())
        .collect();
    assert_eq!(lines.next().unwrap(), header.join(","));
    for k in 0..log.len() {
        let row: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|v| v.parse().unwrap())
            .collect();
        let want: Vec<f64> = cols
            .iter()
            .flat_map(|(_, w, d)| d[k * w..(k + 1) * w].to_vec())
            .collect();
        assert_eq!(row.len(), header.len());
        assert!(
            row.iter()
                .zip(&want)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "row {k}"
        );
    }
    assert_eq!(lines.next(), None);
    let (t, input, sat) = (
        log.inner_t.clone(),
        log.inner_input.clone(),
        log.inner_saturated.clone(),
    );
    let parts = log.into_columns();
    assert_eq!(parts.len(), cols.len() + 3);
    for (a, b) in parts.iter().zip(&cols) {
        assert_eq!(a, b);
    }
    assert_eq!(parts[cols.len()], ("inner_t", 1, t));
    assert_eq!(parts[cols.len() + 1], ("inner_input", 4, input));
    assert_eq!(parts[cols.len() + 2], ("inner_saturated", 1, sat));
}

#[test]
fn without_sensors_the_accelerometer_reads_the_true_specific_force() {
    // The hover vehicle (arm fixed, no payload, no loads) is a rigid body under its
    // thrust: the specific force is f/M along z_B, with f the input held over the step
    // that ends at the tick (none yet at tick 0: free fall, specific force 0).
    let sc = short("hover", 0.1);
    let opts = SimOptions {
        record_inputs: true,
        ..Default::default()
    };
    let log = simulate_opts(&sc, &opts).unwrap();
    assert!(
        Log::vec3(&log.acc_m, 0).norm() < 1e-9,
        "{:?}",
        Log::vec3(&log.acc_m, 0)
    );
    for k in 1..log.len() {
        let f = log.inner_input[4 * (10 * k - 1)];
        let want = Vec3::new(0.0, 0.0, f / log.mass[k]);
        let a = Log::vec3(&log.acc_m, k);
        assert!(
            (a - want).norm() < 1e-3 * want.norm(),
            "row {k}: {a:?} vs {want:?}"
        );
    }
}

#[test]
fn load_models_list_their_jumps() {
    // Continuous loads have none; a disturbance lists its breakpoints; loads from a
    // function list what they were given.
    assert!(crate::plant::HeldLoads::default().events().is_empty());
    let sc = Scenario::builtin("paper-attitude-s2").unwrap();
    let d = Setup::new(&sc).unwrap().disturbance;
    assert_eq!(d.breakpoints(), [30.0]);
    assert_eq!(d.events(), [30.0]);
    let f = FnLoads::new(
        |_t: f64, _s: &State| (Vec3::zeros(), Vec3::zeros()),
        vec![0.25, 2.0],
    );
    assert_eq!(f.events(), [0.25, 2.0]);
    // The loads of a disturbance are its force and torque at (t, state).
    use crate::plant::Loads;
    let mut d = d;
    let s = State::default();
    assert_eq!(d.loads(3.0, &s), (d.force(3.0, &s.v), d.torque(3.0)));
    assert_ne!(d.loads(3.0, &s), (Vec3::zeros(), Vec3::zeros()));
}

#[test]
fn a_cancelled_run_stops_at_the_next_outer_period_with_the_rows_before() {
    // The reference sets the flag at the tick t = 0.05 s; the loop polls it at the start
    // of every outer period, so it finishes that period and stops at t = 0.06 s.
    let sc = short("hover", 1.0);
    let cancel = Cancel::new();
    let flag = cancel.clone();
    let traj = sc.trajectory.build().unwrap();
    let parts = Parts::from_scenario(&sc)
        .unwrap()
        .with_reference(move |t: f64| {
            if t >= 0.05 {
                flag.cancel();
            }
            traj.eval(t)
        });
    let mut ctrl = sc.controller.build(&parts.nominal).unwrap();
    let opts = SimOptions {
        cancel,
        ..Default::default()
    };
    let mut log = Log::default();
    let e = parts
        .run_into(ctrl.as_mut(), &sc.rates, sc.duration, &opts, &mut log)
        .unwrap_err();
    assert_eq!(e, Error::Interrupted { t: 6.0 * 0.01 });
    assert_eq!(log.t, (0..6).map(|k| k as f64 * 0.01).collect::<Vec<_>>());
    // The rows it kept are those of the uncancelled run.
    let full = simulate(&short("hover", 0.1)).unwrap();
    for c in COLUMNS {
        assert_eq!(
            (c.data)(&log)[..],
            (c.data)(&full)[..6 * c.width],
            "{}",
            c.name
        );
    }
}

#[test]
#[cfg(feature = "parallel")] // `run_batch` runs on rayon
fn a_cancelled_batch_returns_interrupted_for_every_sample() {
    let scs: Vec<Scenario> = ["hover", "paper-attitude-s1"]
        .iter()
        .map(|n| short(n, 0.05))
        .collect();
    let cancel = Cancel::new();
    let ok = run_batch_cancellable(&scs, &cancel);
    for (sc, r) in scs.iter().zip(ok) {
        assert_eq!(r.unwrap(), simulate(sc).unwrap());
    }
    cancel.cancel();
    let out = run_batch_cancellable(&scs, &cancel);
    assert_eq!(out.len(), 2);
    for r in out {
        assert_eq!(r.unwrap_err(), Error::Interrupted { t: 0.0 });
    }
}
