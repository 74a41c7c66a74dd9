//! In-process tests of the plant's FMI 2.0 Model Exchange entry points.

use std::ffi::{c_int, c_void, CString};

use uamkit_core::arm::ArmConfig;
use uamkit_core::math::Vec3;
use uamkit_core::plant::{Input, Payload, Plant, PlantConfig, State};

use crate::fmi2::*;
use crate::me::{derivatives, indicators, NX, NZ};
use crate::tests::{self, ERROR, OK};
use crate::vars::ModelKind;

fn vr(name: &str) -> u32 {
    tests::vr(ModelKind::Plant, name)
}

fn instantiate(kind: ModelKind, fmu_type: c_int) -> *mut c_void {
    tests::fmi2_instance(kind, "me", fmu_type)
}

/// A plant instance for Model Exchange, driven through the C functions.
struct Me {
    c: *mut c_void,
}

impl Me {
    /// Instantiated, `reals` set (`actuators` as its integer), initialized: in Event
    /// Mode at t = 0.
    fn new(reals: &[(&str, f64)]) -> Me {
        let c = instantiate(ModelKind::Plant, 0);
        assert!(!c.is_null());
        let me = Me { c };
        // SAFETY: live instance.
        unsafe {
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(c), OK);
        }
        for (n, x) in reals {
            let (r, i) = ([vr(n)], [*x as c_int]);
            let st = match ModelKind::Plant.table().vars[r[0] as usize].group.kind {
                // SAFETY: arrays of length 1.
                crate::vars::Kind::Integer => unsafe {
                    fmi2SetInteger(c, r.as_ptr(), 1, i.as_ptr())
                },
                // SAFETY: arrays of length 1.
                crate::vars::Kind::Boolean => unsafe {
                    fmi2SetBoolean(c, r.as_ptr(), 1, i.as_ptr())
                },
                crate::vars::Kind::Real => me.set(n, *x),
            };
            assert_eq!(st, OK, "{n}");
        }
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2ExitInitializationMode(c) }, OK);
        me
    }

    fn set(&self, name: &str, x: f64) -> c_int {
        let r = [vr(name)];
        // SAFETY: arrays of length 1.
        unsafe { fmi2SetReal(self.c, r.as_ptr(), 1, &x) }
    }

    fn get_vrs(&self, r: &[u32]) -> Vec<f64> {
        let mut out = vec![0.0; r.len()];
        // SAFETY: arrays of the right length.
        let st = unsafe { fmi2GetReal(self.c, r.as_ptr(), r.len(), out.as_mut_ptr()) };
        assert_eq!(st, OK);
        out
    }

    /// `fmi2NewDiscreteStates`: the next event time.
    fn event_update(&self) -> Option<f64> {
        let mut info = Fmi2EventInfo {
            new_discrete_states_needed: 1,
            terminate_simulation: 1,
            nominals_changed: 1,
            values_changed: 1,
            next_event_time_defined: 0,
            next_event_time: 0.0,
        };
        // SAFETY: live instance, writable info.
        assert_eq!(unsafe { fmi2NewDiscreteStates(self.c, &mut info) }, OK);
        assert_eq!(info.new_discrete_states_needed, 0);
        assert_eq!(info.terminate_simulation, 0);
        (info.next_event_time_defined != 0).then_some(info.next_event_time)
    }

    fn continuous(&self) {
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2EnterContinuousTimeMode(self.c) }, OK);
    }

    fn event_mode(&self) {
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2EnterEventMode(self.c) }, OK);
    }

    fn set_time(&self, t: f64) {
        // SAFETY: live instance.
        assert_eq!(unsafe { fmi2SetTime(self.c, t) }, OK);
    }

    fn states(&self) -> [f64; NX] {
        let mut x = [0.0; NX];
        // SAFETY: 13 writable values.
        assert_eq!(
            unsafe { fmi2GetContinuousStates(self.c, x.as_mut_ptr(), NX) },
            OK
        );
        x
    }

    fn indicators(&self) -> [f64; NZ] {
        let mut z = [0.0; NZ];
        // SAFETY: 8 writable values.
        assert_eq!(
            unsafe { fmi2GetEventIndicators(self.c, z.as_mut_ptr(), NZ) },
            OK
        );
        z
    }

    fn set_states(&self, x: &[f64; NX]) -> c_int {
        // SAFETY: 13 readable values.
        unsafe { fmi2SetContinuousStates(self.c, x.as_ptr(), NX) }
    }

    fn derivatives(&self) -> [f64; NX] {
        let mut dx = [0.0; NX];
        // SAFETY: 13 writable values.
        assert_eq!(
            unsafe { fmi2GetDerivatives(self.c, dx.as_mut_ptr(), NX) },
            OK
        );
        dx
    }

    /// `fmi2CompletedIntegratorStep`: (enterEventMode, terminateSimulation).
    fn completed(&self) -> (c_int, c_int) {
        let (mut e, mut t) = (7, 7);
        // SAFETY: live instance, writable flags.
        assert_eq!(
            unsafe { fmi2CompletedIntegratorStep(self.c, 1, &mut e, &mut t) },
            OK
        );
        (e, t)
    }
}

impl Drop for Me {
    fn drop(&mut self) {
        // SAFETY: instantiated by us.
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// A state away from hover: tilted, moving, rotating, with a quaternion slightly off
/// the unit sphere (as an integrator's stage state is).
fn state_vector() -> [f64; NX] {
    let q = [0.98, 0.1, -0.15, 0.05];
    // The joint entries are inert with the default prescribed arm.
    [
        0.3, -0.2, 1.1, 0.4, -0.7, 0.2, q[0], q[1], q[2], q[3], 0.3, -0.4, 0.25, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0,
    ]
}

fn core_state(y: &[f64; NX]) -> State {
    use nalgebra::{Quaternion, UnitQuaternion};
    State {
        x: Vec3::new(y[0], y[1], y[2]),
        v: Vec3::new(y[3], y[4], y[5]),
        q: UnitQuaternion::new_unchecked(Quaternion::new(y[6], y[7], y[8], y[9])),
        omega: Vec3::new(y[10], y[11], y[12]),
    }
}

const T_GRASP: f64 = 2.5;
const STEP_TIME: f64 = 1.2345;

fn params() -> Vec<(&'static str, f64)> {
    vec![
        ("payload_mass", 1.0),
        ("t_grasp", T_GRASP),
        ("torque_step_time", STEP_TIME),
        ("torque_step[1]", 0.15),
        ("torque_step[3]", 0.05),
    ]
}

fn set_inputs(me: &Me) {
    for (n, x) in [
        ("f", 31.0),
        ("tau[1]", 0.02),
        ("tau[2]", -0.01),
        ("tau[3]", 0.005),
        ("F_ext[1]", 0.5),
        ("F_ext[3]", -0.2),
        ("tau_ext[2]", 0.03),
    ] {
        assert_eq!(me.set(n, x), OK, "{n}");
    }
}

/// The core plant's derivative at `t` for the inputs of [`set_inputs`] and the torque
/// step of [`params`] (on from `STEP_TIME`).
fn core_derivative(t: f64, y: &[f64; NX]) -> Vec<f64> {
    let mut plant = Plant::new(
        &PlantConfig::default(),
        &ArmConfig::default(),
        &Payload {
            mass: 1.0,
            t_grasp: T_GRASP,
        },
    )
    .unwrap();
    let u = Input {
        thrust: 31.0,
        torque: Vec3::new(0.02, -0.01, 0.005),
    };
    let step = if t >= STEP_TIME {
        Vec3::new(0.15, 0.0, 0.05)
    } else {
        Vec3::zeros()
    };
    let f = Vec3::new(0.5, 0.0, -0.2);
    let tau = Vec3::new(0.0, 0.03, 0.0) + step;
    let d = plant.derivative(t, &core_state(y), &u, &f, &tau).unwrap();
    // The joint states of the prescribed arm are inert.
    let mut out = d.as_slice().to_vec();
    out.extend([0.0; NX - 13]);
    out
}

/// A plant with [`params`] past its initial event update (which announces the first
/// event, the torque step) in Continuous-Time Mode, the inputs of [`set_inputs`] set,
/// and the state of [`state_vector`] (not set yet).
fn continuous_with_inputs() -> (Me, [f64; NX]) {
    let me = Me::new(&params());
    assert_eq!(me.event_update(), Some(STEP_TIME));
    me.continuous();
    set_inputs(&me);
    (me, state_vector())
}

#[test]
fn derivatives_are_the_core_plant_derivative_bit_for_bit() {
    let (me, y) = continuous_with_inputs();
    // (before the first event: the model sees no later time until the event is handled)
    for t in [0.0, 0.7, 1.2] {
        me.set_time(t);
        assert_eq!(me.set_states(&y), OK);
        assert_eq!(me.derivatives().to_vec(), core_derivative(t, &y), "t = {t}");
    }
    // The derivative variables of the model description give the same numbers.
    let ders: Vec<u32> = derivatives(ModelKind::Plant).iter().map(|d| d.vr).collect();
    assert_eq!(me.get_vrs(&ders), me.derivatives().to_vec());
    // der(X) = V exactly; the outputs are those of the state set.
    assert_eq!(&me.derivatives()[..3], &y[3..6]);
    assert_eq!(me.get_vrs(&[vr("X[1]"), vr("omega[3]")]), vec![y[0], y[12]]);
}

#[test]
fn time_events_are_announced_and_switch_the_model_exactly_there() {
    let (me, y) = continuous_with_inputs();
    assert_eq!(me.set_states(&y), OK);
    // Reaching the event in continuous time: the left limit (no step yet).
    me.set_time(STEP_TIME);
    let before = core_derivative(below(STEP_TIME), &y);
    assert_eq!(me.derivatives().to_vec(), before);
    // The event: the step applies, the next event is the grasp.
    me.event_mode();
    assert_eq!(me.event_update(), Some(T_GRASP));
    me.continuous();
    let after = core_derivative(STEP_TIME, &y);
    assert_eq!(me.derivatives().to_vec(), after);
    assert_ne!(
        before, after,
        "the torque step changes the rates' derivative"
    );
    // At the grasp: the mass before the event is the empty one, after it the loaded one.
    me.set_time(T_GRASP);
    let mass = vr("mass");
    let m0 = me.get_vrs(&[mass])[0];
    assert_eq!(
        me.derivatives().to_vec(),
        core_derivative(below(T_GRASP), &y)
    );
    me.event_mode();
    assert_eq!(me.event_update(), None);
    me.continuous();
    let m1 = me.get_vrs(&[mass])[0];
    assert!((m1 - m0 - 1.0).abs() < 1e-12, "mass {m0} -> {m1}");
    assert_eq!(me.derivatives().to_vec(), core_derivative(T_GRASP, &y));
}

#[test]
fn states_round_trip_and_completed_steps_renormalise_the_quaternion() {
    let me = Me::new(&[]);
    assert_eq!(me.event_update(), None);
    // The start state: X0 = 0, the unit quaternion, at rest.
    let x0 = me.states();
    assert_eq!(x0[6], 1.0);
    me.continuous();
    let y = state_vector();
    assert_eq!(me.set_states(&y), OK);
    assert_eq!(me.states(), y, "set/get is bit for bit");
    assert_eq!(me.completed(), (0, 0));
    let z = me.states();
    let n: f64 = z[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((n - 1.0).abs() < 1e-15, "|q| = {n}");
    let n0: f64 = y[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
    for i in 6..10 {
        assert!((z[i] - y[i] / n0).abs() < 1e-15);
    }
    assert_eq!(&z[..6], &y[..6]);
    assert_eq!(&z[10..], &y[10..]);
    let mut nominal = [0.0; NX];
    // SAFETY: 13 writable values.
    let st = unsafe { fmi2GetNominalsOfContinuousStates(me.c, nominal.as_mut_ptr(), NX) };
    assert_eq!((st, nominal), (OK, [1.0; NX]));
    // ideal actuators: the indicators never change sign
    assert_eq!(me.indicators(), [1.0; NZ]);
}

#[test]
fn rotor_saturation_switches_at_the_state_events_the_indicators_locate() {
    // rotor mode, thrust limits [1, 9] N
    let me = Me::new(&[
        ("actuators", 2.0),
        ("rotor_thrust_min", 1.0),
        ("rotor_thrust_max", 9.0),
    ]);
    let rotors = |r: [f64; 4]| {
        for (i, x) in r.iter().enumerate() {
            assert_eq!(me.set(&format!("rotor[{}]", i + 1), *x), OK);
        }
    };
    // V̇_z of the hovering vehicle at rest for a total thrust (level: V̇_z = T/m - g).
    let vz_dot = |me: &Me| me.derivatives()[5];
    rotors([5.0, 5.0, 5.0, 5.0]);
    me.event_update();
    me.continuous();
    let free = vz_dot(&me);
    assert_eq!(
        me.indicators()[..8],
        [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
    );
    // No joint limits (a prescribed arm): those indicators never change sign.
    assert_eq!(me.indicators()[8..], [1.0; 6]);
    // In Continuous-Time Mode rotor 1 passes its maximum: the indicator changes sign,
    // the thrust still follows the free mode (smooth for the integrator) ...
    rotors([10.0, 5.0, 5.0, 0.5]);
    let z = me.indicators();
    assert_eq!(z[..8], [9.0, -1.0, 4.0, 4.0, 4.0, 4.0, -0.5, 8.5]);
    let unclamped = vz_dot(&me);
    // ... and switches at the event: rotor 1 held at 9 N, rotor 4 at 1 N
    me.event_mode();
    me.event_update();
    me.continuous();
    let clamped = vz_dot(&me);
    // total thrust: free 20 N, unclamped 20.5 N, clamped 9 + 5 + 5 + 1 = 20 N
    let per_newton = (unclamped - free) / 0.5;
    assert!(per_newton > 0.0);
    assert!((clamped - free).abs() < 1e-12, "{clamped} vs {free}");
    // the indicators keep their sign while saturated; back inside, free again at the
    // next event
    assert_eq!(me.indicators(), z);
    rotors([7.0, 5.0, 5.0, 3.0]);
    assert!(
        (vz_dot(&me) - free).abs() < 1e-12,
        "still saturated: 9 + 5 + 5 + 1"
    );
    me.event_mode();
    me.event_update();
    me.continuous();
    assert!((vz_dot(&me) - free).abs() < 1e-12, "7 + 5 + 5 + 3 = 20 N");
    rotors([7.5, 5.0, 5.0, 3.0]);
    assert!((vz_dot(&me) - free - per_newton * 0.5).abs() < 1e-9);
    // the indicators are gettable by value reference too
    let vrs: Vec<u32> = indicators(ModelKind::Plant).iter().map(|z| z.vr).collect();
    assert_eq!(me.get_vrs(&vrs), me.indicators().to_vec());
    assert_eq!(
        indicators(ModelKind::Plant)
            .iter()
            .map(|z| z.name.as_str())
            .take(3)
            .collect::<Vec<_>>(),
        [
            "rotor_margin_min[1]",
            "rotor_margin_max[1]",
            "rotor_margin_min[2]"
        ]
    );
}

#[test]
fn a_diverged_state_asks_to_terminate() {
    let me = Me::new(&[("bound_position", 10.0)]);
    me.event_update();
    me.continuous();
    let mut y = state_vector();
    y[0] = 11.0;
    assert_eq!(me.set_states(&y), OK);
    assert_eq!(me.completed(), (0, 1));
}

#[test]
fn model_exchange_refuses_illegal_sequences_and_bad_arguments() {
    // Only the plant offers Model Exchange.
    for kind in [
        ModelKind::Controller,
        ModelKind::Trivial,
        ModelKind::Reference,
    ] {
        assert!(instantiate(kind, 0).is_null(), "{kind:?}");
    }
    assert!(instantiate(ModelKind::Plant, 2).is_null());
    let me = Me::new(&[]);
    let y = state_vector();
    // Event Mode: no states set, no doStep, no completed step.
    assert_eq!(me.set_states(&y), ERROR);
    // SAFETY: live instance.
    unsafe {
        assert_eq!(fmi2DoStep(me.c, 0.0, 0.001, 1), ERROR);
        assert_eq!(fmi2EnterEventMode(me.c), ERROR);
    }
    me.event_update();
    me.continuous();
    // Wrong counts, non-finite values.
    let mut dx = [0.0; NX];
    // SAFETY: the arrays are at least as long as the counts passed.
    unsafe {
        assert_eq!(fmi2GetDerivatives(me.c, dx.as_mut_ptr(), 12), ERROR);
        assert_eq!(fmi2SetContinuousStates(me.c, y.as_ptr(), 12), ERROR);
        assert_eq!(fmi2GetEventIndicators(me.c, dx.as_mut_ptr(), 1), ERROR);
        assert_eq!(fmi2SetTime(me.c, f64::NAN), ERROR);
        assert_eq!(fmi2NewDiscreteStates(me.c, std::ptr::null_mut()), ERROR);
    }
    assert_eq!(me.set_states(&y), OK);
    let mut bad = y;
    bad[3] = f64::INFINITY;
    assert_eq!(me.set_states(&bad), ERROR);
    assert_eq!(me.states(), y, "a refused set changes nothing");
    // A parameter is fixed after initialization; an input is settable in both modes.
    assert_eq!(me.set("body_mass", 2.0), ERROR);
    assert_eq!(me.set("f", 25.0), OK);
    // A Co-Simulation instance has no Model Exchange.
    let cs = instantiate(ModelKind::Plant, 1);
    // SAFETY: live instance (freed below).
    unsafe {
        assert_eq!(fmi2SetupExperiment(cs, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(cs), OK);
        assert_eq!(fmi2GetDerivatives(cs, dx.as_mut_ptr(), NX), ERROR);
        assert_eq!(fmi2ExitInitializationMode(cs), OK);
        assert_eq!(fmi2SetTime(cs, 0.5), ERROR);
        fmi2FreeInstance(cs);
    }
    // Sensing needs the Co-Simulation grid.
    let c = instantiate(ModelKind::Plant, 0);
    let sensor = [vr("sensor_profile")];
    // SAFETY: live instance (freed below), arrays of length 1.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        assert_eq!(fmi2SetInteger(c, sensor.as_ptr(), 1, &3), OK);
        assert_eq!(fmi2ExitInitializationMode(c), ERROR);
        fmi2FreeInstance(c);
    }
}

/// The largest float below `t > 0`.
fn below(t: f64) -> f64 {
    f64::from_bits(t.to_bits() - 1)
}

#[test]
fn a_co_simulation_instance_reads_the_derivatives_without_changing_anything() {
    // (masters such as libcosim observe every Real variable, the derivatives too)
    let ders: Vec<u32> = derivatives(ModelKind::Plant).iter().map(|d| d.vr).collect();
    let states: Vec<u32> = derivatives(ModelKind::Plant)
        .iter()
        .map(|d| d.state_vr)
        .collect();
    let run = |read: bool| {
        let c = instantiate(ModelKind::Plant, 1);
        let r = [vr("tau[1]")];
        let mut x = [0.0; NX];
        let mut dx = [0.0; NX];
        // SAFETY: live instance (freed below), arrays of the lengths passed.
        unsafe {
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(fmi2EnterInitializationMode(c), OK);
            assert_eq!(fmi2ExitInitializationMode(c), OK);
            assert_eq!(fmi2SetReal(c, r.as_ptr(), 1, &0.01), OK);
            for k in 0..20 {
                assert_eq!(fmi2DoStep(c, k as f64 * 0.01, 0.01, 1), OK);
                if read {
                    assert_eq!(fmi2GetReal(c, ders.as_ptr(), NX, dx.as_mut_ptr()), OK);
                }
            }
            assert_eq!(fmi2GetReal(c, states.as_ptr(), NX, x.as_mut_ptr()), OK);
            if read {
                // der(X) = V at the communication point; the rates are speeding up
                assert_eq!(&dx[..3], &x[3..6]);
                assert!(dx[10] > 0.0);
            }
            fmi2FreeInstance(c);
        }
        x
    };
    assert_eq!(run(true), run(false));
}

/// An FMI 3 Model Exchange instance of the model with `token` (NULL when refused).
fn instantiate3(token: &str) -> *mut c_void {
    let name = CString::new("me3").unwrap();
    let token = CString::new(token).unwrap();
    // SAFETY: valid arguments, no logger.
    unsafe { tests::fmi3_instance(tests::Fmi3Interface::ModelExchange, &name, &token, None) }
}

#[test]
fn fmi3_model_exchange_gives_the_fmi2_derivatives_and_events() {
    use crate::fmi3::*;
    for kind in [
        ModelKind::Controller,
        ModelKind::Trivial,
        ModelKind::Reference,
    ] {
        assert!(instantiate3(&kind.table().token).is_null(), "{kind:?}");
    }
    assert!(instantiate3("{bogus}").is_null());
    let c = instantiate3(&ModelKind::Plant.table().token);
    assert!(!c.is_null());
    let y = state_vector();
    let mut dx = [0.0; NX];
    let mut x = [0.0; NX];
    let (mut a, mut b, mut cc, mut d, mut defined, mut next) = (9u8, 9u8, 9u8, 9u8, 9u8, -1.0);
    let mut n = 0usize;
    // SAFETY: live instance (freed below), arrays and out-pointers of the sizes passed.
    unsafe {
        // before initialization the derivatives are those of the start state (FMI 3
        // allows gets in Instantiated)
        let ders: Vec<u32> = derivatives(ModelKind::Plant).iter().map(|d| d.vr).collect();
        assert_eq!(
            fmi3GetFloat64(c, ders.as_ptr(), NX, dx.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(&dx[..3], &[0.0; 3][..], "at rest");
        assert!(
            dx[3..6].iter().all(|a| a.abs() < 1e-3),
            "about trimmed: {dx:?}"
        );
        assert_eq!(fmi3GetNumberOfContinuousStates(c, &mut n), OK);
        assert_eq!(n, NX);
        assert_eq!(fmi3GetNumberOfEventIndicators(c, &mut n), OK);
        assert_eq!(n, NZ);
        // an event indicator depends on its rotor input alone
        let z1 = indicators(ModelKind::Plant)[1].vr;
        assert_eq!(fmi3GetNumberOfVariableDependencies(c, z1, &mut n), OK);
        assert_eq!(n, 1);
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
        for (name, v) in params() {
            let r = [vr(name)];
            assert_eq!(fmi3SetFloat64(c, r.as_ptr(), 1, &v, 1), OK, "{name}");
        }
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        // Event Mode: no continuous states set there
        assert_eq!(fmi3SetContinuousStates(c, y.as_ptr(), NX), ERROR);
        let mut update = || {
            assert_eq!(
                fmi3UpdateDiscreteStates(
                    c,
                    &mut a,
                    &mut b,
                    &mut cc,
                    &mut d,
                    &mut defined,
                    &mut next
                ),
                OK
            );
            assert_eq!((a, b, cc, d), (0, 0, 0, 0));
            (defined != 0).then_some(next)
        };
        assert_eq!(update(), Some(STEP_TIME));
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        assert_eq!(fmi3SetContinuousStates(c, y.as_ptr(), NX), OK);
        assert_eq!(fmi3GetContinuousStates(c, x.as_mut_ptr(), NX), OK);
        assert_eq!(x, y);
        assert_eq!(fmi3SetTime(c, 0.7), OK);
        // (the inputs at their start values: hover thrust, no torque)
        let u = [vr("f")];
        let mut f = 0.0;
        assert_eq!(fmi3GetFloat64(c, u.as_ptr(), 1, &mut f, 1), OK);
        assert_eq!(
            fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(&dx[..3], &y[3..6]);
        let ders: Vec<u32> = derivatives(ModelKind::Plant).iter().map(|d| d.vr).collect();
        let mut via_get = [0.0; NX];
        assert_eq!(
            fmi3GetFloat64(c, ders.as_ptr(), NX, via_get.as_mut_ptr(), NX),
            OK
        );
        assert_eq!(via_get, dx);
        assert_eq!(fmi3EnterEventMode(c), OK);
        assert_eq!(fmi3SetTime(c, STEP_TIME), OK);
        assert_eq!(update(), Some(T_GRASP));
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        let (mut e, mut t) = (9u8, 9u8);
        assert_eq!(fmi3CompletedIntegratorStep(c, 1, &mut e, &mut t), OK);
        assert_eq!((e, t), (0, 0));
        assert_eq!(fmi3GetContinuousStates(c, x.as_mut_ptr(), NX), OK);
        let norm: f64 = x[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-15);
        let mut z = [0.0; NZ];
        assert_eq!(fmi3GetEventIndicators(c, z.as_mut_ptr(), NZ), OK);
        assert_eq!(z, [1.0; NZ]);
        assert_eq!(fmi3GetEventIndicators(c, z.as_mut_ptr(), 0), ERROR);
        assert_eq!(
            fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), 3),
            ERROR
        );
        let mut early = 0u8;
        assert_eq!(
            fmi3DoStep(c, 0.0, 0.001, 0, &mut e, &mut t, &mut early, &mut f),
            ERROR
        );
        assert_eq!(fmi3Terminate(c), OK);
        fmi3FreeInstance(c);
    }
}

/// The torque-actuated plant's 19 states away from rest: the base of [`state_vector`]
/// and moving joints.
fn actuated_state() -> [f64; NX] {
    let mut y = state_vector();
    y[13..].copy_from_slice(&[0.2, -1.1, 0.9, 0.3, -0.4, 0.7]);
    y
}

#[test]
fn actuated_derivatives_are_the_core_full_derivative_bit_for_bit() {
    use uamkit_core::arm::actuation::Actuation;
    use uamkit_core::plant::floating::FloatingState;
    use uamkit_core::plant::{HeldLoads, StateBounds, ThrustLine};
    use uamkit_core::sim::Stepper;
    let me = Me::new(&[("arm_actuation", 2.0), ("thrust_line", 2.0)]);
    me.event_update();
    me.continuous();
    let u = [31.0, 0.02, -0.01, 0.005];
    for (n, x) in ["f", "tau[1]", "tau[2]", "tau[3]"].iter().zip(u) {
        assert_eq!(me.set(n, x), OK);
    }
    // Joint 2's command beyond the drive limit (4.1 N·m): clamped.
    let tau_joint = [0.3, -6.0, 1.2];
    for (j, x) in tau_joint.iter().enumerate() {
        assert_eq!(me.set(&format!("tau_joint[{}]", j + 1), *x), OK);
    }
    let f_ext = Vec3::new(0.5, 0.0, -0.2);
    assert_eq!(me.set("F_ext[1]", f_ext.x), OK);
    assert_eq!(me.set("F_ext[3]", f_ext.z), OK);
    let y = actuated_state();
    me.set_time(0.4);
    assert_eq!(me.set_states(&y), OK);
    assert_eq!(me.states(), y);
    let got = me.derivatives();
    // The core: the same plant, state and inputs through the one stepper.
    let config = PlantConfig {
        thrust_line: ThrustLine::AtBodyOrigin,
        ..PlantConfig::default()
    };
    let arm = ArmConfig {
        actuation: Actuation::Torque,
        ..ArmConfig::default()
    };
    let payload = Payload {
        mass: 1.0,
        t_grasp: 0.0,
    };
    let plant = Plant::new(&config, &arm, &payload).unwrap();
    let base = core_state(&y);
    let mut st = Stepper::new(plant, base, vec![], 0.0, 1.0, StateBounds::default()).unwrap();
    let fs = FloatingState::new(&base, &y[13..16], &y[16..19]).unwrap();
    st.set_full_state(fs, 0.4).unwrap();
    st.set_joint_command(&tau_joint).unwrap();
    let input = Input {
        thrust: u[0],
        torque: Vec3::new(u[1], u[2], u[3]),
    };
    let mut loads = HeldLoads {
        force: f_ext,
        torque: Vec3::zeros(),
    };
    let want = st.full_derivative(0.4, &input, &mut loads).unwrap();
    assert_eq!(got[..], want.as_slice()[..NX]);
    assert_eq!(&got[13..16], &y[16..19], "der(theta) = theta_dot");
    // A completed step renormalises the quaternion and keeps the joints.
    assert_eq!(me.completed(), (0, 0));
    let x = me.states();
    let norm = x[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-15, "{norm}");
    assert_eq!(x[13..], y[13..]);
}

#[test]
fn joint_limit_indicators_change_sign_at_the_limits() {
    let me = Me::new(&[
        ("arm_actuation", 2.0),
        ("thrust_line", 2.0),
        ("joint_limits", 1.0),
        ("limit_lower[2]", -1.0),
        ("limit_upper[2]", 0.5),
    ]);
    me.event_update();
    me.continuous();
    let mut y = actuated_state();
    assert_eq!(me.set_states(&y), OK);
    let z = me.indicators();
    // Joint 2 at -1.1 rad: 0.1 rad beyond its lower limit; joints 1 and 3 within +-pi.
    assert!((z[10] - (-1.1 + 1.0)).abs() < 1e-15, "{z:?}");
    assert_eq!(z[11], 0.5 + 1.1);
    assert_eq!(z[8], 0.2 + std::f64::consts::PI);
    // Inside the limits: every indicator positive; the rotor ones are 1 (ideal).
    y[14] = 0.0;
    assert_eq!(me.set_states(&y), OK);
    assert!(me.indicators().iter().all(|v| *v > 0.0));
    assert_eq!(me.indicators()[..8], [1.0; 8]);
}
