//! In-process tests of the C entry points (the same code the cdylib exports).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::sync::Mutex;

use nalgebra::{Quaternion, UnitQuaternion};

use uamkit_core::scenario::Scenario;
use uamkit_core::sim::{simulate_opts, Log, SimOptions};

use crate::fmi2::*;
use crate::fmi3::*;
use crate::instance::Fmi3Logger;
use crate::vars::ModelKind;

pub(crate) const OK: c_int = 0;
const DISCARD: c_int = 2;
pub(crate) const ERROR: c_int = 3;

pub(crate) fn vr(kind: ModelKind, name: &str) -> u32 {
    kind.table()
        .vars
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

pub(crate) fn vrs(kind: ModelKind, names: &[&str]) -> Vec<u32> {
    names.iter().map(|n| vr(kind, n)).collect()
}

/// An FMI 2 instance driven through the C functions.
pub(crate) struct Fmu2 {
    pub(crate) c: *mut c_void,
    pub(crate) kind: ModelKind,
}

/// An FMI 2 instance of `kind` named `name`, for `fmu_type` (0 Model Exchange, 1
/// Co-Simulation), without a logger; NULL when refused.
pub(crate) fn fmi2_instance(kind: ModelKind, name: &str, fmu_type: c_int) -> *mut c_void {
    let name = CString::new(name).unwrap();
    let guid = CString::new(kind.table().token.clone()).unwrap();
    let cb = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    // SAFETY: valid arguments.
    unsafe {
        fmi2Instantiate(
            name.as_ptr(),
            fmu_type,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        )
    }
}

impl Fmu2 {
    pub(crate) fn new(kind: ModelKind) -> Fmu2 {
        let c = fmi2_instance(kind, "test", 1);
        assert!(!c.is_null());
        Fmu2 { c, kind }
    }

    pub(crate) fn init(&self, start: f64) {
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, start, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK);
        }
    }

    pub(crate) fn set(&self, names: &[&str], vals: &[f64]) -> c_int {
        let r = vrs(self.kind, names);
        // SAFETY: arrays of the right length.
        unsafe { fmi2SetReal(self.c, r.as_ptr(), r.len(), vals.as_ptr()) }
    }

    pub(crate) fn get(&self, names: &[&str]) -> Vec<f64> {
        let r = vrs(self.kind, names);
        let mut out = vec![0.0; r.len()];
        // SAFETY: arrays of the right length.
        let st = unsafe { fmi2GetReal(self.c, r.as_ptr(), r.len(), out.as_mut_ptr()) };
        assert_eq!(st, OK, "get {names:?}");
        out
    }

    pub(crate) fn step(&self, t: f64, h: f64) -> c_int {
        // SAFETY: live instance.
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    pub(crate) fn save(&self) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        // SAFETY: live instance, writable pointer.
        assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut s) }, OK);
        s
    }

    pub(crate) fn restore(&self, s: *mut c_void) {
        // SAFETY: live instance and state.
        assert_eq!(unsafe { fmi2SetFMUstate(self.c, s) }, OK);
    }

    /// The bytes of the state `s` of this instance (`fmi2SerializeFMUstate`).
    pub(crate) fn serialize(&self, s: *mut c_void) -> Vec<u8> {
        let mut size = 0usize;
        // SAFETY: live instance and state; the buffer has `size` bytes.
        unsafe {
            assert_eq!(fmi2SerializedFMUstateSize(self.c, s, &mut size), OK);
            let mut buf = vec![0u8; size];
            assert_eq!(
                fmi2SerializeFMUstate(self.c, s, buf.as_mut_ptr() as *mut c_char, size),
                OK
            );
            buf
        }
    }

    /// The status of `fmi2DeSerializeFMUstate` of `bytes` into this instance and the
    /// state it made (null when refused).
    pub(crate) fn deserialize(&self, bytes: &[u8]) -> (c_int, *mut c_void) {
        let mut s = std::ptr::null_mut();
        // SAFETY: live instance; the buffer has `bytes.len()` bytes.
        let st = unsafe {
            fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const c_char, bytes.len(), &mut s)
        };
        (st, s)
    }
}

/// Runs `run` on `f` over the steps `0..at`, saves the state and checks that the run
/// over `at..end` repeats exactly after restoring it, and continues identically in a
/// fresh instance of the same model from the serialized state; returns that run and the
/// state's bytes.
pub(crate) fn assert_state_round_trips<R>(
    f: &Fmu2,
    run: R,
    (at, end): (usize, usize),
) -> (Vec<Vec<f64>>, Vec<u8>)
where
    R: Fn(&Fmu2, usize, usize) -> Vec<Vec<f64>>,
{
    run(f, 0, at);
    let s = f.save();
    let first = run(f, at, end);
    f.restore(s);
    assert_eq!(run(f, at, end), first, "after fmi2SetFMUstate");
    let bytes = f.serialize(s);
    let fresh = Fmu2::new(f.kind);
    let (st, restored) = fresh.deserialize(&bytes);
    assert_eq!(st, OK);
    fresh.restore(restored);
    assert_eq!(run(&fresh, at, end), first, "in a fresh instance");
    (first, bytes)
}

impl Drop for Fmu2 {
    fn drop(&mut self) {
        // SAFETY: instantiated by us.
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// The plant's external-load inputs: F_ext (N, W frame), then tau_ext (N·m, B frame).
pub(crate) const LOAD_INPUTS: [&str; 6] = [
    "F_ext[1]",
    "F_ext[2]",
    "F_ext[3]",
    "tau_ext[1]",
    "tau_ext[2]",
    "tau_ext[3]",
];

/// The paper-s1 constant disturbance: force (N), then moment (N·m), as [`LOAD_INPUTS`].
pub(crate) const S1_DISTURBANCE: [f64; 6] = [0.5, 0.3, -0.2, 0.25, 0.25, 0.10];

pub(crate) const STATE: [&str; 13] = [
    "X[1]", "X[2]", "X[3]", "V[1]", "V[2]", "V[3]", "q[1]", "q[2]", "q[3]", "q[4]", "omega[1]",
    "omega[2]", "omega[3]",
];

fn scenario() -> Scenario {
    Scenario::builtin("paper-attitude-s1").unwrap()
}

fn native(sc: &Scenario) -> Log {
    simulate_opts(
        sc,
        &SimOptions {
            record_inputs: true,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Largest [`row_error`] of the [`closed_loop`] `rows` from the start (one per log row)
/// and of the plant's 13-state `end` at the log row after them.
fn loop_error(log: &Log, rows: &[Vec<f64>], end: &[f64]) -> f64 {
    let worst = rows
        .iter()
        .enumerate()
        .map(|(k, y)| row_error(log, k, y))
        .fold(0.0, f64::max);
    worst.max(row_error(log, rows.len(), end))
}

/// Largest difference of X, V, q between the log row `k` and a 13-state.
fn row_error(log: &Log, k: usize, y: &[f64]) -> f64 {
    let mut e: f64 = 0.0;
    for i in 0..3 {
        e = e.max((log.x[3 * k + i] - y[i]).abs());
        e = e.max((log.v[3 * k + i] - y[3 + i]).abs());
        e = e.max((log.omega[3 * k + i] - y[10 + i]).abs());
    }
    for i in 0..4 {
        e = e.max((log.q[4 * k + i] - y[6 + i]).abs());
    }
    e
}

#[test]
fn replaying_recorded_inputs_reproduces_the_native_run() {
    let mut sc = scenario();
    sc.duration = 10.0;
    let log = native(&sc);
    let fmu = Fmu2::new(ModelKind::Plant);
    fmu.init(0.0);
    assert_eq!(fmu.set(&LOAD_INPUTS, &S1_DISTURBANCE), OK);
    let n = log.inner_t.len();
    let mut worst: f64 = row_error(&log, 0, &fmu.get(&STATE));
    for j in 0..n {
        let t_a = log.inner_t[j];
        let t_b = if j + 1 < n {
            log.inner_t[j + 1]
        } else {
            (j + 1) as f64 * 0.001
        };
        let u = &log.inner_input[4 * j..4 * j + 4];
        assert_eq!(fmu.set(&["f", "tau[1]", "tau[2]", "tau[3]"], u), OK);
        assert_eq!(fmu.step(t_a, t_b - t_a), OK);
        if (j + 1) % 10 == 0 {
            worst = worst.max(row_error(&log, (j + 1) / 10, &fmu.get(&STATE)));
        }
    }
    assert!(worst < 1e-9, "max |FMU - native| = {worst:e}");
}

/// Runs plant FMU + controller FMU (Gauss–Seidel: plant → controller → plant) over
/// the inner steps `from..to`; records the plant state every 10 steps.
fn closed_loop(plant: &Fmu2, ctrl: &Fmu2, from: usize, to: usize) -> Vec<Vec<f64>> {
    let mut rows = Vec::new();
    for n in from..to {
        let t = if n % 10 == 0 {
            (n / 10) as f64 * 0.01
        } else {
            n as f64 * 0.001
        };
        let t_b = (n + 1) as f64 * 0.001;
        let y = plant.get(&STATE);
        if n % 10 == 0 {
            rows.push(y.clone());
        }
        let r = uamkit_core::trajectory::paper(t);
        let mut inputs: Vec<f64> = y.clone();
        inputs.extend_from_slice(r.pos.as_slice());
        inputs.extend_from_slice(r.vel.as_slice());
        inputs.extend_from_slice(r.acc.as_slice());
        inputs.push(r.yaw);
        let names = [
            "X[1]", "X[2]", "X[3]", "V[1]", "V[2]", "V[3]", "q[1]", "q[2]", "q[3]", "q[4]",
            "omega[1]", "omega[2]", "omega[3]", "X_d[1]", "X_d[2]", "X_d[3]", "V_d[1]", "V_d[2]",
            "V_d[3]", "A_d[1]", "A_d[2]", "A_d[3]", "yaw_d",
        ];
        assert_eq!(ctrl.set(&names, &inputs), OK);
        let u = ctrl.get(&["f", "tau[1]", "tau[2]", "tau[3]"]);
        assert_eq!(plant.set(&["f", "tau[1]", "tau[2]", "tau[3]"], &u), OK);
        assert_eq!(plant.step(t, t_b - t), OK, "plant at t = {t}");
        assert_eq!(ctrl.step(t, t_b - t), OK, "controller at t = {t}");
    }
    rows
}

fn loop_pair(controller: f64) -> (Fmu2, Fmu2) {
    let plant = Fmu2::new(ModelKind::Plant);
    let ctrl = Fmu2::new(ModelKind::Controller);
    plant.init(0.0);
    let ci = vr(ModelKind::Controller, "controller");
    let cv = controller as c_int;
    // SAFETY: one value.
    assert_eq!(unsafe { fmi2SetInteger(ctrl.c, &ci, 1, &cv) }, OK);
    ctrl.init(0.0);
    assert_eq!(plant.set(&LOAD_INPUTS, &S1_DISTURBANCE), OK);
    (plant, ctrl)
}

#[test]
fn plant_and_controller_fmus_reproduce_the_native_closed_loop() {
    for (name, code) in [
        ("proposed", 1.0),
        ("baseline", 2.0),
        ("se3", 3.0),
        ("pid", 4.0),
    ] {
        let mut sc = scenario().with_controller(name).unwrap();
        sc.duration = 5.0;
        let log = native(&sc);
        let (plant, ctrl) = loop_pair(code);
        let rows = closed_loop(&plant, &ctrl, 0, 5000);
        let worst = loop_error(&log, &rows, &plant.get(&STATE));
        assert!(worst < 1e-9, "{name}: max |FMU - native| = {worst:e}");
    }
}

#[test]
fn state_save_restore_and_serialization_repeat_runs_exactly() {
    let (plant, ctrl) = loop_pair(1.0);
    closed_loop(&plant, &ctrl, 0, 2000);
    let (sp, sc) = (plant.save(), ctrl.save());
    let first = closed_loop(&plant, &ctrl, 2000, 5000);
    let end1 = plant.get(&STATE);
    plant.restore(sp);
    ctrl.restore(sc);
    let again = closed_loop(&plant, &ctrl, 2000, 5000);
    assert_eq!(first, again);
    assert_eq!(end1, plant.get(&STATE));

    // Serialize both states, load them into fresh instances, continue: identical.
    let (bp, bc) = (plant.serialize(sp), ctrl.serialize(sc));
    let (p2, c2) = (
        Fmu2::new(ModelKind::Plant),
        Fmu2::new(ModelKind::Controller),
    );
    for (f, b) in [(&p2, &bp), (&c2, &bc)] {
        let (st, s) = f.deserialize(b);
        assert_eq!(st, OK);
        f.restore(s);
    }
    assert_eq!(closed_loop(&p2, &c2, 2000, 5000), first);

    // Corrupted, truncated and foreign states are rejected, the instance unchanged.
    let before = p2.get(&STATE);
    let reject = |f: &Fmu2, b: &[u8]| {
        let mut s = std::ptr::null_mut();
        // SAFETY: valid buffer.
        let st =
            unsafe { fmi2DeSerializeFMUstate(f.c, b.as_ptr() as *const c_char, b.len(), &mut s) };
        assert_eq!(st, ERROR);
        assert!(s.is_null());
    };
    let mut bad = bp.clone();
    bad[40] ^= 1;
    reject(&p2, &bad);
    reject(&p2, &bp[..bp.len() - 3]);
    let mut bad = bp.clone();
    bad[8] = 9; // format version
    reject(&p2, &bad);
    reject(&p2, &bc); // a controller state into a plant
    reject(&p2, b"not a state at all, definitely not");
    assert_eq!(p2.get(&STATE), before);
    // SAFETY: freeing our states; a freed state is unknown afterwards.
    unsafe {
        let mut s = sp;
        assert_eq!(fmi2FreeFMUstate(plant.c, &mut s), OK);
        assert!(s.is_null());
        assert_eq!(fmi2SetFMUstate(plant.c, sp), ERROR);
        let mut s = sc;
        assert_eq!(fmi2FreeFMUstate(ctrl.c, &mut s), OK);
    }
}

/// Measured state and reference of the controller FMU's inputs at inner tick `n`
/// (varying, so that every internal state of the controllers moves).
fn ctrl_inputs(n: usize) -> Vec<f64> {
    let t = n as f64 * 0.001;
    let e = uamkit_core::math::Vec3::new(0.05 * (3.0 * t).sin(), -0.03, 0.2 + 0.1 * t);
    let q = uamkit_core::math::quat_from_euler(&e);
    let r = uamkit_core::trajectory::paper(t);
    let mut v = vec![
        0.1 * t.sin(),
        0.05,
        0.8 + 0.1 * t,
        0.1 * t.cos(),
        0.0,
        0.1,
        q.w,
        q.i,
        q.j,
        q.k,
        0.2 * (5.0 * t).sin(),
        -0.1,
        0.05,
    ];
    v.extend_from_slice(r.pos.as_slice());
    v.extend_from_slice(r.vel.as_slice());
    v.extend_from_slice(r.acc.as_slice());
    v.push(r.yaw);
    v
}

const CTRL_IN: [&str; 23] = [
    "X[1]", "X[2]", "X[3]", "V[1]", "V[2]", "V[3]", "q[1]", "q[2]", "q[3]", "q[4]", "omega[1]",
    "omega[2]", "omega[3]", "X_d[1]", "X_d[2]", "X_d[3]", "V_d[1]", "V_d[2]", "V_d[3]", "A_d[1]",
    "A_d[2]", "A_d[3]", "yaw_d",
];
const CTRL_OUT: [&str; 16] = [
    "f",
    "tau[1]",
    "tau[2]",
    "tau[3]",
    "att_ref[1]",
    "att_ref[2]",
    "att_ref[3]",
    "att_ref_rate[1]",
    "att_ref_rate[2]",
    "att_ref_rate[3]",
    "f_hat[1]",
    "f_hat[2]",
    "f_hat[3]",
    "delta_hat[1]",
    "delta_hat[2]",
    "delta_hat[3]",
];

/// Steps a controller FMU over the inner ticks `from..to` (one tick per step): sets the
/// inputs of tick n at t_n, reads the outputs (the updates of tick n, direct
/// feedthrough), steps. Returns every output, as bits.
fn ctrl_run(ctrl: &Fmu2, from: usize, to: usize) -> Vec<u64> {
    let mut out = Vec::new();
    for n in from..to {
        assert_eq!(ctrl.set(&CTRL_IN, &ctrl_inputs(n)), OK);
        out.extend(ctrl.get(&CTRL_OUT).iter().map(|v| v.to_bits()));
        assert_eq!(ctrl.step(n as f64 * 0.001, 0.001), OK, "tick {n}");
    }
    out
}

fn ctrl_fmu(code: c_int, params: &[(&str, f64)]) -> Fmu2 {
    let ctrl = Fmu2::new(ModelKind::Controller);
    let ci = vr(ModelKind::Controller, "controller");
    // SAFETY: one value.
    assert_eq!(unsafe { fmi2SetInteger(ctrl.c, &ci, 1, &code) }, OK);
    for (name, v) in params {
        assert_eq!(ctrl.set(&[name], &[*v]), OK, "{name}");
    }
    ctrl.init(0.0);
    ctrl
}

#[test]
fn controller_fmu_matches_the_native_controllers_bit_for_bit() {
    use uamkit_core::control::{
        Baseline, BaselineGains, Controller, Measured, Nominal, Pid, PidGains, Proposed,
        ProposedGains, RefPoint, Se3, Se3Gains,
    };
    use uamkit_core::math::Vec3;
    let nominal = Nominal {
        mass: 2.9,
        inertia: Vec3::new(0.0211, 0.0219, 0.0366),
        gravity: 9.81,
    };
    // Non-default gains through the FMU parameters, the same gains natively.
    let se3 = Se3Gains {
        k_x: 20.0,
        k_r: [15.0, 16.0, 30.0],
        ..Default::default()
    };
    let pid = PidGains {
        vel_i: [1.0, 1.5, 2.5],
        rate_d: [0.2; 3],
        tilt_max: 0.6,
        ..Default::default()
    };
    type Case<'a> = (c_int, Vec<(&'a str, f64)>, Box<dyn Controller>);
    let cases: Vec<Case> = vec![
        (
            1,
            vec![],
            Box::new(Proposed::new(ProposedGains::default(), nominal)),
        ),
        (
            2,
            vec![],
            Box::new(Baseline::new(BaselineGains::default(), nominal)),
        ),
        (
            3,
            vec![
                ("k_x", 20.0),
                ("k_r[1]", 15.0),
                ("k_r[2]", 16.0),
                ("k_r[3]", 30.0),
            ],
            Box::new(Se3::new(se3, nominal)),
        ),
        (
            4,
            vec![
                ("vel_i[1]", 1.0),
                ("vel_i[2]", 1.5),
                ("vel_i[3]", 2.5),
                ("rate_d[1]", 0.2),
                ("rate_d[2]", 0.2),
                ("rate_d[3]", 0.2),
                ("tilt_max", 0.6),
            ],
            Box::new(Pid::new(pid, nominal)),
        ),
    ];
    for (code, params, mut native) in cases {
        let fmu = ctrl_fmu(code, &params);
        let got = ctrl_run(&fmu, 0, 300);
        let mut want = Vec::new();
        let mut out = [0.0; 16];
        for n in 0..300 {
            let u = ctrl_inputs(n);
            let v3 = |i: usize| Vec3::new(u[i], u[i + 1], u[i + 2]);
            let q = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                u[6], u[7], u[8], u[9],
            ));
            let m = Measured::new(n as f64 * 0.001, v3(0), v3(3), q, v3(10));
            let r = RefPoint {
                pos: v3(13),
                vel: v3(16),
                acc: v3(19),
                yaw: u[22],
            };
            if n % 10 == 0 {
                let c = native.outer(&m, &r, 0.01).unwrap();
                out[0] = c.thrust;
                out[4..7].copy_from_slice(c.attitude.as_slice());
                out[7..10].copy_from_slice(c.attitude_rate.as_slice());
            }
            out[1..4].copy_from_slice(native.inner(&m, 0.001).unwrap().as_slice());
            let e = native.estimates();
            out[10..13].copy_from_slice(e.moment.as_slice());
            out[13..16].copy_from_slice(e.internal.as_slice());
            want.extend(out.iter().map(|v| v.to_bits()));
        }
        assert_eq!(got.len(), want.len());
        let first_diff = got.iter().zip(&want).position(|(a, b)| a != b);
        assert_eq!(
            first_diff.map(|i| (i, f64::from_bits(got[i]), f64::from_bits(want[i]))),
            None,
            "controller {code}"
        );
        // The gains reached the FMU: default gains give another run.
        if !params.is_empty() {
            assert_ne!(
                ctrl_run(&ctrl_fmu(code, &[]), 0, 300),
                got,
                "controller {code}"
            );
        }
    }
}

#[test]
fn controller_fmu_state_save_restore_for_every_controller() {
    for code in 1..=4 {
        let ctrl = ctrl_fmu(code, &[]);
        ctrl_run(&ctrl, 0, 137);
        let s = ctrl.save();
        let first = ctrl_run(&ctrl, 137, 400);
        ctrl.restore(s);
        assert_eq!(ctrl_run(&ctrl, 137, 400), first, "controller {code}");
        // Serialized into a fresh instance: the same continuation.
        let buf = ctrl.serialize(s);
        let fresh = Fmu2::new(ModelKind::Controller);
        let (st, s2) = fresh.deserialize(&buf);
        assert_eq!(st, OK);
        fresh.restore(s2);
        assert_eq!(ctrl_run(&fresh, 137, 400), first, "controller {code}");
        // A state whose controller kind byte is changed does not fit (checksum fixed up).
        // Header 32 bytes, body: 44 bytes, the values, the run tag, then the kind.
        let kind_at = 32 + 44 + 8 * ModelKind::Controller.table().vars.len() + 1;
        let mut bad = buf.clone();
        assert_eq!(bad[kind_at], code as u8);
        bad[kind_at] = if code == 2 { 3 } else { 2 };
        let n = bad.len() - 8;
        let sum = crate::vars::fnv1a(0xcbf2_9ce4_8422_2325, &bad[..n]);
        bad[n..].copy_from_slice(&sum.to_le_bytes());
        let mut s3 = std::ptr::null_mut();
        // SAFETY: valid buffer.
        let st = unsafe {
            fmi2DeSerializeFMUstate(fresh.c, bad.as_ptr() as *const c_char, bad.len(), &mut s3)
        };
        // Decoding succeeds (the bytes are well-formed); setting it fails and leaves the
        // instance as it was.
        assert_eq!(st, OK);
        let before = fresh.get(&CTRL_OUT);
        // SAFETY: a state of this instance.
        assert_eq!(unsafe { fmi2SetFMUstate(fresh.c, s3) }, ERROR);
        assert_eq!(fresh.get(&CTRL_OUT), before);
    }
}

#[test]
fn two_instances_do_not_interfere() {
    let run = |u: f64, other: Option<&Fmu2>| -> Vec<f64> {
        let a = Fmu2::new(ModelKind::Plant);
        a.init(0.0);
        for n in 0..500 {
            let t = n as f64 * 0.002;
            assert_eq!(a.set(&["f", "tau[1]"], &[u, 0.01 * u]), OK);
            if let Some(b) = other {
                assert_eq!(b.set(&["f", "tau[2]"], &[3.0 * u, -0.02]), OK);
                assert_eq!(b.step(t, 0.002), OK);
            }
            assert_eq!(a.step(t, 0.002), OK);
        }
        a.get(&STATE)
    };
    let alone = run(29.0, None);
    let b = Fmu2::new(ModelKind::Plant);
    b.init(0.0);
    let together = run(29.0, Some(&b));
    assert_eq!(alone, together);
    assert_ne!(b.get(&STATE), alone);
}

#[test]
fn sub_steps_and_remainders_match_the_core_plant() {
    use uamkit_core::arm::ArmConfig;
    use uamkit_core::math::Vec3;
    use uamkit_core::plant::{HeldLoads, Input, Payload, Plant, PlantConfig, State};
    let fmu = Fmu2::new(ModelKind::Plant);
    fmu.init(0.0);
    assert_eq!(fmu.set(&["f", "tau[3]"], &[30.0, 0.01]), OK);
    let mut plant = Plant::new(
        &PlantConfig::default(),
        &ArmConfig::default(),
        &Payload {
            mass: 1.0,
            t_grasp: 0.0,
        },
    )
    .unwrap();
    let u = Input {
        thrust: 30.0,
        torque: Vec3::new(0.0, 0.0, 0.01),
    };
    let mut s = State::default();
    let mut t = 0.0;
    // Variable communication steps: multiples of 1 ms and ones with a remainder.
    for step in [0.001, 0.01, 0.0105, 0.0037, 0.02] {
        assert_eq!(fmu.step(t, step), OK);
        let n = (step / 0.001 + 1e-6).floor() as usize;
        let mut ta = t;
        for k in 0..n {
            let tb = if k + 1 == n && (t + step - (t + (k + 1) as f64 * 0.001)).abs() < 1e-9 {
                t + step
            } else {
                t + (k + 1) as f64 * 0.001
            };
            s = plant
                .step(ta, &s, &u, &mut HeldLoads::default(), tb - ta)
                .unwrap();
            ta = tb;
        }
        if ta < t + step {
            s = plant
                .step(ta, &s, &u, &mut HeldLoads::default(), t + step - ta)
                .unwrap();
        }
        t += step;
        let y = fmu.get(&STATE);
        let want = s.to_vector();
        assert_eq!(y.as_slice(), want.as_slice(), "after the step of {step} s");
    }
    let tv = fmu.get(&["time"])[0];
    assert!((tv - 0.0452).abs() < 1e-15, "{tv}");
}

#[test]
fn divergence_terminates_early_with_discard() {
    let fmu = Fmu2::new(ModelKind::Plant);
    fmu.init(0.0);
    assert_eq!(fmu.set(&["tau[1]"], &[500.0]), OK);
    assert_eq!(fmu.step(0.0, 10.0), DISCARD);
    let mut terminated = 0;
    let mut last = -1.0;
    // SAFETY: live instance.
    unsafe {
        assert_eq!(fmi2GetBooleanStatus(fmu.c, 3, &mut terminated), OK);
        assert_eq!(fmi2GetRealStatus(fmu.c, 2, &mut last), OK);
    }
    assert_eq!(terminated, 1);
    assert!(last > 0.0 && last < 10.0, "{last}");
    let w = fmu.get(&["omega[1]", "time"]);
    assert!(w[0].abs() <= 1e3 && w[1] == last, "{w:?}");
    // Without sensing the measured outputs are the state kept, not the last reading.
    assert_eq!(fmu.get(&MEASURED[..13]), fmu.get(&STATE));
    // No further steps; terminate is allowed.
    assert_eq!(fmu.step(last, 0.001), ERROR);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, OK);
    // Non-finite inputs stop the step before it starts.
    let g = Fmu2::new(ModelKind::Plant);
    g.init(0.0);
    assert_eq!(g.set(&["f"], &[f64::NAN]), OK);
    assert_eq!(g.step(0.0, 0.01), DISCARD);
}

pub(crate) static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// The message with which the scenario path refuses the override `key = value` of `sc`.
pub(crate) fn override_error(sc: &Scenario, key: &str, value: &str) -> String {
    sc.with_override(key, value).unwrap_err().to_string()
}

/// Checks that setting each `(variable, value, message)` of `cases` on the controller
/// instance `c` (logging into [`LOG`]) is refused with `fmi3SetFloat64: <message>` logged
/// at the end of a line.
///
/// # Safety
/// `c` must be a live FMI 3 controller instance.
pub(crate) unsafe fn assert_refused_at_the_set(c: *mut c_void, cases: &[(&str, f64, String)]) {
    for (var, value, message) in cases {
        let r = vr(ModelKind::Controller, var);
        // SAFETY: a live instance (the caller's contract), one value.
        let status = unsafe { fmi3SetFloat64(c, &r, 1, value, 1) };
        assert_eq!(status, ERROR, "{var} = {value}");
        let want = format!("fmi3SetFloat64: {message}");
        assert!(
            LOG.lock().unwrap().iter().any(|m| m.ends_with(&want)),
            "{want} not logged"
        );
    }
}

/// Whether a message containing `needle` was logged into [`LOG`].
pub(crate) fn logged(needle: &str) -> bool {
    logged_all(&[needle])
}

/// Whether one message logged into [`LOG`] contains every one of `needles`.
pub(crate) fn logged_all(needles: &[&str]) -> bool {
    LOG.lock()
        .unwrap()
        .iter()
        .any(|m| needles.iter().all(|n| m.contains(n)))
}

/// The interface of an FMI 3 test instance ([`fmi3_instance`]).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Fmi3Interface {
    /// Model Exchange.
    ModelExchange,
    /// Co-Simulation without event mode.
    CoSimulation,
}

/// An FMI 3 instance named `name` of the model with `token` through `interface`, logging
/// through `log`; NULL when refused (the token or the interface).
///
/// # Safety
/// The instance returned must be freed once with `fmi3FreeInstance` and not used after.
pub(crate) unsafe fn fmi3_instance(
    interface: Fmi3Interface,
    name: &CStr,
    token: &CStr,
    log: Option<Fmi3Logger>,
) -> *mut c_void {
    let (name, token) = (name.as_ptr(), token.as_ptr());
    // No resources, not visible, logging off, no instance environment.
    let (resources, visible, logging_on, env) = (std::ptr::null(), 0, 0, std::ptr::null_mut());
    // SAFETY: valid C strings; NULL where the standard allows it.
    unsafe {
        match interface {
            Fmi3Interface::ModelExchange => {
                fmi3InstantiateModelExchange(name, token, resources, visible, logging_on, env, log)
            }
            Fmi3Interface::CoSimulation => fmi3InstantiateCoSimulation(
                name,
                token,
                resources,
                visible,
                logging_on,
                0,                // eventModeUsed
                0,                // earlyReturnAllowed
                std::ptr::null(), // no required intermediate variables
                0,
                env,
                log,
                std::ptr::null_mut(), // no intermediateUpdate
            ),
        }
    }
}

/// An FMI 3 Co-Simulation instance ([`fmi3_instance`]) logging into [`LOG`].
///
/// # Safety
/// As for [`fmi3_instance`].
pub(crate) unsafe fn fmi3_capturing(name: &CStr, token: &CStr) -> *mut c_void {
    // SAFETY: this function's contract; `capture` logs.
    unsafe { fmi3_instance(Fmi3Interface::CoSimulation, name, token, Some(capture)) }
}

unsafe extern "C" fn capture(
    _env: *mut c_void,
    status: c_int,
    _cat: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: the FMU passes a valid C string.
    let m = unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    LOG.lock().unwrap().push(format!("{status}: {m}"));
}

#[test]
fn illegal_sequences_and_bad_arguments_are_logged_errors() {
    let token = CString::new(ModelKind::Plant.table().token.clone()).unwrap();
    let name = CString::new("fmi3").unwrap();
    // SAFETY: valid arguments throughout; NULLs where the standard allows a check.
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        let (mut a, mut b, mut d, mut e) = (0u8, 0u8, 0u8, 0.0);
        assert_eq!(
            fmi3DoStep(c, 0.0, 0.01, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        assert!(logged("fmi3DoStep: illegal call sequence"));
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), OK);
        // An output cannot be set; a wrong type and unknown references are rejected.
        let x = vr(ModelKind::Plant, "X[1]");
        assert_eq!(fmi3SetFloat64(c, &x, 1, &1.0, 1), ERROR);
        let tl = vr(ModelKind::Plant, "thrust_line");
        assert_eq!(fmi3SetFloat64(c, &tl, 1, &1.0, 1), ERROR);
        // The choices are enumerations, set through Int64 (FMI 3); Int32 has no variables.
        assert_eq!(fmi3SetInt32(c, &tl, 1, &1, 1), ERROR);
        assert!(logged("fmi3SetInt32: this model has no Int32 variables"));
        assert_eq!(fmi3SetInt64(c, &tl, 1, &7, 1), ERROR);
        assert!(logged(
            "invalid value 7 for `thrust_line` (expected an integer in [1, 2])"
        ));
        assert_eq!(fmi3SetInt64(c, &tl, 1, &1, 1), OK);
        let mut got = 0i64;
        assert_eq!(fmi3GetInt64(c, &tl, 1, &mut got, 1), OK);
        assert_eq!(got, 1);
        let bogus = 100_000u32;
        let mut out = 0.0;
        assert_eq!(fmi3GetFloat64(c, &bogus, 1, &mut out, 1), ERROR);
        assert_eq!(fmi3GetFloat64(c, std::ptr::null(), 1, &mut out, 1), ERROR);
        assert_eq!(fmi3GetFloat64(c, &x, 1, &mut out, 2), ERROR);
        // Invalid parameters are reported at exit and leave initialization mode open.
        let bm = vr(ModelKind::Plant, "body_mass");
        // Below the declared min: rejected at the set, naming the bound.
        assert_eq!(fmi3SetFloat64(c, &bm, 1, &-1.0, 1), ERROR);
        assert!(logged(
            "invalid value -1 for `body_mass` (expected a finite number >= 0.0)"
        ));
        let step = vr(ModelKind::Plant, "internal_step");
        assert_eq!(fmi3SetFloat64(c, &step, 1, &0.5, 1), ERROR);
        assert!(logged(
            "invalid value 0.5 for `internal_step` (expected a finite number in [0.0, 0.1])"
        ));
        // Within the declared range but rejected by the core: reported at exit, by the
        // FMU's variable name (not the scenario key `plant.body_mass`).
        assert_eq!(fmi3SetFloat64(c, &bm, 1, &0.0, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(logged("invalid value for `body_mass`: 0"));
        assert_eq!(fmi3SetFloat64(c, &bm, 1, &1.68, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        // Parameters are fixed after initialization; steps past the stop time fail.
        assert_eq!(fmi3SetFloat64(c, &bm, 1, &1.0, 1), ERROR);
        assert_eq!(
            fmi3DoStep(c, 0.0, 0.0, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        assert_eq!(
            fmi3DoStep(c, 0.0, f64::NAN, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        assert_eq!(
            fmi3DoStep(c, 0.5, 0.01, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        assert_eq!(
            fmi3DoStep(c, 0.0, 2.0, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        assert_eq!(
            fmi3DoStep(c, 0.0, 0.5, 0, &mut a, &mut b, &mut d, &mut e),
            OK
        );
        assert!(b == 0 && e == 0.5);
        assert_eq!(fmi3GetFloat64(c, &x, 1, &mut out, 1), OK);
        assert!(logged("past the stop time"));
        // Unsupported functions log why.
        assert_eq!(fmi3EnterEventMode(c), ERROR);
        assert!(logged("hasEventMode"));
        fmi3FreeInstance(c);
        // NULL instances and wrong tokens.
        assert_eq!(fmi3Terminate(std::ptr::null_mut()), ERROR);
        let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
        let none = fmi3_capturing(&name, &wrong);
        assert!(none.is_null());
        assert!(logged("wrong instantiationToken"));
    }
}

#[test]
fn state_component_names_are_fmu_names() {
    use crate::model::fmu_state_name;
    assert_eq!(fmu_state_name("omega[0]"), "omega[1]");
    assert_eq!(fmu_state_name("X[2]"), "X[3]");
    assert_eq!(fmu_state_name("q[w]"), "q[1]");
    assert_eq!(fmu_state_name("q[z]"), "q[4]");
    assert_eq!(fmu_state_name("odd"), "odd");
}

#[test]
fn printf_style_messages_are_escaped() {
    let m = crate::instance::c_message("100% of %s\0x", true);
    assert_eq!(m.to_str().unwrap(), "100%% of %%sx");
    let m = crate::instance::c_message("100%", false);
    assert_eq!(m.to_str().unwrap(), "100%");
}

#[test]
fn describe_export_writes_the_xml() {
    let model = CString::new("plant").unwrap();
    // SAFETY: NULL buffer asks for the size; then a buffer of that size.
    unsafe {
        let need = crate::uamkit_fmu_describe(0, 2, model.as_ptr(), std::ptr::null_mut(), 0);
        assert!(need > 1000);
        let mut buf = vec![0 as c_char; need];
        assert_eq!(
            crate::uamkit_fmu_describe(0, 2, model.as_ptr(), buf.as_mut_ptr(), need),
            need
        );
        let text = CStr::from_ptr(buf.as_ptr()).to_str().unwrap();
        assert!(text.contains(&ModelKind::Plant.table().token));
        assert_eq!(
            crate::uamkit_fmu_describe(0, 4, model.as_ptr(), std::ptr::null_mut(), 0),
            0
        );
    }
}

// ---- The trivial model ----

const Y: [&str; 12] = [
    "y[1]", "y[2]", "y[3]", "y[4]", "y[5]", "y[6]", "y[7]", "y[8]", "y[9]", "y[10]", "y[11]",
    "y[12]",
];
const U: [&str; 4] = ["u[1]", "u[2]", "u[3]", "u[4]"];

/// The step response of `dy/dt = (u - y)/tau`, `y(t0) = 0`, `u` held from `t0`.
fn lag_step(u: f64, tau: f64, t: f64) -> f64 {
    -u * (-t / tau).exp_m1()
}

#[test]
fn trivial_step_response_is_the_analytic_one_for_any_step_sizes() {
    let kind = ModelKind::Trivial;
    for (t0, tau) in [(0.0, 0.1), (2.5, 0.05), (-1.0, 3.0)] {
        let fmu = Fmu2::new(kind);
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, t0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        }
        assert_eq!(fmu.get(&["tau"]), [0.1]);
        assert_eq!(fmu.get(&Y), [0.0; 12], "y starts at 0");
        assert_eq!(fmu.set(&["tau"], &[tau]), OK);
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2ExitInitializationMode(fmu.c) }, OK);
        let u = [1.0, -2.0, 0.5, 3.0];
        assert_eq!(fmu.set(&U, &u), OK);
        let mut t = t0;
        let mut worst: f64 = 0.0;
        // Variable steps: repeated ones (the cached gain), alternating ones, a tiny one,
        // a long one, and a run of 1 ms steps.
        let mut steps = vec![
            0.001, 0.001, 0.01, 0.0037, 1e-9, 0.0105, 0.001, 0.25, 0.0037,
        ];
        steps.extend(std::iter::repeat_n(0.001, 2000));
        steps.extend([0.3, 0.02, 1.5]);
        for h in steps {
            assert_eq!(fmu.step(t, h), OK, "step {h} at {t}");
            t += h;
            let y = fmu.get(&Y);
            for (i, yi) in y.iter().enumerate() {
                let want = lag_step(u[i % 4], tau, t - t0);
                worst = worst.max((yi - want).abs());
            }
            assert_eq!(fmu.get(&["time"]), [t]);
        }
        assert!(
            worst < 1e-12,
            "t0 = {t0}, tau = {tau}: max |y - analytic| = {worst:e}"
        );
    }
}

#[test]
fn trivial_piecewise_constant_inputs_follow_the_exact_discretisation() {
    // Through FMI 3: inputs change at every communication point; the exact solution of
    // the lag for a piecewise-constant input is y ← u + (y - u)·exp(-h/tau) per step.
    let kind = ModelKind::Trivial;
    let token = CString::new(kind.table().token.clone()).unwrap();
    let name = CString::new("trivial3").unwrap();
    let tau = 0.2;
    let u_vr = vrs(kind, &U);
    let y_vr = vrs(kind, &Y);
    let tau_vr = vr(kind, "tau");
    // SAFETY: valid arguments throughout.
    unsafe {
        let c = fmi3_instance(Fmi3Interface::CoSimulation, &name, &token, None);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 13.5), OK);
        assert_eq!(fmi3SetFloat64(c, &tau_vr, 1, &tau, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        let mut want = [0.0f64; 12];
        let mut t: f64 = 0.0;
        let mut worst: f64 = 0.0;
        for n in 0..3000 {
            let h = [0.001, 0.002, 0.0005][n % 3];
            let u = [t.sin(), (3.0 * t).cos(), 1.0 - t, 0.25];
            assert_eq!(fmi3SetFloat64(c, u_vr.as_ptr(), 4, u.as_ptr(), 4), OK);
            let (mut a, mut b, mut d, mut e) = (0u8, 0u8, 0u8, 0.0);
            assert_eq!(fmi3DoStep(c, t, h, 0, &mut a, &mut b, &mut d, &mut e), OK);
            t += h;
            assert_eq!(e, t);
            let decay = (-h / tau).exp();
            for (i, w) in want.iter_mut().enumerate() {
                *w = u[i % 4] + (*w - u[i % 4]) * decay;
            }
            let mut y = [0.0; 12];
            assert_eq!(fmi3GetFloat64(c, y_vr.as_ptr(), 12, y.as_mut_ptr(), 12), OK);
            for (yi, wi) in y.iter().zip(want) {
                worst = worst.max((yi - wi).abs());
            }
        }
        assert!(worst < 1e-12, "max |y - exact| = {worst:e}");
        // Outputs have no direct feedthrough: fmi3GetVariableDependencies says none.
        let mut n = 99usize;
        assert_eq!(fmi3GetNumberOfVariableDependencies(c, y_vr[0], &mut n), OK);
        assert_eq!(n, 0);
        // A held input is a fixed point, exactly.
        assert_eq!(
            fmi3SetFloat64(c, u_vr.as_ptr(), 4, [0.7; 4].as_ptr(), 4),
            OK
        );
        let (mut a, mut b, mut d, mut e) = (0u8, 0u8, 0u8, 0.0);
        assert_eq!(fmi3DoStep(c, t, 9.0, 0, &mut a, &mut b, &mut d, &mut e), OK);
        t += 9.0;
        let mut y = [0.0; 12];
        assert_eq!(fmi3GetFloat64(c, y_vr.as_ptr(), 12, y.as_mut_ptr(), 12), OK);
        assert!(y.iter().all(|x| (x - 0.7).abs() < 1e-12), "{y:?}");
        assert_eq!(fmi3DoStep(c, t, 0.5, 0, &mut a, &mut b, &mut d, &mut e), OK);
        let mut y2 = [0.0; 12];
        assert_eq!(
            fmi3GetFloat64(c, y_vr.as_ptr(), 12, y2.as_mut_ptr(), 12),
            OK
        );
        assert!(y2
            .iter()
            .zip(y)
            .all(|(a, b)| (a - 0.7).abs() <= (b - 0.7).abs()));
        // The stop time still applies.
        assert_eq!(
            fmi3DoStep(c, t + 0.5, 1.0, 0, &mut a, &mut b, &mut d, &mut e),
            ERROR
        );
        fmi3FreeInstance(c);
    }
}

#[test]
fn trivial_model_has_the_common_infrastructure() {
    let kind = ModelKind::Trivial;
    let run = |f: &Fmu2, from: usize, to: usize| -> Vec<Vec<f64>> {
        (from..to)
            .map(|n| {
                let t = n as f64 * 0.001;
                assert_eq!(f.set(&U, &[t.sin(), t.cos(), 2.0, -t]), OK);
                assert_eq!(f.step(t, 0.001), OK);
                f.get(&Y)
            })
            .collect()
    };
    let fmu = Fmu2::new(kind);
    fmu.init(0.0);
    // Restored and serialized into a fresh instance: identical continuation.
    let (_, bytes) = assert_state_round_trips(&fmu, run, (500, 1500));
    let other = Fmu2::new(kind);

    // States of the other models are rejected, and a trivial state by them.
    let plant = Fmu2::new(ModelKind::Plant);
    plant.init(0.0);
    let ps = plant.save();
    let pbytes = plant.serialize(ps);
    for (f, b) in [(&other, &pbytes), (&plant, &bytes)] {
        let (st, h) = f.deserialize(b);
        assert_eq!(st, ERROR);
        assert!(h.is_null());
    }

    // A non-finite input: Discard, the state kept at the last good time.
    let before = fmu.get(&Y);
    let t = fmu.get(&["time"])[0];
    assert_eq!(fmu.set(&["u[3]"], &[f64::INFINITY]), OK);
    assert_eq!(fmu.step(t, 0.001), DISCARD);
    assert_eq!(fmu.get(&Y), before);
    assert_eq!(fmu.get(&["time"]), [t]);
    let mut terminated = 0;
    // SAFETY: live instance.
    unsafe { assert_eq!(fmi2GetBooleanStatus(fmu.c, 3, &mut terminated), OK) };
    assert_eq!(terminated, 1);
    assert_eq!(fmu.step(t, 0.001), ERROR);

    // Reset: start values again; an invalid tau is refused at the end of initialization.
    // SAFETY: live instance.
    unsafe {
        assert_eq!(fmi2Reset(fmu.c), OK);
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
    }
    assert_eq!(fmu.get(&["tau", "u[3]", "y[12]"]), [0.1, 0.0, 0.0]);
    // 0 is within the declared min (0) but not > 0: refused at exit.
    assert_eq!(fmu.set(&["tau"], &[0.0]), OK);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2ExitInitializationMode(fmu.c) }, ERROR);
    // Below the declared min or not finite: refused at the set.
    assert_eq!(fmu.set(&["tau"], &[-0.1]), ERROR);
    assert_eq!(fmu.set(&["tau"], &[f64::NAN]), ERROR);
    assert_eq!(fmu.set(&["tau"], &[0.1]), OK);
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2ExitInitializationMode(fmu.c) }, OK);
    // Outputs and the parameter are not settable in Step Mode; steps of any length are
    // one exact update (no internal-step limit).
    assert_eq!(fmu.set(&["y[1]"], &[1.0]), ERROR);
    assert_eq!(fmu.set(&["tau"], &[0.2]), ERROR);
    assert_eq!(fmu.set(&U, &[1.0; 4]), OK);
    assert_eq!(fmu.step(0.0, 1e9), OK);
    assert_eq!(fmu.get(&Y), [1.0; 12]);
}

#[test]
fn a_wrong_token_lists_every_model() {
    let name = CString::new("x").unwrap();
    let token = CString::new("{not-a-token-of-this-binary}").unwrap();
    // SAFETY: valid arguments.
    let c = unsafe { fmi3_capturing(&name, &token) };
    assert!(c.is_null());
    let log = LOG.lock().unwrap();
    let msg = log
        .iter()
        .find(|m| m.contains("{not-a-token-of-this-binary}"))
        .expect("logged");
    for kind in ModelKind::ALL {
        assert!(msg.contains(&kind.table().token), "{msg}");
        assert!(msg.contains(kind.model_identifier()), "{msg}");
    }
}

// --- the reference model ---------------------------------------------------------

/// An FMI 2 reference instance in Initialization Mode with `reals` and `trajectory` set;
/// `exit` is the status of exitInitializationMode.
fn reference_fmu(trajectory: i32, reals: &[(&str, f64)]) -> (Fmu2, c_int) {
    let fmu = Fmu2::new(ModelKind::Reference);
    let tr = vr(ModelKind::Reference, "trajectory");
    // SAFETY: live instance, arrays of length 1.
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), OK);
        assert_eq!(fmi2SetInteger(fmu.c, &tr, 1, &trajectory), OK);
    }
    for (name, x) in reals {
        assert_eq!(fmu.set(&[name], &[*x]), OK, "{name}");
    }
    // SAFETY: live instance.
    let exit = unsafe { fmi2ExitInitializationMode(fmu.c) };
    (fmu, exit)
}

/// Named real parameter values.
type Params = Vec<(&'static str, f64)>;

const REF_OUT: [&str; 10] = [
    "X_d[1]", "X_d[2]", "X_d[3]", "V_d[1]", "V_d[2]", "V_d[3]", "A_d[1]", "A_d[2]", "A_d[3]",
    "yaw_d",
];

#[test]
fn reference_outputs_equal_the_core_trajectories() {
    use uamkit_core::trajectory::TrajectoryConfig;
    let cases: Vec<(i32, Params, TrajectoryConfig)> = vec![
        (1, vec![], TrajectoryConfig::Paper),
        (
            2,
            vec![("center[1]", 0.5), ("center[2]", -1.0), ("yaw", 0.3)],
            TrajectoryConfig::Hover {
                position: [0.5, -1.0, 1.0],
                yaw: 0.3,
            },
        ),
        (
            3,
            vec![("radius", 2.0), ("omega", -0.7), ("center[3]", 2.0)],
            TrajectoryConfig::Circle {
                center: [0.0, 0.0, 2.0],
                radius: 2.0,
                omega: -0.7,
                yaw: 0.0,
            },
        ),
        (
            4,
            vec![("radius", 1.5), ("omega", 0.4), ("climb_rate", 0.25)],
            TrajectoryConfig::Helix {
                center: [0.0, 0.0, 1.0],
                radius: 1.5,
                omega: 0.4,
                climb_rate: 0.25,
                yaw: 0.0,
            },
        ),
        (
            5,
            vec![("a", 3.0), ("omega", 0.3), ("yaw", -0.2)],
            TrajectoryConfig::FigureEight {
                center: [0.0, 0.0, 1.0],
                a: 3.0,
                omega: 0.3,
                yaw: -0.2,
            },
        ),
        (
            6,
            vec![],
            TrajectoryConfig::Waypoints {
                points: vec![
                    [0.0, 0.0, 1.0],
                    [1.0, 0.0, 1.0],
                    [1.0, 1.0, 1.0],
                    [0.0, 1.0, 1.0],
                ],
                times: vec![0.0, 5.0, 10.0, 15.0],
                yaw: 0.0,
            },
        ),
    ];
    for (code, reals, config) in cases {
        let core = config.build().unwrap();
        let (fmu, exit) = reference_fmu(code, &reals);
        assert_eq!(exit, OK, "trajectory {code}");
        let mut t = 0.0;
        let mut worst: f64 = 0.0;
        for n in 0..4000 {
            if n > 0 {
                let h = [0.001, 0.0037, 0.01, 0.25][n % 4];
                assert_eq!(fmu.step(t, h), OK);
                t += h;
            }
            let want = core.eval(t);
            let got = fmu.get(&REF_OUT);
            let want = [
                want.pos[0],
                want.pos[1],
                want.pos[2],
                want.vel[0],
                want.vel[1],
                want.vel[2],
                want.acc[0],
                want.acc[1],
                want.acc[2],
                want.yaw,
            ];
            for (a, b) in got.iter().zip(want) {
                worst = worst.max((a - b).abs());
            }
        }
        assert!(worst <= 1e-12, "trajectory {code}: {worst:e}");
        assert!(t > 100.0);
    }
}

#[test]
fn reference_parameters_are_checked_with_the_fmu_names() {
    let cases: [(i32, Params, &str); 3] = [
        (3, vec![("radius", 0.0)], "`radius`"),
        (5, vec![("a", 0.0)], "`a`"),
        (6, vec![("waypoint_t[3]", 5.0)], "`waypoint_t"),
    ];
    let token = CString::new(ModelKind::Reference.table().token.clone()).unwrap();
    let name = CString::new("reference").unwrap();
    for (code, reals, field) in cases {
        let tr = vr(ModelKind::Reference, "trajectory");
        // SAFETY: valid arguments; live instance, arrays of length 1.
        unsafe {
            let c = fmi3_capturing(&name, &token);
            assert!(!c.is_null());
            assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi3SetInt64(c, &tr, 1, &i64::from(code), 1), OK);
            for (name, x) in &reals {
                let r = vr(ModelKind::Reference, name);
                assert_eq!(fmi3SetFloat64(c, &r, 1, x, 1), OK);
            }
            assert_eq!(fmi3ExitInitializationMode(c), ERROR, "{field}");
            fmi3FreeInstance(c);
        }
        let log = LOG.lock().unwrap();
        assert!(
            log.iter()
                .any(|m| m.contains("fmi3ExitInitializationMode") && m.contains(field)),
            "{field}: {log:?}"
        );
    }
}

#[test]
fn reference_state_save_restore_and_two_instances() {
    let (a, exit) = reference_fmu(4, &[("radius", 1.0)]);
    assert_eq!(exit, OK);
    let (b, exit) = reference_fmu(1, &[]);
    assert_eq!(exit, OK);
    for n in 0..100 {
        assert_eq!(a.step(n as f64 * 0.01, 0.01), OK);
        assert_eq!(b.step(n as f64 * 0.01, 0.01), OK);
    }
    let s = a.save();
    let first: Vec<Vec<f64>> = (100..200)
        .map(|n| {
            assert_eq!(a.step(n as f64 * 0.01, 0.01), OK);
            a.get(&REF_OUT)
        })
        .collect();
    a.restore(s);
    assert_eq!(a.get(&["time"]), [1.0]);
    let again: Vec<Vec<f64>> = (100..200)
        .map(|n| {
            assert_eq!(a.step(n as f64 * 0.01, 0.01), OK);
            a.get(&REF_OUT)
        })
        .collect();
    assert_eq!(first, again);
    // The other instance is the paper reference, untouched by the helix one.
    let p = uamkit_core::trajectory::paper(b.get(&["time"])[0]);
    assert_eq!(b.get(&["X_d[1]", "yaw_d"]), [p.pos[0], 0.0]);
}

// --- the plant's built-in disturbances ---------------------------------------------

/// Plant FMU parameters describing `sc`'s disturbance: scenario 2's torque (constant,
/// one sinusoid, one step) and constant force, with wind, Dryden turbulence and a gust.
fn disturbance_params() -> Vec<(&'static str, f64)> {
    vec![
        ("force_constant[1]", 0.5),
        ("force_constant[2]", 0.3),
        ("force_constant[3]", -0.2),
        ("torque_constant[1]", 0.08),
        ("torque_sin1_amplitude[1]", 0.08),
        ("torque_sin1_amplitude[2]", 0.08),
        ("torque_sin1_amplitude[3]", 0.03),
        ("torque_sin1_omega[1]", 0.5),
        ("torque_sin1_omega[2]", 0.5),
        ("torque_sin1_omega[3]", 0.3),
        ("torque_sin1_phase[2]", std::f64::consts::FRAC_PI_2),
        ("torque_step_time", 1.2345),
        ("torque_step[1]", 0.15),
        ("torque_step[2]", 0.10),
        ("torque_step[3]", 0.05),
        ("wind_mean[1]", 1.5),
        ("wind_mean[2]", -0.5),
        ("drag_coefficient", 0.4),
        ("dryden_altitude", 20.0),
        ("dryden_w20", 6.0),
        ("dryden_airspeed", 4.0),
        ("dryden_dt", 0.002),
        ("gust_t0", 0.7),
        ("gust_duration", 0.8),
        ("gust_amplitude[1]", 2.0),
        ("gust_amplitude[3]", -1.0),
    ]
}

#[test]
fn plant_disturbance_parameters_reproduce_the_native_scenario_without_inputs() {
    use uamkit_core::disturbance::{DrydenConfig, GustConfig, Profile, WindConfig};
    let mut sc = Scenario::builtin("paper-attitude-s2").unwrap();
    sc.duration = 2.5;
    let Profile::Sum { terms } = &mut sc.disturbance.torque else {
        panic!("scenario 2's torque is a sum")
    };
    let Some(Profile::Step { t0, .. }) = terms.last_mut() else {
        panic!("scenario 2's torque ends with a step")
    };
    *t0 = 1.2345;
    sc.disturbance.wind = Some(WindConfig {
        mean: [1.5, -0.5, 0.0],
        drag_coefficient: 0.4,
        dryden: Some(DrydenConfig {
            altitude: 20.0,
            w20: 6.0,
            airspeed: 4.0,
            seed: 77,
            dt: 0.002,
        }),
        gust: Some(GustConfig {
            t0: 0.7,
            duration: 0.8,
            amplitude: [2.0, 0.0, -1.0],
        }),
    });
    let log = native(&sc);
    let plant = Fmu2::new(ModelKind::Plant);
    let ctrl = Fmu2::new(ModelKind::Controller);
    ctrl.init(0.0);
    let flags = vrs(ModelKind::Plant, &["wind", "dryden", "gust"]);
    let seed = vr(ModelKind::Plant, "dryden_seed");
    // SAFETY: live instance, arrays of the given lengths.
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(plant.c, 0, 0.0, 0.0, 1, sc.duration),
            OK
        );
        assert_eq!(fmi2EnterInitializationMode(plant.c), OK);
        assert_eq!(
            fmi2SetBoolean(plant.c, flags.as_ptr(), 3, [1; 3].as_ptr()),
            OK
        );
        assert_eq!(fmi2SetInteger(plant.c, &seed, 1, &77), OK);
    }
    for (name, x) in disturbance_params() {
        assert_eq!(plant.set(&[name], &[x]), OK, "{name}");
    }
    // SAFETY: live instance.
    assert_eq!(unsafe { fmi2ExitInitializationMode(plant.c) }, OK);
    // No F_ext / tau_ext inputs: the plant evaluates the disturbance itself.
    let rows = closed_loop(&plant, &ctrl, 0, 2500);
    let worst = loop_error(&log, &rows, &plant.get(&STATE));
    assert!(worst < 1e-9, "max |FMU - native| = {worst:e}");
    // The disturbance matters: without it the run is far from the native one.
    let bare = Fmu2::new(ModelKind::Plant);
    let ctrl2 = Fmu2::new(ModelKind::Controller);
    bare.init(0.0);
    ctrl2.init(0.0);
    let rows = closed_loop(&bare, &ctrl2, 0, 2500);
    assert!(row_error(&log, 249, &rows[249]) > 1e-4);
}

#[test]
fn plant_disturbance_parameters_are_checked_by_the_core_with_fmu_names() {
    let token = CString::new(ModelKind::Plant.table().token.clone()).unwrap();
    let name = CString::new("dist").unwrap();
    let flags = vrs(ModelKind::Plant, &["wind", "gust"]);
    let dur = vr(ModelKind::Plant, "gust_duration");
    // SAFETY: valid arguments; live instance, arrays of the given lengths.
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), OK);
        assert_eq!(
            fmi3SetBoolean(c, flags.as_ptr(), 2, [1u8; 2].as_ptr(), 2),
            OK
        );
        assert_eq!(fmi3SetFloat64(c, &dur, 1, &0.0, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(logged_all(&[
            "fmi3ExitInitializationMode",
            "`gust_duration`"
        ]));
        assert_eq!(fmi3SetFloat64(c, &dur, 1, &0.5, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        fmi3FreeInstance(c);
    }
}

#[test]
fn plant_disturbance_survives_state_save_restore_and_serialization() {
    let make = || {
        let plant = Fmu2::new(ModelKind::Plant);
        let flags = vrs(ModelKind::Plant, &["wind", "dryden", "gust"]);
        // SAFETY: live instance, arrays of the given lengths.
        unsafe {
            assert_eq!(fmi2SetupExperiment(plant.c, 0, 0.0, 0.0, 1, 3.0), OK);
            assert_eq!(fmi2EnterInitializationMode(plant.c), OK);
            assert_eq!(
                fmi2SetBoolean(plant.c, flags.as_ptr(), 3, [1; 3].as_ptr()),
                OK
            );
        }
        for (name, x) in disturbance_params() {
            assert_eq!(plant.set(&[name], &[x]), OK, "{name}");
        }
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2ExitInitializationMode(plant.c) }, OK);
        plant
    };
    let run = |p: &Fmu2, from: usize, to: usize| -> Vec<Vec<f64>> {
        (from..to)
            .map(|n| {
                let y = p.get(&STATE);
                // A PD hold so that the state keeps changing but stays bounded.
                let u = [28.449, -0.3 * y[10], -0.3 * y[11], -0.3 * y[12]];
                assert_eq!(p.set(&["f", "tau[1]", "tau[2]", "tau[3]"], &u), OK);
                assert_eq!(p.step(n as f64 * 0.01, 0.01), OK);
                p.get(&STATE)
            })
            .collect()
    };
    let a = make();
    // Restored, and serialized into a fresh instance (its own parameters at their
    // defaults): the state's parameters and stop time rebuild the same disturbance and
    // turbulence.
    let (first, _) = assert_state_round_trips(&a, run, (40, 120));
    // Different from the same run without the disturbance.
    let bare = Fmu2::new(ModelKind::Plant);
    bare.init(0.0);
    run(&bare, 0, 40);
    assert_ne!(run(&bare, 40, 120), first);
}

#[test]
fn controller_derivative_form_matches_the_native_choice() {
    let mut sc = scenario()
        .with_override("controller.derivative_form", "advance-first")
        .unwrap();
    sc.duration = 1.0;
    let log = native(&sc);
    let plant = Fmu2::new(ModelKind::Plant);
    let ctrl = Fmu2::new(ModelKind::Controller);
    let form = vr(ModelKind::Controller, "derivative_form");
    // SAFETY: live instance, one value.
    unsafe {
        assert_eq!(fmi2SetupExperiment(ctrl.c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(ctrl.c), OK);
        assert_eq!(fmi2SetInteger(ctrl.c, &form, 1, &2), OK);
        assert_eq!(fmi2ExitInitializationMode(ctrl.c), OK);
    }
    plant.init(0.0);
    assert_eq!(plant.set(&LOAD_INPUTS, &S1_DISTURBANCE), OK);
    let rows = closed_loop(&plant, &ctrl, 0, 1000);
    let worst = rows
        .iter()
        .enumerate()
        .map(|(k, y)| row_error(&log, k, y))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-9,
        "advance-first: max |FMU - native| = {worst:e}"
    );
    // The default (output first) is a different run.
    let (p2, c2) = loop_pair(1.0);
    let other = closed_loop(&p2, &c2, 0, 1000);
    assert!(row_error(&log, 99, &other[99]) > 1e-9);
}

// ---- Measured outputs (issue 12 item 5) ----

const MEASURED: [&str; 16] = [
    "X_m[1]",
    "X_m[2]",
    "X_m[3]",
    "V_m[1]",
    "V_m[2]",
    "V_m[3]",
    "q_m[1]",
    "q_m[2]",
    "q_m[3]",
    "q_m[4]",
    "omega_m[1]",
    "omega_m[2]",
    "omega_m[3]",
    "acc_m[1]",
    "acc_m[2]",
    "acc_m[3]",
];

/// The paper-s1 constant disturbance as the plant's built-in disturbance parameters.
const S1_LOADS: ([&str; 6], [f64; 6]) = (
    [
        "force_constant[1]",
        "force_constant[2]",
        "force_constant[3]",
        "torque_constant[1]",
        "torque_constant[2]",
        "torque_constant[3]",
    ],
    S1_DISTURBANCE,
);

impl Fmu2 {
    /// Sets integer values (FMI 2: enumerations too).
    pub(crate) fn set_int(&self, names: &[&str], vals: &[c_int]) -> c_int {
        let r = vrs(self.kind, names);
        // SAFETY: arrays of the right length.
        unsafe { fmi2SetInteger(self.c, r.as_ptr(), r.len(), vals.as_ptr()) }
    }

    /// Initialises at t = 0 with the integer and real values set in initialization mode;
    /// returns the status of `fmi2ExitInitializationMode`.
    fn init_with(&self, ints: &[(&str, c_int)], reals: &[(&str, f64)]) -> c_int {
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK);
        }
        for (n, v) in ints {
            assert_eq!(self.set_int(&[n], &[*v]), OK, "{n}");
        }
        for (n, v) in reals {
            assert_eq!(self.set(&[n], &[*v]), OK, "{n}");
        }
        // SAFETY: live instance.
        unsafe { fmi2ExitInitializationMode(self.c) }
    }
}

/// A plant FMU with the paper-s1 disturbance and the sensing
/// parameters `ints`.
fn sensing_plant(ints: &[(&str, c_int)]) -> Fmu2 {
    let plant = Fmu2::new(ModelKind::Plant);
    let reals: Vec<(&str, f64)> = S1_LOADS.0.iter().copied().zip(S1_LOADS.1).collect();
    assert_eq!(plant.init_with(ints, &reals), OK);
    plant
}

/// The plant FMU in closed loop with the scenario's NATIVE controller fed the plant's
/// MEASURED outputs, over the inner steps `0..n` in the native loop's order (the
/// reading at `t_a`; at an outer tick the outer update; the inner update; the plant
/// step); returns every 10th step the plant's true state followed by its measured
/// outputs, and the same after the last step.
fn sensed_loop(plant: &Fmu2, sc: &Scenario, n: usize) -> Vec<Vec<f64>> {
    use uamkit_core::math::Vec3;
    use uamkit_core::plant::State;
    use uamkit_core::sim::{inner_update, outer_update, Parts};
    let parts = Parts::from_scenario(sc).unwrap();
    let mut ctrl = sc.controller.build(&parts.nominal).unwrap();
    ctrl.reset();
    let mut rows = Vec::new();
    let row = |plant: &Fmu2| {
        let mut y = plant.get(&STATE);
        y.extend(plant.get(&MEASURED));
        y
    };
    let mut thrust = 0.0;
    // The native grid: t_k + j h on the outer ticks t_k = k dt (the core's SubSteps).
    let at = |k: usize| {
        let (outer, j) = (k / 10, k % 10);
        let t_k = outer as f64 * 0.01;
        if j == 0 {
            t_k
        } else {
            t_k + j as f64 * 0.001
        }
    };
    for k in 0..n {
        let (t, t_b) = (at(k), at(k + 1));
        let y = row(plant);
        let m = State {
            x: Vec3::new(y[13], y[14], y[15]),
            v: Vec3::new(y[16], y[17], y[18]),
            q: UnitQuaternion::new_unchecked(Quaternion::new(y[19], y[20], y[21], y[22])),
            omega: Vec3::new(y[23], y[24], y[25]),
        }
        .measured(t);
        if k % 10 == 0 {
            rows.push(y);
            let r = uamkit_core::trajectory::paper(t);
            thrust = outer_update(ctrl.as_mut(), &m, &r, 0.01).unwrap().thrust;
        }
        let tau = inner_update(ctrl.as_mut(), &m, 0.001).unwrap();
        let u = [thrust, tau.x, tau.y, tau.z];
        assert_eq!(plant.set(&["f", "tau[1]", "tau[2]", "tau[3]"], &u), OK);
        assert_eq!(plant.step(t, t_b - t), OK, "plant at t = {t}");
    }
    rows.push(row(plant));
    rows
}

/// Largest difference between log row `k` (true state, then the measured columns
/// `x_m`, `v_m`, `q_m`, `omega_m`, `acc_m`) and a row of [`sensed_loop`].
fn sensed_row_error(log: &Log, k: usize, y: &[f64]) -> f64 {
    let mut e = row_error(log, k, y);
    for (col, at, n) in [
        (&log.x_m, 13, 3),
        (&log.v_m, 16, 3),
        (&log.q_m, 19, 4),
        (&log.omega_m, 23, 3),
        (&log.acc_m, 26, 3),
    ] {
        for i in 0..n {
            e = e.max((col[n * k + i] - y[at + i]).abs());
        }
    }
    e
}

#[test]
fn plant_fmu_with_mocap_sensing_reproduces_the_native_sensed_loop() {
    let mut sc = Scenario::builtin("paper-attitude-s1-mocap").unwrap();
    sc.duration = 2.0;
    let log = native(&sc);
    let plant = sensing_plant(&[("sensor_profile", 3), ("sensor_seed", 1)]);
    let rows = sensed_loop(&plant, &sc, 2000);
    assert_eq!(rows.len(), 201);
    let mut worst: f64 = 0.0;
    let mut noise: f64 = 0.0;
    for (k, y) in rows.iter().enumerate() {
        worst = worst.max(sensed_row_error(&log, k, y));
        noise = noise.max((y[13] - y[0]).abs());
    }
    // Bit for bit (the same core sensors on the same grid times), so well within 1e-9.
    assert!(worst == 0.0, "max |FMU - native| = {worst:e}");
    // The measured outputs are not the truth (1 mm position noise, 5 ms latency).
    assert!(noise > 1e-4, "X_m - X at most {noise:e}");
}

#[test]
fn without_sensing_the_measured_outputs_are_the_truth() {
    let mut sc = scenario();
    sc.duration = 0.5;
    let log = native(&sc);
    let plant = sensing_plant(&[]);
    let ideal = sensing_plant(&[("sensor_profile", 2), ("sensor_seed", 7)]);
    let rows = sensed_loop(&plant, &sc, 500);
    let ideal_rows = sensed_loop(&ideal, &sc, 500);
    let mut worst: f64 = 0.0;
    for (k, (y, yi)) in rows.iter().zip(&ideal_rows).enumerate() {
        // Exactly the true state; the profile `ideal` is bit for bit the same.
        assert_eq!(&y[13..26], &y[..13], "row {k}");
        assert_eq!(y, yi, "row {k}: ideal profile");
        // acc_m is the native log's true specific force.
        worst = worst.max(sensed_row_error(&log, k, y));
    }
    assert!(worst == 0.0, "max |FMU - native| = {worst:e}");
    // At t = 0 no thrust has been applied yet: the first reading is nearly free fall.
    assert!(rows[0][28].abs() < 1.0, "acc_m[3] = {}", rows[0][28]);
}

#[test]
fn plant_errors_of_the_core_name_fmu_variables() {
    let token = CString::new(ModelKind::Plant.table().token.clone()).unwrap();
    let name = CString::new("inertia").unwrap();
    let refs = vrs(ModelKind::Plant, &["J_b[1]", "J_b[2]", "J_b[3]"]);
    // SAFETY: valid arguments; live instance, arrays of the given lengths.
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), OK);
        // Each moment is in range, together they break the triangle inequality: the
        // core's check, reported with the FMU's variable name.
        assert_eq!(
            fmi3SetFloat64(c, refs.as_ptr(), 3, [0.01, 0.01, 0.05].as_ptr(), 3),
            OK
        );
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(LOG
            .lock()
            .unwrap()
            .iter()
            .any(|m| m.contains("invalid value for `J_b`") && !m.contains("plant.body_inertia")));
        fmi3FreeInstance(c);
    }
}

#[test]
fn sensing_parameters_are_checked_by_the_core_with_fmu_names() {
    let token = CString::new(ModelKind::Plant.table().token.clone()).unwrap();
    let name = CString::new("sense").unwrap();
    let profile = vr(ModelKind::Plant, "sensor_profile");
    let latency = vr(ModelKind::Plant, "position_latency");
    let sigma = vr(ModelKind::Plant, "sigma_position");
    // SAFETY: valid arguments; live instance, arrays of the given lengths.
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 10.0), OK);
        assert_eq!(fmi3SetInt64(c, &profile, 1, &3, 1), OK);
        // Below the declared minimum -1: refused by the set.
        assert_eq!(fmi3SetFloat64(c, &sigma, 1, &-2.0, 1), ERROR);
        // In range but not a multiple of internal_step: refused by the core's validation.
        assert_eq!(fmi3SetFloat64(c, &latency, 1, &0.0025, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(logged_all(&[
            "fmi3ExitInitializationMode",
            "invalid value for `position_latency`: 0.0025 (expected a multiple of \
                     internal_step = 0.001 s in [0, 1] s)"
        ]));
        // A profile field the FMU does not expose is named as the profile's.
        let step = vr(ModelKind::Plant, "internal_step");
        assert_eq!(fmi3SetFloat64(c, &step, 1, &0.002, 1), OK);
        assert_eq!(fmi3SetFloat64(c, &latency, 1, &0.002, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(logged(
            "invalid value for `sensor_profile` field `gyro.latency`: 0.001 (expected a multiple \
             of internal_step = 0.002 s"
        ));
        assert_eq!(fmi3SetFloat64(c, &step, 1, &0.001, 1), OK);
        // A negative value other than -1 is the core's error, named by the FMU variable.
        assert_eq!(fmi3SetFloat64(c, &latency, 1, &0.002, 1), OK);
        assert_eq!(fmi3SetFloat64(c, &sigma, 1, &-0.5, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), ERROR);
        assert!(logged_all(&["`sigma_position`", "-0.5"]));
        assert_eq!(fmi3SetFloat64(c, &sigma, 1, &0.001, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        // A step off the internal grid is refused (the sensors tick on it).
        let mut st = std::ptr::null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut st), ERROR);
        assert!(logged("not supported with sensing on"));
        let (mut ev, mut term, mut early, mut last) = (0u8, 0u8, 0u8, 0.0);
        assert_eq!(
            fmi3DoStep(c, 0.0, 0.0015, 1, &mut ev, &mut term, &mut early, &mut last),
            DISCARD
        );
        assert!(logged_all(&[
            "with sensing on",
            "multiples of internal_step"
        ]));
        fmi3FreeInstance(c);
    }
}

#[test]
fn fmu_states_with_sensing_on_are_refused_and_work_without() {
    let plant = sensing_plant(&[("sensor_profile", 3)]);
    assert_eq!(plant.step(0.0, 0.01), OK);
    let mut s = std::ptr::null_mut();
    // SAFETY: live instance, writable pointer.
    assert_eq!(unsafe { fmi2GetFMUstate(plant.c, &mut s) }, ERROR);
    assert!(s.is_null());
    // Sensing off: save, run, restore and rerun repeat bit for bit, measured outputs
    // included.
    let plant = sensing_plant(&[]);
    assert_eq!(plant.step(0.0, 0.01), OK);
    let saved = plant.save();
    let run = |p: &Fmu2| {
        assert_eq!(p.set(&["f"], &[30.0]), OK);
        assert_eq!(p.step(0.01, 0.02), OK);
        p.get(&MEASURED)
    };
    let first = run(&plant);
    plant.restore(saved);
    assert_eq!(run(&plant), first);
}

#[test]
fn controller_gains_are_refused_at_the_set_with_the_scenario_message() {
    // The scenario path refuses rho1 = 2e6 (the magnitude cap) and rho1 = 0 (`> 0`, which
    // FMI's inclusive `min` cannot state); the FMU refuses both at the set, with the same
    // message, and keeps the old value.
    let sc = Scenario::builtin("paper-attitude-s1").unwrap();
    let cases = [
        ("rho1", 2e6, override_error(&sc, "controller.rho1", "2e6")),
        ("rho1", 0.0, override_error(&sc, "controller.rho1", "0.0")),
        (
            "lambda[2]",
            -1.0,
            override_error(&sc, "controller.lambda[1]", "-1.0"),
        ),
    ];
    assert_eq!(
        cases[0].2,
        "invalid value for `controller.rho1`: 2e6 (expected a gain of magnitude <= 1e6 \
         (larger gains overflow the commands))"
    );
    assert_eq!(
        cases[1].2,
        "invalid value for `controller.rho1`: 0 (expected a finite number > 0)"
    );
    let token = CString::new(ModelKind::Controller.table().token.clone()).unwrap();
    let name = CString::new("gains").unwrap();
    // SAFETY: valid arguments; the instance is freed at the end.
    unsafe {
        let c = fmi3_capturing(&name, &token);
        assert!(!c.is_null());
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_refused_at_the_set(c, &cases);
        // Within the rule: accepted (1e6 itself is allowed, as in a scenario).
        let r = vr(ModelKind::Controller, "rho1");
        assert_eq!(fmi3SetFloat64(c, &r, 1, &1e6, 1), OK);
        assert_eq!(fmi3SetFloat64(c, &r, 1, &0.6, 1), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        fmi3FreeInstance(c);
    }
    // FMI 2: the same check on fmi2SetReal (the SE(3) gain k_x below -1e6: the rule
    // `> 0` speaks first, as in a scenario).
    let fmu = Fmu2::new(ModelKind::Controller);
    assert_eq!(fmu.set(&["rho1"], &[2e6]), ERROR);
    assert_eq!(fmu.set(&["k_x"], &[-2e6]), ERROR);
    assert_eq!(
        fmu.set(&["tilt_max"], &[std::f64::consts::FRAC_PI_2]),
        ERROR
    );
    assert_eq!(fmu.set(&["thrust_max"], &[1.0]), ERROR);
    assert_eq!(fmu.set(&["thrust_max"], &[1.5]), OK);
}

#[test]
fn controller_gain_variables_are_the_catalogue() {
    use uamkit_core::control::catalogue::{GainKind, Value};
    use uamkit_core::control::registry::KINDS;
    let t = ModelKind::Controller.table();
    let gains = crate::vars::controller_gains();
    // Every gain of every controller has its variable, with its default as start value,
    // its unit and the bounds of its rule.
    for k in KINDS {
        for spec in k.gains {
            let g = t.vars[t.vr(spec.name)].group;
            let declared = g.gain.expect("a gain variable");
            assert_eq!(
                (
                    declared.name,
                    declared.kind,
                    declared.default,
                    declared.rule
                ),
                (spec.name, spec.kind, spec.default, spec.rule)
            );
            assert_eq!(g.unit, crate::vars::fmi_unit(spec.unit), "{}", spec.name);
            let (len, start): (usize, Vec<f64>) = match spec.default {
                Value::Float(x) => (0, vec![x]),
                Value::Vector3(a) => (3, a.to_vec()),
                Value::Switch(b) => (0, vec![f64::from(u8::from(b))]),
                Value::Choice(i) => (0, vec![(i + 1) as f64]),
            };
            assert_eq!(g.len, len, "{}", spec.name);
            assert_eq!(g.start, start.as_slice(), "{}", spec.name);
            if matches!(spec.kind, GainKind::Float | GainKind::Vector3) {
                assert_eq!(g.min, spec.rule.min().map(|b| b.value), "{}", spec.name);
                assert_eq!(g.max, spec.rule.max().map(|b| b.value), "{}", spec.name);
                assert!(g.max.unwrap() <= uamkit_core::control::MAX_GAIN);
            }
            let users = &gains.iter().find(|(s, _)| s.name == spec.name).unwrap().1;
            let who = if users.len() == KINDS.len() {
                "Every controller"
            } else {
                k.label
            };
            assert!(
                g.description.contains(who),
                "{}: {}",
                spec.name,
                g.description
            );
        }
    }
    // ... and nothing else follows the shared parameters: the gain groups are the
    // catalogue's names, once each, in the order the value references had before the
    // catalogue (the choices last).
    let names: Vec<&str> = gains.iter().map(|(s, _)| s.name).collect();
    let first = t.vr("lambda");
    let after: Vec<&str> = ModelKind::Controller
        .groups()
        .iter()
        .filter(|g| g.gain.is_some() && !g.arm_gain)
        .map(|g| g.base)
        .collect();
    assert_eq!(after, names);
    assert_eq!(
        (first, t.vr("rho1"), t.vr("k_x"), t.vr("derivative_form")),
        (48, 52, 75, 124)
    );
    // The arm controller's variables follow (the flight controller's value references
    // are those of the model without them).
    assert_eq!(t.vr("theta"), 125);
    assert_eq!(names.last(), Some(&"derivative_form"));
}

/// Every output of the Co-Simulation plant, in table order.
fn plant_outputs() -> Vec<&'static str> {
    ModelKind::Plant
        .table()
        .vars
        .iter()
        .filter(|v| v.group.causality == crate::vars::Causality::Output)
        .map(|v| v.name.as_str())
        .collect()
}

#[test]
fn outputs_written_when_read_are_those_of_every_step() {
    // The outputs after a doStep are written only when a get reads them (the measured
    // ones, with the true reading's extra derivative, only when one of them is read):
    // whatever is read when, and an FMU state saved with no get since the step, the
    // numbers are those of reading everything after every step.
    let inputs = ["f", "tau[1]", "tau[2]", "F_ext[3]"];
    let u = |k: usize| [30.0 + k as f64 * 0.1, 0.01, -0.02 * k as f64, 0.3];
    let all = plant_outputs();
    let (eager, lazy) = (Fmu2::new(ModelKind::Plant), Fmu2::new(ModelKind::Plant));
    eager.init(0.0);
    lazy.init(0.0);
    let mut saved = std::ptr::null_mut();
    let mut at_save = Vec::new();
    for k in 0..6 {
        let t = k as f64 * 0.01;
        assert_eq!(eager.set(&inputs, &u(k)), OK);
        assert_eq!(lazy.set(&inputs, &u(k)), OK);
        assert_eq!(eager.step(t, 0.01), OK);
        assert_eq!(lazy.step(t, 0.01), OK);
        let want = eager.get(&all);
        match k {
            // only true outputs, then a measured one: both as the eager reading
            1 => {
                let at = |n: &str| want[all.iter().position(|a| *a == n).unwrap()];
                assert_eq!(
                    lazy.get(&["X[3]", "euler[1]"]),
                    [at("X[3]"), at("euler[1]")]
                );
                assert_eq!(lazy.get(&["acc_m[3]"]), [at("acc_m[3]")]);
                assert_eq!(lazy.get(&["mass", "V_m[2]"]), [at("mass"), at("V_m[2]")]);
            }
            // an FMU state saved with no get since the step
            2 => {
                saved = lazy.save();
                at_save = want.clone();
            }
            // nothing read at all
            3 | 4 => {}
            _ => assert_eq!(lazy.get(&all), want),
        }
    }
    lazy.restore(saved);
    assert_eq!(lazy.get(&all), at_save, "the outputs of the saved state");
    assert!(at_save.iter().all(|x| x.is_finite()));
}
