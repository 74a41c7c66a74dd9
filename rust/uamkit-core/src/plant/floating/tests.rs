//! SPEC §11c checks of the floating-base model: `M` is the kinetic energy's Hessian and
//! positive definite; with `θ̈` prescribed the base rows are SPEC §3b's (the verified
//! prescribed plant) and the joint torques of inverse dynamics reproduce that motion;
//! without joints the model is the prescribed plant's rigid body; free flight conserves
//! momentum (and energy with zero joint torques); gravity conserves total energy without
//! friction, friction dissipates it; the power balance `d(T + V)/dt = Q·ν` at random
//! states; closed forms of a coaxial link; the drive terms and every refusal.

use proptest::prelude::*;

use super::*;
use crate::arm::reference_tests::arm_and_state;
use crate::arm::{DhRow, JointTrajectoryConfig, Mount};
use crate::integrate::rk4_step;
use crate::math::quat_from_euler;
use crate::plant::{HeldLoads, Input, MassTerms, Plant};

fn plant_config(gravity: f64) -> PlantConfig {
    PlantConfig {
        thrust_line: ThrustLine::AtBodyOrigin,
        gravity,
        ..Default::default()
    }
}

fn payload(mass: f64) -> Payload {
    Payload { mass, t_grasp: 0.0 }
}

/// The paper arm at fixed angles, with a row offset `d ≠ 0` and a rotated mount so that
/// no special geometry helps.
fn general_arm() -> ArmConfig {
    let mut cfg = ArmConfig {
        joints: JointTrajectoryConfig::Fixed {
            angles: vec![0.3, -0.5, 0.8],
        },
        mount: Mount {
            translation: [0.01, -0.02, -0.05],
            rpy: [2.9, 0.2, -0.4],
        },
        ..Default::default()
    };
    cfg.dh[1].d = 0.02;
    cfg.dh[2].alpha = 0.3;
    cfg
}

fn general_inertias() -> Vec<[f64; 3]> {
    vec![[2e-5, 3e-5, 4e-5], [1e-5, 6e-5, 6e-5], [4e-5, 3e-5, 2e-5]]
}

fn general_drives(armature: f64) -> Vec<JointDrive> {
    (0..3)
        .map(|j| JointDrive {
            armature: armature * (1.0 + j as f64),
            ..Default::default()
        })
        .collect()
}

/// The model of [`general_arm`] with [`general_inertias`] and [`general_drives`] of
/// `armature` (kg m²) under `gravity` (m/s²), carrying `payload`.
fn general_model(gravity: f64, armature: f64, payload: &Payload) -> FloatingBase {
    FloatingBase::new(
        &plant_config(gravity),
        &general_arm(),
        &general_inertias(),
        &general_drives(armature),
        payload,
    )
    .unwrap()
}

fn general_state() -> FloatingState {
    let base = State {
        x: Vec3::new(0.3, -0.2, 1.0),
        v: Vec3::new(0.4, -0.1, 0.2),
        q: quat_from_euler(&Vec3::new(0.2, -0.3, 1.1)),
        omega: Vec3::new(0.7, -0.5, 0.9),
    };
    FloatingState::new(&base, &[0.3, -0.5, 0.8], &[1.5, -2.0, 2.5]).unwrap()
}

/// One RK4 step of `h` s with the input held; the quaternion renormalised after it.
fn step(
    model: &FloatingBase,
    s: &FloatingState,
    u: &FloatingInput,
    held: bool,
    sys: &mut FloatingSystem,
    h: f64,
) -> FloatingState {
    let n = s.n;
    let mut rhs = |_t: f64, y: &SVector<f64, MAX_STATE>| {
        model.derivative(&FloatingState::from_stage_vector(y, n), u, held, sys)
    };
    FloatingState::from_vector(&rk4_step(&mut rhs, 0.0, &s.to_vector(), h), n)
}

/// `ν = (V, Ω, θ̇)` of a state as one vector.
fn nu(s: &FloatingState) -> [f64; MAX_DOF] {
    let mut v = [0.0; MAX_DOF];
    for r in 0..3 {
        v[r] = s.v[r];
        v[3 + r] = s.omega[r];
    }
    v[6..6 + s.n].copy_from_slice(&s.theta_dot[..s.n]);
    v
}

/// The state `s` with the velocities `ν` replaced.
fn with_nu(s: &FloatingState, v: &[f64; MAX_DOF]) -> FloatingState {
    let mut out = *s;
    out.v = Vec3::new(v[0], v[1], v[2]);
    out.omega = Vec3::new(v[3], v[4], v[5]);
    out.theta_dot[..s.n].copy_from_slice(&v[6..6 + s.n]);
    out
}

fn quad_form(m: &[[f64; MAX_DOF]; MAX_DOF], v: &[f64; MAX_DOF], d: usize) -> f64 {
    (0..d)
        .map(|r| (0..d).map(|c| v[r] * m[r][c] * v[c]).sum::<f64>())
        .sum()
}

// ---------------------------------------------------------------------------------------
// Random states, inputs, inertias and drives.

fn base_state() -> impl Strategy<Value = State> {
    (
        prop::array::uniform3(-2.0..2.0f64),
        prop::array::uniform3(-2.0..2.0f64),
        (-1.4..1.4f64, -1.4..1.4f64, -3.1..3.1f64),
        prop::array::uniform3(-3.0..3.0f64),
    )
        .prop_map(|(x, v, (r, p, y), w)| State {
            x: Vec3::from(x),
            v: Vec3::from(v),
            q: quat_from_euler(&Vec3::new(r, p, y)),
            omega: Vec3::from(w),
        })
}

/// Principal moments satisfying the triangle inequality, kg·m² (zero sometimes).
fn inertia() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        1 => Just([0.0; 3]),
        3 => (0.0..2e-3f64, 0.0..2e-3f64, 0.0..1.0f64).prop_map(|(a, b, t)| {
            let (lo, hi) = ((a - b).abs(), a + b);
            [a, b, lo + t * (hi - lo)]
        }),
    ]
}

fn input() -> impl Strategy<Value = FloatingInput> {
    (
        0.0..40.0f64,
        prop::array::uniform3(-1.0..1.0f64),
        prop::array::uniform8(-1.0..1.0f64),
        prop::array::uniform3(-2.0..2.0f64),
        prop::array::uniform3(-0.5..0.5f64),
    )
        .prop_map(|(thrust, torque, joint_torque, force, ext)| FloatingInput {
            thrust,
            torque: Vec3::from(torque),
            joint_torque,
            force: Vec3::from(force),
            ext_torque: Vec3::from(ext),
        })
}

/// A random arm, joint state, base state, input, link inertias, armatures (> 0, so `M` is
/// positive definite whatever the masses) and payload.
#[allow(clippy::type_complexity)]
fn scene() -> impl Strategy<
    Value = (
        ArmConfig,
        JointState,
        State,
        FloatingInput,
        Vec<[f64; 3]>,
        [f64; MAX_JOINTS],
        f64,
    ),
> {
    (
        arm_and_state(),
        base_state(),
        input(),
        prop::collection::vec(inertia(), MAX_MASSES),
        prop::array::uniform8(1e-4..1e-2f64),
        prop_oneof![Just(0.0), 0.0..2.0f64],
    )
        .prop_map(|((cfg, js), base, u, inertias, armature, pm)| {
            let segments = cfg.link_masses.len();
            (
                cfg,
                js,
                base,
                u,
                inertias[..segments].to_vec(),
                armature,
                pm,
            )
        })
}

fn drives_with(armature: &[f64; MAX_JOINTS], n: usize) -> Vec<JointDrive> {
    (0..n)
        .map(|j| JointDrive {
            armature: armature[j],
            ..Default::default()
        })
        .collect()
}

/// The model of a [`scene`]'s arm `cfg` (`n` joints), link inertias, armatures and payload
/// mass `pm` (kg) under standard gravity.
fn scene_model(
    cfg: &ArmConfig,
    n: usize,
    inertias: &[[f64; 3]],
    armature: &[f64; MAX_JOINTS],
    pm: f64,
) -> FloatingBase {
    FloatingBase::new(
        &plant_config(9.81),
        cfg,
        inertias,
        &drives_with(armature, n),
        &payload(pm),
    )
    .unwrap()
}

fn floating_state(base: &State, js: &JointState) -> FloatingState {
    FloatingState::new(base, &js.q[..js.n], &js.qd[..js.n]).unwrap()
}

/// Whether the leading `d × d` block is positive definite (plain Cholesky).
fn positive_definite(m: &[[f64; MAX_DOF]; MAX_DOF], d: usize) -> bool {
    let mut l = [[0.0; MAX_DOF]; MAX_DOF];
    for i in 0..d {
        for j in 0..=i {
            let s = m[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s <= 0.0 {
                    return false;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    true
}

fn dot_row(row: &[f64; MAX_DOF], v: &[f64; MAX_DOF], d: usize) -> f64 {
    (0..d).map(|c| row[c] * v[c]).sum()
}

/// The derivative at 0 of `f` by the five-point central difference with step `h`
/// (error `O(h⁴)`).
fn d5<F: FnMut(f64) -> f64>(mut f: F, h: f64) -> f64 {
    (f(-2.0 * h) - 8.0 * f(-h) + 8.0 * f(h) - f(2.0 * h)) / (12.0 * h)
}

/// The position part `(V, q̇, θ̇)` of a state derivative (the rates of `V`, `Ω`, `θ̇` zeroed).
fn positions_only(dy: &SVector<f64, MAX_STATE>, n: usize) -> SVector<f64, MAX_STATE> {
    let mut p = *dy;
    for i in (3..6).chain(10..13).chain(13 + n..13 + 2 * n) {
        p[i] = 0.0;
    }
    p
}

fn max_abs(m: &[[f64; MAX_DOF]; MAX_DOF], d: usize) -> f64 {
    (0..d)
        .flat_map(|r| (0..d).map(move |c| (r, c)))
        .map(|(r, c)| m[r][c].abs())
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// `M` is symmetric and positive definite and is the Hessian of the kinetic energy
    /// summed body by body: `T(ν) = ½ νᵀ M ν`, and entry by entry
    /// `M_rs = T(e_r + e_s) - T(e_r) - T(e_s)`, `M_rr = 2 T(e_r)` (T is quadratic in ν).
    #[test]
    fn the_mass_matrix_is_the_kinetic_energy_hessian(
        (cfg, js, base, _u, inertias, armature, pm) in scene()
    ) {
        let model = scene_model(&cfg, js.n, &inertias, &armature, pm);
        let s = floating_state(&base, &js);
        let mut sys = FloatingSystem::default();
        model.assemble(&s, true, &mut sys);
        let d = model.dof();
        prop_assert_eq!(sys.dof, d);
        let mass = sys.mass_matrix();
        let scale = max_abs(&mass, d);
        for r in 0..d {
            for c in 0..d {
                prop_assert_eq!(mass[r][c], mass[c][r]);
            }
        }
        prop_assert!(positive_definite(&mass, d), "M not positive definite");
        let t = model.kinetic_energy(&s, true);
        let tq = 0.5 * quad_form(&mass, &nu(&s), d);
        prop_assert!((t - tq).abs() <= 1e-12 * (1.0 + t), "T {t} vs ½νᵀMν {tq}");
        let energy = |v: &[f64; MAX_DOF]| model.kinetic_energy(&with_nu(&s, v), true);
        let unit = |r: usize| {
            let mut e = [0.0; MAX_DOF];
            e[r] = 1.0;
            e
        };
        for r in 0..d {
            let tr = energy(&unit(r));
            prop_assert!((2.0 * tr - mass[r][r]).abs() <= 1e-13 * scale,
                         "M[{}][{}] {} vs {}", r, r, mass[r][r], 2.0 * tr);
            for c in 0..r {
                let mut e = unit(r);
                e[c] = 1.0;
                let m_rc = energy(&e) - tr - energy(&unit(c));
                prop_assert!((m_rc - mass[r][c]).abs() <= 1e-13 * scale,
                             "M[{}][{}] {} vs {}", r, c, mass[r][c], m_rc);
            }
        }
    }

    /// A scratch system left by another model and state (any size) gives a fresh one's
    /// `M`, `c`, frames-derived accelerations and prescribed-motion results bit for bit:
    /// the assembly and the factorisation read nothing they did not write.
    #[test]
    fn a_used_scratch_system_gives_a_fresh_ones_results(
        (cfg, js, base, u, inertias, armature, pm) in scene(),
        (ocfg, ojs, obase, ou, oinertias, oarmature, opm) in scene(),
        held in any::<bool>(),
    ) {
        let model = scene_model(&cfg, js.n, &inertias, &armature, pm);
        let other = scene_model(&ocfg, ojs.n, &oinertias, &oarmature, opm);
        let s = floating_state(&base, &js);
        let mut used = FloatingSystem::default();
        let os = floating_state(&obase, &ojs);
        other.accelerations(&os, &ou, !held, &mut used);
        let mut fresh = FloatingSystem::default();
        let a_fresh = model.accelerations(&s, &u, held, &mut fresh);
        let a_used = model.accelerations(&s, &u, held, &mut used);
        prop_assert_eq!(a_used, a_fresh);
        prop_assert_eq!(used.mass_matrix(), fresh.mass_matrix());
        prop_assert_eq!(used.bias(), fresh.bias());
        other.prescribed_joint_motion(&os, &ou, !held, &ojs.qdd, &mut used);
        let p_fresh = model.prescribed_joint_motion(&s, &u, held, &js.qdd, &mut fresh);
        let p_used = model.prescribed_joint_motion(&s, &u, held, &js.qdd, &mut used);
        prop_assert_eq!(p_used, p_fresh);
    }

    /// `joint_gravity` is the joint rows of the full assembly's bias at rest (`V = Ω =
    /// θ̇ = 0`), exactly (as numbers: a zero may differ in sign), with link inertias, a payload held or not and any attitude;
    /// and those rows are the gradient of the potential energy in `θ` (by differences).
    #[test]
    fn joint_gravity_is_the_assembled_bias_at_rest(
        (cfg, js, base, _u, inertias, armature, pm) in scene(),
        held in any::<bool>(),
    ) {
        let model = scene_model(&cfg, js.n, &inertias, &armature, pm);
        let still = [0.0; MAX_JOINTS];
        let mut s = floating_state(&base, &js);
        (s.v, s.omega, s.theta_dot) = (Vec3::zeros(), Vec3::zeros(), still);
        let mut sys = FloatingSystem::default();
        model.assemble(&s, held, &mut sys);
        let c = sys.bias();
        let mut frames = ArmFrames::zeroed();
        let g = model.joint_gravity(&s.q, &s.theta, held, &mut frames);
        for k in 0..js.n {
            prop_assert_eq!(g[k], c[6 + k], "joint {}", k);
            let dv = d5(|e| {
                let mut se = s;
                se.theta[k] += e;
                model.potential_energy(&se, held)
            }, 1e-4);
            prop_assert!((dv - g[k]).abs() <= 1e-8 * (1.0 + dv.abs()), "∂V/∂θ_{} {} vs {}", k, dv, g[k]);
        }
    }

    /// With `θ̈` prescribed, the base rows give SPEC §3b's accelerations — today's
    /// prescribed-arm plant's, from its own mass terms — to 1e-12; and the joint torques
    /// of that motion (friction included), fed back as drive torques, reproduce `θ̈` and
    /// the base accelerations through the full forward dynamics.
    #[test]
    fn prescribed_joint_motion_is_the_prescribed_plant(
        (cfg, js, base, u, _inertias, armature, pm) in scene(),
        viscous in prop::array::uniform8(0.0..0.05f64),
        coulomb in prop::array::uniform8(0.0..0.05f64),
        held in any::<bool>(),
    ) {
        let drives: Vec<JointDrive> = (0..js.n)
            .map(|j| JointDrive {
                armature: armature[j],
                viscous: viscous[j],
                coulomb: coulomb[j],
                ..Default::default()
            })
            .collect();
        let pcfg = plant_config(9.81);
        let model = FloatingBase::new(&pcfg, &cfg, &[], &drives, &payload(pm)).unwrap();
        let s = floating_state(&base, &js);
        let mut sys = FloatingSystem::default();
        let (acc, tau) = model.prescribed_joint_motion(&s, &u, held, &js.qdd, &mut sys);
        // Today's plant, from the kinematics with θ̈ and its mass terms.
        let plant = Plant::new(&pcfg, &cfg, &payload(pm)).unwrap();
        let kin = plant.arm().kinematics_at(&js);
        let j_b = Mat3::from_diagonal(&Vec3::from(pcfg.body_inertia));
        let mt = MassTerms::new(&kin, plant.arm().link_masses(), if held { pm } else { 0.0 },
                                pcfg.body_mass, &j_b);
        let (xdd, wd) = plant.accelerations(
            &mt, &base, &Input { thrust: u.thrust, torque: u.torque }, &u.force, &u.ext_torque,
        );
        prop_assert!((acc.v_dot - xdd).norm() <= 1e-12 * (1.0 + xdd.norm()),
                     "V̇ {:?} vs §3b {:?}", acc.v_dot, xdd);
        prop_assert!((acc.omega_dot - wd).norm() <= 1e-12 * (1.0 + wd.norm()),
                     "Ω̇ {:?} vs §3b {:?}", acc.omega_dot, wd);
        prop_assert_eq!(&acc.theta_ddot[..js.n], &js.qdd[..js.n]);
        // Forward dynamics with the drive torques that give those generalized forces.
        let mut fwd = u;
        for j in 0..js.n {
            fwd.joint_torque[j] = tau[j] - drives[j].friction(s.theta_dot[j]);
        }
        let a = model.accelerations(&s, &fwd, held, &mut sys);
        let tol = 1e-8;
        prop_assert!((a.v_dot - xdd).norm() <= tol * (1.0 + xdd.norm()),
                     "forward V̇ {:?} vs {:?}", a.v_dot, xdd);
        prop_assert!((a.omega_dot - wd).norm() <= tol * (1.0 + wd.norm()),
                     "forward Ω̇ {:?} vs {:?}", a.omega_dot, wd);
        for j in 0..js.n {
            prop_assert!((a.theta_ddot[j] - js.qdd[j]).abs() <= tol * (1.0 + js.qdd[j].abs()),
                         "θ̈[{}] {} vs {}", j, a.theta_ddot[j], js.qdd[j]);
        }
    }

    /// The joint rows against Lagrange's equations (θ are true coordinates, and `V`, `Ω`
    /// do not depend on them): `d/dt (M ν)_θ - ∂T/∂θ + ∂V/∂θ = Q_θ` along the forward
    /// dynamics' `ν̇`, with `Ṁ` by differences along the motion and `∂T/∂θ`, `∂V/∂θ` by
    /// differences of the body-by-body energies (positions only move: every difference is
    /// well conditioned) — an independent check of the Coriolis, centrifugal, gyroscopic
    /// and gravity terms of the joint rows. Also the solve: `M ν̇ + c = Q` in every row.
    #[test]
    fn joint_rows_satisfy_lagrange_equations(
        (cfg, js, base, u, inertias, armature, pm) in scene()
    ) {
        let model = scene_model(&cfg, js.n, &inertias, &armature, pm);
        let s = floating_state(&base, &js);
        let (n, d) = (s.n, model.dof());
        let mut sys = FloatingSystem::default();
        let a = model.accelerations(&s, &u, true, &mut sys);
        let (m0, c) = (sys.mass_matrix(), sys.bias());
        let mut acc = [0.0; MAX_DOF];
        for r in 0..3 {
            acc[r] = a.v_dot[r];
            acc[3 + r] = a.omega_dot[r];
        }
        acc[6..6 + n].copy_from_slice(&a.theta_ddot[..n]);
        let v = nu(&s);
        let q = model.generalized_forces(&s, &u);
        for r in 0..d {
            let lhs = dot_row(&m0[r], &acc, d) + c[r];
            let scale = 1.0 + q[r].abs() + c[r].abs()
                + (0..d).map(|k| (m0[r][k] * acc[k]).abs()).sum::<f64>();
            prop_assert!((lhs - q[r]).abs() <= 1e-12 * scale,
                         "row {}: Mν̇ + c {} vs Q {}", r, lhs, q[r]);
        }
        let dy = positions_only(&model.derivative(&s, &u, true, &mut sys), n);
        let energy = (model.kinetic_energy(&s, true), model.potential_energy(&s, true));
        let y = s.to_vector();
        let h = 3e-4;
        for k in 0..n {
            let r = 6 + k;
            let mut terms = [0.0; 4];
            for col in 0..d {
                terms[0] += m0[r][col] * acc[col];
            }
            terms[1] = d5(|e| {
                model.assemble(&FloatingState::from_vector(&(y + dy * e), n), true, &mut sys);
                dot_row(&sys.mass_matrix()[r], &v, d)
            }, h);
            let at = |e: f64| {
                let mut x = s;
                x.theta[k] += e;
                x
            };
            terms[2] = -d5(|e| model.kinetic_energy(&at(e), true), h);
            terms[3] = d5(|e| model.potential_energy(&at(e), true), h);
            let lhs: f64 = terms.iter().sum();
            // The energies' own size bounds the rounding of their differences.
            let scale = 1e-3 + terms.iter().map(|t| t.abs()).sum::<f64>() + q[r].abs()
                + 0.1 * (energy.0 + energy.1.abs());
            prop_assert!((lhs - q[r]).abs() <= 1e-8 * scale,
                         "joint {}: Lagrange {} ({:?}) vs Q {}", k, lhs, terms, q[r]);
        }
    }

    /// `d(T + V)/dt = Q·ν` at random states: the energy's rate along the motion equals the
    /// power of the thrust, the torques, the external loads and the joint torques
    /// (friction included). The rate is split so that every difference is well
    /// conditioned: `T` is quadratic in `ν`, so the central difference along `ν̇` is exact
    /// (to rounding) at any step; the rest moves the positions only (`ξ̇ = (V, q̇, θ̇)`).
    #[test]
    fn energy_rate_is_the_power_of_the_generalized_forces(
        (cfg, js, base, u, inertias, armature, pm) in scene(),
        viscous in prop::array::uniform8(0.0..0.05f64),
    ) {
        let drives: Vec<JointDrive> = (0..js.n)
            .map(|j| JointDrive { armature: armature[j], viscous: viscous[j], ..Default::default() })
            .collect();
        let model = FloatingBase::new(
            &plant_config(9.81), &cfg, &inertias, &drives, &payload(pm),
        ).unwrap();
        let s = floating_state(&base, &js);
        let n = s.n;
        let mut sys = FloatingSystem::default();
        let y = s.to_vector();
        let dy = model.derivative(&s, &u, true, &mut sys);
        let (dpos, dvel) = (positions_only(&dy, n), dy - positions_only(&dy, n));
        let kinetic = |y: &SVector<f64, MAX_STATE>| {
            model.kinetic_energy(&FloatingState::from_vector(y, n), true)
        };
        let hv = 1.0 / (1.0 + dvel.amax());
        let rate_v = (kinetic(&(y + dvel * hv)) - kinetic(&(y - dvel * hv))) / (2.0 * hv);
        let rate_p = d5(|e| {
            let x = FloatingState::from_vector(&(y + dpos * e), n);
            model.kinetic_energy(&x, true) + model.potential_energy(&x, true)
        }, 3e-4);
        let rate = rate_v + rate_p;
        let q = model.generalized_forces(&s, &u);
        let v = nu(&s);
        let terms: Vec<f64> = (0..model.dof()).map(|r| q[r] * v[r]).collect();
        let power: f64 = terms.iter().sum();
        let scale = 1.0 + terms.iter().map(|t| t.abs()).sum::<f64>()
            + rate_v.abs() + rate_p.abs() + model.kinetic_energy(&s, true)
            + model.potential_energy(&s, true).abs();
        prop_assert!((rate - power).abs() <= 1e-9 * scale,
                     "dE/dt {rate} ({rate_v} + {rate_p}) vs Q·ν {power}");
    }
}

/// An arm without joints (every row fixed) is the prescribed plant's rigid body: the
/// forward dynamics equal SPEC §3b's, derivative and all, before and after the grasp.
#[test]
fn no_joints_is_the_rigid_body_of_the_prescribed_plant() {
    let mut cfg = general_arm();
    for (row, th) in cfg.dh.iter_mut().zip([0.3, -0.5, 0.8, 0.0]) {
        row.theta = th;
        row.joint = false;
    }
    cfg.joints = JointTrajectoryConfig::Fixed { angles: vec![] };
    let pcfg = plant_config(9.81);
    let model = FloatingBase::new(&pcfg, &cfg, &[], &[], &payload(1.0)).unwrap();
    assert_eq!((model.joint_count(), model.dof()), (0, 6));
    let s = FloatingState::new(&general_state().base(), &[], &[]).unwrap();
    let u = FloatingInput {
        thrust: 21.0,
        torque: Vec3::new(0.1, -0.2, 0.05),
        force: Vec3::new(0.5, 0.3, -0.2),
        ext_torque: Vec3::new(0.25, 0.25, 0.1),
        ..Default::default()
    };
    let mut sys = FloatingSystem::default();
    for held in [false, true] {
        let d = model.derivative(&s, &u, held, &mut sys);
        // Today's plant with the payload held from t = 0, or without one.
        let plant_payload = if held { payload(1.0) } else { payload(0.0) };
        let mut p = Plant::new(&pcfg, &cfg, &plant_payload).unwrap();
        let e = p
            .derivative(
                0.0,
                &s.base(),
                &Input {
                    thrust: u.thrust,
                    torque: u.torque,
                },
                &u.force,
                &u.ext_torque,
            )
            .unwrap();
        for i in 0..13 {
            assert!(
                (d[i] - e[i]).abs() <= 1e-12 * (1.0 + e[i].abs()),
                "held {held}: component {i}: {} vs {}",
                d[i],
                e[i]
            );
        }
        assert!(d.rows(13, MAX_STATE - 13).iter().all(|v| *v == 0.0));
    }
    assert!(model.payload_held(0.0) && !model.payload_held(-1.0));
}

/// SPEC §11c: no gravity, thrust or loads, no friction, arbitrary joint torques: linear
/// momentum and angular momentum (about the world origin and about the moving CoG)
/// conserved; with zero joint torques also the kinetic energy — to RK4 tolerance, with
/// link inertias, armature and the payload.
#[test]
fn free_flight_conserves_momentum_and_energy() {
    let model = general_model(0.0, 2e-4, &payload(0.3));
    let mut sys = FloatingSystem::default();
    for torques in [
        [0.0; MAX_JOINTS],
        [0.05, -0.08, 0.03, 0.0, 0.0, 0.0, 0.0, 0.0],
    ] {
        let u = FloatingInput {
            joint_torque: torques,
            ..Default::default()
        };
        let mut s = general_state();
        let m0 = model.momentum(&s, true);
        let t0 = model.kinetic_energy(&s, true);
        let (mut dp, mut dl, mut dlc, mut dt) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for _ in 0..2000 {
            s = step(&model, &s, &u, true, &mut sys, 2e-4);
            let m = model.momentum(&s, true);
            dp = dp.max((m.linear - m0.linear).norm());
            dl = dl.max((m.angular - m0.angular).norm());
            dlc = dlc.max((m.about(&m.cog) - m0.about(&m0.cog)).norm());
            dt = dt.max((model.kinetic_energy(&s, true) - t0).abs());
        }
        let (p, l, lc) = (
            m0.linear.norm(),
            m0.angular.norm(),
            m0.about(&m0.cog).norm(),
        );
        assert!(dp <= 1e-10 * p, "linear momentum drifts {dp:e} of {p:e}");
        assert!(dl <= 1e-10 * l, "angular momentum drifts {dl:e} of {l:e}");
        assert!(
            dlc <= 1e-10 * lc,
            "angular momentum about the CoG drifts {dlc:e} of {lc:e}"
        );
        // The joints moved far and the torques did work, or the energy stayed.
        assert!((s.theta[0] - 0.3).abs() > 0.1, "{:?}", s.theta);
        if torques[0] == 0.0 {
            assert!(dt <= 1e-10 * t0, "kinetic energy drifts {dt:e} of {t0:e}");
        } else {
            assert!(dt > 1e-4 * t0, "the joint torques did no work: {dt:e}");
        }
    }
}

/// With gravity, zero inputs and no friction the total energy `T + V` is conserved
/// (free fall with the arm swinging); viscous and Coulomb friction make it decrease
/// monotonically.
#[test]
fn gravity_conserves_energy_and_friction_dissipates_it() {
    let mut sys = FloatingSystem::default();
    for friction in [false, true] {
        let drives: Vec<JointDrive> = general_drives(2e-4)
            .into_iter()
            .map(|d| JointDrive {
                viscous: if friction { 2e-3 } else { 0.0 },
                coulomb: if friction { 1e-3 } else { 0.0 },
                ..d
            })
            .collect();
        let model = FloatingBase::new(
            &plant_config(9.81),
            &general_arm(),
            &general_inertias(),
            &drives,
            &payload(0.3),
        )
        .unwrap();
        let u = FloatingInput::default();
        let mut s = general_state();
        let energy =
            |s: &FloatingState| model.kinetic_energy(s, true) + model.potential_energy(s, true);
        let e0 = energy(&s);
        let mut prev = e0;
        let mut drift = 0.0f64;
        for _ in 0..2000 {
            s = step(&model, &s, &u, true, &mut sys, 2e-4);
            let e = energy(&s);
            drift = drift.max((e - e0).abs());
            if friction {
                assert!(e < prev, "energy rose from {prev} to {e}");
            }
            prev = e;
        }
        // It fell: 0.4 s of free fall from V_z = 0.2 m/s.
        assert!(s.x.z < 0.5, "{:?}", s.x);
        let scale = model.kinetic_energy(&s, true);
        if friction {
            assert!(
                e0 - prev > 1e-3,
                "friction dissipated only {:e} J",
                e0 - prev
            );
        } else {
            assert!(
                drift <= 1e-10 * scale,
                "energy drifts {drift:e} of {scale:e} J"
            );
        }
    }
}

/// A locked arm with gravity-compensating joint torques hovers: at rest, with thrust
/// `M g`, the body torque balancing the arm's gravity moment about O and the static joint
/// torques of inverse dynamics, every acceleration is zero and the vehicle stays put.
#[test]
fn a_locked_arm_with_gravity_compensation_hovers() {
    let cfg = general_arm();
    let model = FloatingBase::new(
        &plant_config(9.81),
        &cfg,
        &general_inertias(),
        &general_drives(2e-4),
        &payload(1.0),
    )
    .unwrap();
    let theta = [0.3, -0.5, 0.8];
    let s = FloatingState::new(&State::default(), &theta, &[0.0; 3]).unwrap();
    let m = model.momentum(&s, true);
    let big_m = model.total_mass(true);
    let u0 = FloatingInput {
        thrust: big_m * 9.81,
        torque: (big_m * m.cog).cross(&(9.81 * Vec3::z())),
        ..Default::default()
    };
    let mut sys = FloatingSystem::default();
    let (acc, tau) = model.prescribed_joint_motion(&s, &u0, true, &[0.0; MAX_JOINTS], &mut sys);
    assert!(
        acc.v_dot.norm() < 1e-12 && acc.omega_dot.norm() < 1e-12,
        "{acc:?}"
    );
    // The joints do carry the arm and payload: nonzero static torques.
    assert!(tau[..3].iter().all(|t| t.abs() > 1e-3), "{tau:?}");
    let u = FloatingInput {
        joint_torque: tau,
        ..u0
    };
    let a = model.accelerations(&s, &u, true, &mut sys);
    let worst = a.theta_ddot[..3]
        .iter()
        .chain(a.v_dot.iter())
        .chain(a.omega_dot.iter())
        .fold(0.0f64, |w, v| w.max(v.abs()));
    assert!(worst < 1e-11, "{a:?}");
    let mut x = s;
    for _ in 0..500 {
        x = step(&model, &x, &u, true, &mut sys, 1e-3);
    }
    assert!(x.x.norm() < 1e-9 && x.omega.norm() < 1e-9, "{x:?}");
    for j in 0..3 {
        assert!((x.theta[j] - theta[j]).abs() < 1e-9, "{:?}", x.theta);
    }
    // Without the joint torques the arm falls.
    let a = model.accelerations(&s, &u0, true, &mut sys);
    assert!(a.theta_ddot[..3].iter().any(|v| v.abs() > 1.0), "{a:?}");
}

/// A link on a joint along `z_B` through O, its point mass on the axis: a joint torque `τ`
/// spins base and link apart with `J_z Ω̇_z + I_z (Ω̇_z + θ̈) = 0` and
/// `I_z (Ω̇_z + θ̈) + I_a θ̈ = τ`; nothing else moves.
#[test]
fn a_coaxial_link_by_hand() {
    let row = |joint| DhRow {
        alpha: 0.0,
        a: 0.0,
        d: 0.0,
        theta: 0.0,
        joint,
    };
    let cfg = ArmConfig {
        dh: vec![row(true), row(false)],
        mount: Mount {
            translation: [0.0; 3],
            rpy: [0.0; 3],
        },
        link_masses: vec![0.2],
        joints: JointTrajectoryConfig::Fixed { angles: vec![0.4] },
        ..Default::default()
    };
    let (iz, ia, jz) = (3e-3, 1e-3, 0.0366);
    let drive = JointDrive {
        armature: ia,
        ..Default::default()
    };
    let model = FloatingBase::new(
        &plant_config(0.0),
        &cfg,
        &[[2e-3, 1.5e-3, iz]],
        &[drive],
        &payload(0.0),
    )
    .unwrap();
    let s = FloatingState::new(&State::default(), &[0.4], &[0.0]).unwrap();
    let tau = 0.02;
    let mut u = FloatingInput::default();
    u.joint_torque[0] = tau;
    let mut sys = FloatingSystem::default();
    let a = model.accelerations(&s, &u, false, &mut sys);
    let thdd = tau / (iz * jz / (jz + iz) + ia);
    let wdz = -iz * thdd / (jz + iz);
    assert!((a.theta_ddot[0] - thdd).abs() < 1e-12 * thdd, "{a:?}");
    assert!((a.omega_dot - Vec3::new(0.0, 0.0, wdz)).norm() < 1e-12 * wdz.abs());
    assert!(a.v_dot.norm() < 1e-15, "{a:?}");
    // The mass matrix by hand: M_θθ = I_z + I_a, M_Ωzθ = I_z, M_ΩzΩz = J_z + I_z.
    let mass = sys.mass_matrix();
    assert!((mass[6][6] - (iz + ia)).abs() < 1e-15);
    assert!((mass[5][6] - iz).abs() < 1e-15);
    assert!((mass[5][5] - (jz + iz)).abs() < 1e-15);
    assert!((mass[0][0] - 1.88).abs() < 1e-14);
    // The link inertia turns with its frame (RotZ(0.4)): J_b,x + I_xx c² + I_yy s², and
    // (I_xx - I_yy) s c off the diagonal.
    let (sn, cs) = 0.4f64.sin_cos();
    assert!((mass[3][3] - (0.0211 + 2e-3 * cs * cs + 1.5e-3 * sn * sn)).abs() < 1e-15);
    assert!(
        (mass[3][4] - 0.5e-3 * sn * cs).abs() < 1e-15,
        "{}",
        mass[3][4]
    );
}

#[test]
fn the_state_vector_is_x_v_q_omega_theta_theta_dot() {
    let s = general_state();
    let y = s.to_vector();
    assert_eq!(s.dimension(), 19);
    let q = s.q.quaternion();
    let expected = [
        0.3, -0.2, 1.0, 0.4, -0.1, 0.2, q.w, q.i, q.j, q.k, 0.7, -0.5, 0.9, 0.3, -0.5, 0.8, 1.5,
        -2.0, 2.5,
    ];
    assert_eq!(y.as_slice()[..19], expected);
    assert!(y.as_slice()[19..].iter().all(|v| *v == 0.0));
    let back = FloatingState::from_vector(&y, 3);
    assert_eq!((back.x, back.v, back.omega, back.n), (s.x, s.v, s.omega, 3));
    assert_eq!((back.theta, back.theta_dot), (s.theta, s.theta_dot));
    assert!((back.q.coords - s.q.coords).norm() < 1e-15);
    // The derivative: [V, V̇, q̇, Ω̇, θ̇, θ̈].
    let model = FloatingBase::new(
        &plant_config(9.81),
        &general_arm(),
        &[],
        &general_drives(1e-3),
        &payload(0.0),
    )
    .unwrap();
    let mut sys = FloatingSystem::default();
    let u = FloatingInput::default();
    let d = model.derivative(&s, &u, false, &mut sys);
    let a = model.accelerations(&s, &u, false, &mut sys);
    assert_eq!(d.fixed_rows::<3>(0), s.v);
    assert_eq!(d.fixed_rows::<3>(3), a.v_dot);
    let qd = s.q.quaternion() * Quaternion::from_imag(s.omega) * 0.5;
    assert_eq!([d[6], d[7], d[8], d[9]], [qd.w, qd.i, qd.j, qd.k]);
    assert_eq!(d.fixed_rows::<3>(10), a.omega_dot);
    assert_eq!(d.as_slice()[13..16], [1.5, -2.0, 2.5]);
    assert_eq!(d.as_slice()[16..19], a.theta_ddot[..3]);
    // A non-unit stage vector keeps its quaternion; the step's result is renormalised.
    let mut y2 = y;
    y2[6] *= 2.0;
    assert_eq!(FloatingState::from_stage_vector(&y2, 3).q.w, 2.0 * q.w);
    assert!((FloatingState::from_vector(&y2, 3).q.norm() - 1.0).abs() < 1e-15);
}

#[test]
fn drive_torque_limit_friction_and_joint_limits() {
    let d = JointDrive {
        torque_max: 1.5,
        armature: 0.0,
        viscous: 0.1,
        coulomb: 0.2,
        limits: Some(JointLimits {
            lower: -1.0,
            upper: 2.0,
            stiffness: 10.0,
            damping: 0.5,
        }),
    };
    assert_eq!(
        (d.apply(2.0), d.apply(-3.0), d.apply(0.7)),
        (1.5, -1.5, 0.7)
    );
    assert!(d.saturates(1.6) && d.saturates(-1.6) && !d.saturates(1.5));
    // -b θ̇ - τ_c tanh(θ̇ / 0.01).
    let f = d.friction(0.005);
    assert!((f - (-0.0005 - 0.2 * 0.5f64.tanh())).abs() < 1e-16, "{f}");
    assert_eq!(d.friction(0.0), 0.0);
    assert!((d.friction(-10.0) - (1.0 + 0.2)).abs() < 1e-12);
    // Within the limits nothing; beyond, the spring–damper pushes back only.
    assert_eq!(d.limit_torque(1.9, 5.0), 0.0);
    assert!(!d.at_limit(2.0) && d.at_limit(2.1) && d.at_limit(-1.1));
    assert!((d.limit_torque(2.1, 0.4) - (-1.0 - 0.2)).abs() < 1e-15);
    assert!((d.limit_torque(-1.2, -0.4) - (2.0 + 0.2)).abs() < 1e-15);
    // Leaving fast, the damper would pull: it is cut at zero.
    assert_eq!(d.limit_torque(2.1, -4.0), 0.0);
    assert_eq!(d.limit_torque(-1.1, 4.0), 0.0);
    let t = d.internal_torque(1.0, 2.1, 0.4);
    assert!((t - (1.0 + d.friction(0.4) - 1.2)).abs() < 1e-15);
    // An ideal drive: no limit, no friction.
    let ideal = JointDrive::default();
    assert_eq!(ideal.apply(1e9), 1e9);
    assert_eq!(ideal.internal_torque(0.3, 100.0, 7.0), 0.3);
}

fn message<T: std::fmt::Debug>(r: Result<T>) -> String {
    r.unwrap_err().to_string()
}

fn build(plant: &PlantConfig, drives: &[JointDrive], inertias: &[[f64; 3]]) -> String {
    message(FloatingBase::new(
        plant,
        &ArmConfig::default(),
        inertias,
        drives,
        &payload(1.0),
    ))
}

#[test]
fn refusals_name_the_field_the_value_and_the_range() {
    let ok = plant_config(9.81);
    assert_eq!(
        build(&PlantConfig::default(), &[], &[]),
        "invalid value for `plant.thrust_line`: \"through-cog\" (expected \"at-body-origin\" \
         with arm.actuation = \"torque\" (a thrust line through the moving CoG has no joint \
         reactions))"
    );
    let ideal = PlantConfig {
        ideal_attitude: true,
        ..ok.clone()
    };
    assert_eq!(
        build(&ideal, &[], &[]),
        "invalid value for `plant.ideal_attitude`: true (expected false with arm.actuation = \
         \"torque\" (a frozen attitude takes no joint reactions))"
    );
    let bad_body = PlantConfig {
        body_mass: -1.0,
        ..ok.clone()
    };
    assert!(build(&bad_body, &[], &[]).contains("`plant.body_mass`"));
    assert_eq!(
        build(&ok, &[JointDrive::default(); 2], &[]),
        "invalid value for `arm.drive`: 2 drives (expected 3 drives, one per joint (or none \
         for ideal drives))"
    );
    assert_eq!(
        build(&ok, &[], &[[0.0; 3]; 2]),
        "invalid value for `arm.link_inertias`: 2 inertias (expected 3 inertias, one per link \
         mass (or none))"
    );
    let mut inertias = [[1e-4; 3]; 3];
    inertias[1][2] = -1e-4;
    assert_eq!(
        build(&ok, &[], &inertias),
        "invalid value for `arm.link_inertias[1][2]`: -0.0001 (expected a finite inertia >= 0 \
         kg·m²)"
    );
    inertias[1] = [1e-4, 1e-4, 3e-4];
    assert_eq!(
        build(&ok, &[], &inertias),
        "invalid value for `arm.link_inertias[1]`: [0.0001, 0.0001, 0.0003] (expected principal \
         moments satisfying the triangle inequality (each <= sum of the others))"
    );
    // A thin rod (one moment zero, the others equal) is a valid inertia.
    inertias[1] = [0.0, 1e-4, 1e-4];
    assert!(FloatingBase::new(&ok, &ArmConfig::default(), &inertias, &[], &payload(0.0)).is_ok());
    let drive = |f: fn(&mut JointDrive)| {
        let mut d = [JointDrive::default(); 3];
        f(&mut d[2]);
        build(&ok, &d, &[])
    };
    for (value, text) in [(0.0, "0"), (-1.0, "-1"), (f64::NAN, "NaN")] {
        let mut d = [JointDrive::default(); 3];
        d[1].torque_max = value;
        assert_eq!(
            build(&ok, &d, &[]),
            format!(
                "invalid value for `arm.drive.torque_max[1]`: {text} (expected a torque > 0 N·m \
                 (inf for no limit))"
            )
        );
    }
    assert_eq!(
        drive(|d| d.armature = -1e-3),
        "invalid value for `arm.drive.armature[2]`: -0.001 (expected a finite number >= 0 kg·m²)"
    );
    assert_eq!(
        drive(|d| d.viscous = f64::INFINITY),
        "invalid value for `arm.drive.viscous[2]`: inf (expected a finite number >= 0 N·m·s/rad)"
    );
    assert_eq!(
        drive(|d| d.coulomb = -0.1),
        "invalid value for `arm.drive.coulomb[2]`: -0.1 (expected a finite number >= 0 N·m)"
    );
    let limits = JointLimits {
        lower: 1.0,
        upper: 1.0,
        stiffness: 1.0,
        damping: 1.0,
    };
    let with_limits = |l: JointLimits| {
        let mut d = [JointDrive::default(); 3];
        d[0].limits = Some(l);
        build(&ok, &d, &[])
    };
    assert_eq!(
        with_limits(limits),
        "invalid value for `arm.drive.limits[0]`: [1, 1] (expected finite [lower, upper] with \
         lower < upper, rad)"
    );
    assert_eq!(
        with_limits(JointLimits {
            lower: 0.0,
            stiffness: -2.0,
            ..limits
        }),
        "invalid value for `arm.drive.limit_stiffness[0]`: -2 (expected a finite number >= 0 \
         N·m/rad)"
    );
    assert_eq!(
        with_limits(JointLimits {
            lower: 0.0,
            damping: f64::NAN,
            ..limits
        }),
        "invalid value for `arm.drive.limit_damping[0]`: NaN (expected a finite number >= 0 \
         N·m·s/rad)"
    );
    for (p, field, text) in [
        (
            Payload {
                mass: -1.0,
                t_grasp: 0.0,
            },
            "payload.mass",
            "-1 (expected a finite mass >= 0 kg)",
        ),
        (
            Payload {
                mass: 1.0,
                t_grasp: f64::NAN,
            },
            "payload.t_grasp",
            "NaN (expected a finite time >= 0 s)",
        ),
    ] {
        assert_eq!(
            message(FloatingBase::new(&ok, &ArmConfig::default(), &[], &[], &p)),
            format!("invalid value for `{field}`: {text}")
        );
    }
    assert_eq!(
        message(FloatingState::new(&State::default(), &[0.0; 9], &[0.0; 9])),
        "invalid value for `theta`: 9 angles (expected at most 8 joint angles)"
    );
    assert_eq!(
        message(FloatingState::new(&State::default(), &[0.0; 3], &[0.0; 2])),
        "invalid value for `theta_dot`: 2 rates (expected 3 rates, one per joint angle)"
    );
}

/// A joint with nothing to move and no armature makes `M` singular: the accelerations are
/// NaN (a divergence for the stepper), never a silent wrong number.
#[test]
fn a_singular_mass_matrix_gives_nan() {
    let cfg = ArmConfig {
        link_masses: vec![0.0; 3],
        ..general_arm()
    };
    let model = FloatingBase::new(&plant_config(9.81), &cfg, &[], &[], &payload(0.0)).unwrap();
    let mut sys = FloatingSystem::default();
    let a = model.accelerations(&general_state(), &FloatingInput::default(), false, &mut sys);
    assert!(
        a.v_dot
            .iter()
            .chain(a.theta_ddot[..3].iter())
            .all(|v| v.is_nan()),
        "{a:?}"
    );
    // The base rows alone (prescribed θ̈) are still regular: the body carries them.
    let (acc, _) = model.prescribed_joint_motion(
        &general_state(),
        &FloatingInput::default(),
        false,
        &[0.0; MAX_JOINTS],
        &mut sys,
    );
    assert!((acc.v_dot + 9.81 * Vec3::z()).norm() < 1e-12, "{acc:?}");
}

#[test]
fn an_unassembled_system_is_all_zero() {
    let sys = FloatingSystem::default();
    assert_eq!(sys.dof, 0);
    assert!(sys.mass_matrix().iter().flatten().all(|v| *v == 0.0));
    assert!(sys.bias().iter().all(|v| *v == 0.0));
}

#[test]
fn accessors() {
    let model = general_model(
        9.81,
        1e-3,
        &Payload {
            mass: 0.5,
            t_grasp: 2.0,
        },
    );
    assert_eq!((model.joint_count(), model.dof()), (3, 9));
    assert_eq!(model.arm().joint_count(), 3);
    assert_eq!(model.arm().frame_count(), 4);
    assert_eq!(model.drive(2).armature, 3e-3);
    assert_eq!(model.payload().t_grasp, 2.0);
    assert!(!model.payload_held(1.9) && model.payload_held(2.0));
    assert!((model.total_mass(false) - 1.9).abs() < 1e-14);
    assert!((model.total_mass(true) - 2.4).abs() < 1e-14);
}

#[test]
fn a_step_refuses_an_empty_or_non_finite_interval() {
    let model = FloatingBase::new(
        &plant_config(9.81),
        &ArmConfig::default(),
        &[],
        &[],
        &payload(0.0),
    )
    .unwrap();
    let s = general_state();
    let mut sys = FloatingSystem::default();
    for (t0, t1) in [(0.0, 0.0), (0.0, f64::NAN), (1.0, f64::INFINITY)] {
        let r = model.step_to(
            t0,
            t1,
            &s,
            &FloatingInput::default(),
            &mut HeldLoads::default(),
            &mut sys,
        );
        assert_eq!(
            r.map(|_| ()),
            crate::plant::check_step(t0, t1),
            "[{t0}, {t1}]"
        );
        assert!(crate::plant::check_step(t0, t1).is_err());
    }
}
