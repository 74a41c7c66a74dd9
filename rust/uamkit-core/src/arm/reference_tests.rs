//! An independent reference for the arm (issue 17), used only by tests.
//!
//! Frames are products of 4×4 homogeneous transforms built from first principles (SPEC
//! §2: `T_{j-1,j} = RotX(α_{j-1}) TransX(a_{j-1}) RotZ(θ_j) TransZ(d_j)`, frame 0 placed
//! in B by `Trans(p) Rz(yaw) Ry(pitch) Rx(roll)`), so no code is shared with the forward
//! recursion of [`ArmModel`] (which works on rotation columns and rigid transport).
//! Velocities and accelerations are five-point central finite differences of those
//! positions along the joint path `q(s) = q + q̇ s + q̈ s²/2` at `s = 0` (whose first and
//! second derivatives at 0 are `q̇` and `q̈`). The property tests compare the model with
//! the reference for random DH tables (nonzero `d`, arbitrary `α`, fixed rows), random
//! mounts (rotation included) and 1 to [`MAX_FRAMES`] rows; the boundary tests check
//! every validation limit at and beyond it, with the exact error message.

use nalgebra::Matrix4;
use proptest::prelude::*;

use super::*;

type M4 = Matrix4<f64>;

fn rot_x4(a: f64) -> M4 {
    let (s, c) = a.sin_cos();
    M4::new(
        1.0, 0.0, 0.0, 0.0, //
        0.0, c, -s, 0.0, //
        0.0, s, c, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn rot_y4(a: f64) -> M4 {
    let (s, c) = a.sin_cos();
    M4::new(
        c, 0.0, s, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        -s, 0.0, c, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn rot_z4(a: f64) -> M4 {
    let (s, c) = a.sin_cos();
    M4::new(
        c, -s, 0.0, 0.0, //
        s, c, 0.0, 0.0, //
        0.0, 0.0, 1.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    )
}

fn trans4(x: f64, y: f64, z: f64) -> M4 {
    M4::new(
        1.0, 0.0, 0.0, x, //
        0.0, 1.0, 0.0, y, //
        0.0, 0.0, 1.0, z, //
        0.0, 0.0, 0.0, 1.0,
    )
}

/// Frame 0 in B.
fn mount4(m: &Mount) -> M4 {
    let [x, y, z] = m.translation;
    let [roll, pitch, yaw] = m.rpy;
    trans4(x, y, z) * rot_z4(yaw) * rot_y4(pitch) * rot_x4(roll)
}

/// `T_{j-1,j}` of one row with the whole joint angle `theta`.
fn link4(row: &DhRow, theta: f64) -> M4 {
    rot_x4(row.alpha) * trans4(row.a, 0.0, 0.0) * rot_z4(theta) * trans4(0.0, 0.0, row.d)
}

/// Origins `o_1 … o_n` (m, B) for the joint angles `q` (one per joint row, rad).
pub(crate) fn origins(cfg: &ArmConfig, q: &[f64]) -> Vec<Vec3> {
    let mut t = mount4(&cfg.mount);
    let mut joint = q.iter();
    cfg.dh
        .iter()
        .map(|row| {
            let offset = if row.joint {
                *joint.next().unwrap()
            } else {
                0.0
            };
            t *= link4(row, row.theta + offset);
            Vec3::new(t[(0, 3)], t[(1, 3)], t[(2, 3)])
        })
        .collect()
}

/// Point-mass positions (m, B): the segment midpoints, then the payload slot at `o_n`.
pub(crate) fn points(cfg: &ArmConfig, q: &[f64]) -> Vec<Vec3> {
    let o = origins(cfg, q);
    let mut p: Vec<Vec3> = o.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
    p.push(*o.last().unwrap());
    p
}

/// Five-point central differences of `f` at 0 with step `h`: `(f(0), f'(0), f''(0))`,
/// errors `O(h⁴)`.
pub(crate) fn fd5<F: Fn(f64) -> Vec<f64>>(f: F, h: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (m2, m1, z, p1, p2) = (f(-2.0 * h), f(-h), f(0.0), f(h), f(2.0 * h));
    let d1 = (0..z.len())
        .map(|i| (m2[i] - 8.0 * m1[i] + 8.0 * p1[i] - p2[i]) / (12.0 * h))
        .collect();
    let d2 = (0..z.len())
        .map(|i| (-m2[i] + 16.0 * m1[i] - 30.0 * z[i] + 16.0 * p1[i] - p2[i]) / (12.0 * h * h))
        .collect();
    (z, d1, d2)
}

/// The joint angles at `s` along `q(s) = q + q̇ s + q̈ s²/2`.
pub(crate) fn joint_path(js: &JointState, s: f64) -> Vec<f64> {
    (0..js.n)
        .map(|j| js.q[j] + js.qd[j] * s + 0.5 * js.qdd[j] * s * s)
        .collect()
}

/// Flattens points into `[x0, y0, z0, x1, …]`.
fn flat(p: &[Vec3]) -> Vec<f64> {
    p.iter().flat_map(|v| [v.x, v.y, v.z]).collect()
}

/// Back from [`flat`].
fn unflat(v: &[f64]) -> Vec<Vec3> {
    v.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect()
}

/// Reference `(ρ, ρ̇, ρ̈)` of every point mass for the joint state `js`.
pub(crate) fn reference_points(
    cfg: &ArmConfig,
    js: &JointState,
) -> (Vec<Vec3>, Vec<Vec3>, Vec<Vec3>) {
    let (p, v, a) = fd5(|s| flat(&points(cfg, &joint_path(js, s))), 1e-3);
    (unflat(&p), unflat(&v), unflat(&a))
}

// ---------------------------------------------------------------------------------------
// Strategies, shared with the mass-term tests (`plant/mass.rs`).

/// An angle, often one of the special values the model treats on a fast path (0) or
/// where signs matter most (±π/2, π).
fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(std::f64::consts::FRAC_PI_2),
        Just(-std::f64::consts::FRAC_PI_2),
        Just(std::f64::consts::PI),
        -std::f64::consts::PI..std::f64::consts::PI,
    ]
}

/// A length, m (zero sometimes: the `d = 0` fast path).
fn length() -> impl Strategy<Value = f64> {
    prop_oneof![1 => Just(0.0), 3 => -0.3..0.3f64]
}

fn dh_row() -> impl Strategy<Value = DhRow> {
    (
        angle(),
        length(),
        length(),
        angle(),
        prop::bool::weighted(0.7),
    )
        .prop_map(|(alpha, a, d, theta, joint)| DhRow {
            alpha,
            a,
            d,
            theta,
            joint,
        })
}

/// A random mount: translation in ±0.2 m, roll and yaw anywhere, pitch within ±1.5 rad.
fn mount() -> impl Strategy<Value = Mount> {
    (
        prop::array::uniform3(-0.2..0.2f64),
        (angle(), -1.5..1.5f64, angle()),
    )
        .prop_map(|(translation, (r, p, y))| Mount {
            translation,
            rpy: [r, p, y],
        })
}

/// A random valid arm (1 to [`MAX_FRAMES`] rows, link masses in `[0, 0.3]` kg, some
/// exactly 0) with fixed joint angles, and a joint state (rad, rad/s, rad/s²) for it.
pub(crate) fn arm_and_state() -> impl Strategy<Value = (ArmConfig, JointState)> {
    (
        prop::collection::vec(dh_row(), 1..=MAX_FRAMES),
        mount(),
        prop::array::uniform8(-3.2..3.2f64),
        prop::array::uniform8(-2.0..2.0f64),
        prop::array::uniform8(-5.0..5.0f64),
        prop::collection::vec(prop_oneof![1 => Just(0.0), 4 => 0.0..0.3f64], MAX_FRAMES),
    )
        .prop_map(|(dh, mount, q, qd, qdd, masses)| {
            let joints = dh.iter().filter(|r| r.joint).count();
            let cfg = ArmConfig {
                link_masses: masses[..dh.len() - 1].to_vec(),
                joints: JointTrajectoryConfig::Fixed {
                    angles: q[..joints].to_vec(),
                },
                dh,
                mount,
                ..Default::default()
            };
            let mut js = JointState {
                n: joints,
                ..Default::default()
            };
            js.q[..joints].copy_from_slice(&q[..joints]);
            js.qd[..joints].copy_from_slice(&qd[..joints]);
            js.qdd[..joints].copy_from_slice(&qdd[..joints]);
            (cfg, js)
        })
}

/// [`arm_and_state`] with the arm's model.
pub(crate) fn model_and_state() -> impl Strategy<Value = (ArmConfig, ArmModel, JointState)> {
    arm_and_state().prop_map(|(cfg, js)| {
        let arm = ArmModel::new(&cfg).unwrap();
        (cfg, arm, js)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Origins, `ρ`, `ρ̇` and `ρ̈` of the forward recursion equal the transform products
    /// and their finite differences.
    #[test]
    fn kinematics_match_the_homogeneous_transform_reference(
        (cfg, arm, js) in model_and_state()
    ) {
        let k = arm.kinematics_at(&js);
        let n = cfg.dh.len();
        prop_assert_eq!((k.frames, k.masses), (n, n));
        let o = origins(&cfg, &js.q[..js.n]);
        for j in 0..n {
            prop_assert!((k.origins[j] - o[j]).norm() < 1e-13, "o{} {:?} vs {:?}", j + 1,
                         k.origins[j], o[j]);
        }
        let (p, v, a) = reference_points(&cfg, &js);
        for i in 0..n {
            prop_assert!((k.rho[i] - p[i]).norm() < 1e-13, "ρ{i} {:?} vs {:?}", k.rho[i], p[i]);
            prop_assert!((k.rho_dot[i] - v[i]).norm() < 1e-9, "ρ̇{i} {:?} vs {:?}",
                         k.rho_dot[i], v[i]);
            prop_assert!((k.rho_ddot[i] - a[i]).norm() < 2e-7, "ρ̈{i} {:?} vs {:?}",
                         k.rho_ddot[i], a[i]);
        }
        // The joint state as the trajectory gives it (fixed angles) lands in the same place.
        let kt = arm.kinematics(3.0);
        for j in 0..n {
            prop_assert!((kt.origins[j] - o[j]).norm() < 1e-13);
            prop_assert_eq!(kt.rho_dot[j], Vec3::zeros());
        }
        prop_assert_eq!(arm.mount_point(), Vec3::from(cfg.mount.translation));
        prop_assert_eq!(arm.link_masses(), &cfg.link_masses[..]);
        prop_assert_eq!(arm.joint_trajectory().eval(0.0).n, js.n);
        prop_assert_eq!(cfg.joint_count(), js.n);
    }

    /// Writing into a reused buffer gives the same kinematics as a fresh one (the
    /// in-place midpoint pass must not read entries it has already overwritten).
    #[test]
    fn kinematics_into_a_used_buffer((_, arm, js) in model_and_state(),
                                     (_, other, ojs) in model_and_state()) {
        let mut k = other.kinematics_at(&ojs);
        arm.kinematics_into(&js, &mut k);
        let fresh = arm.kinematics_at(&js);
        let n = fresh.frames;
        prop_assert_eq!((k.frames, k.masses), (n, n));
        prop_assert_eq!(&k.origins[..n], &fresh.origins[..n]);
        prop_assert_eq!(&k.rho[..n], &fresh.rho[..n]);
        prop_assert_eq!(&k.rho_dot[..n], &fresh.rho_dot[..n]);
        prop_assert_eq!(&k.rho_ddot[..n], &fresh.rho_ddot[..n]);
    }
}

/// A single hand-checked row with every DH parameter nonzero (no property-test luck
/// needed): `α = π/2`, `a = 0.1`, `d = 0.2`, `θ = π/2 + q`, mount at `(0, 0, -0.05)`
/// without rotation. At `q = 0`: `o_1 = (0.1, 0, -0.05) + RotX(π/2) (0, 0, 0.2)
/// = (0.1, -0.2, -0.05)`; a second row `a = 0.3` along `x_1 = RotX(π/2) RotZ(π/2) x̂ = (0, 0, 1)`.
#[test]
fn general_rows_by_hand() {
    let row = |alpha, a, d, theta, joint| DhRow {
        alpha,
        a,
        d,
        theta,
        joint,
    };
    let half = std::f64::consts::FRAC_PI_2;
    let cfg = ArmConfig {
        dh: vec![
            row(half, 0.1, 0.2, half, true),
            row(0.0, 0.3, 0.0, 0.0, false),
        ],
        mount: Mount {
            translation: [0.0, 0.0, -0.05],
            rpy: [0.0, 0.0, 0.0],
        },
        link_masses: vec![1.0],
        joints: JointTrajectoryConfig::Fixed { angles: vec![0.0] },
        ..Default::default()
    };
    let arm = ArmModel::new(&cfg).unwrap();
    let mut js = JointState {
        n: 1,
        ..Default::default()
    };
    js.qd[0] = 2.0;
    js.qdd[0] = 3.0;
    let k = arm.kinematics_at(&js);
    let o1 = Vec3::new(0.1, -0.2, -0.05);
    let o2 = o1 + Vec3::new(0.0, 0.0, 0.3);
    assert!((k.origins[0] - o1).norm() < 1e-15, "{:?}", k.origins[0]);
    assert!((k.origins[1] - o2).norm() < 1e-15, "{:?}", k.origins[1]);
    // Joint 1 turns about z_1 = RotX(π/2) ẑ = (0, -1, 0): o_2 moves with
    // ω × (o_2 - o_1) = 2 (0, -1, 0) × (0, 0, 0.3) = (-0.6, 0, 0).
    assert!((k.rho_dot[1] - Vec3::new(-0.6, 0.0, 0.0)).norm() < 1e-15);
    assert!((k.rho_dot[0] - Vec3::new(-0.3, 0.0, 0.0)).norm() < 1e-15);
    // Acceleration: q̈ z × r + ω × (ω × r) = (-0.9, 0, 0) + (0, 0, -1.2).
    assert!((k.rho_ddot[1] - Vec3::new(-0.9, 0.0, -1.2)).norm() < 1e-15);
    // The reference agrees (and the hand numbers are not a shared mistake).
    let (p, v, a) = reference_points(&cfg, &js);
    assert!((p[1] - o2).norm() < 1e-15);
    assert!((v[1] - k.rho_dot[1]).norm() < 1e-10 && (a[1] - k.rho_ddot[1]).norm() < 1e-7);
}

// ---------------------------------------------------------------------------------------
// Validation limits, at and beyond each, with the exact messages.

fn rows(n: usize) -> Vec<DhRow> {
    (0..n)
        .map(|j| DhRow {
            alpha: 0.1 * j as f64,
            a: 0.05,
            d: 0.01,
            theta: 0.0,
            joint: true,
        })
        .collect()
}

/// A valid arm with `n` rows, all joints, fixed angles.
fn arm_with(n: usize) -> ArmConfig {
    ArmConfig {
        dh: rows(n),
        mount: ArmConfig::paper_mount(),
        link_masses: vec![0.1; n.saturating_sub(1)],
        joints: JointTrajectoryConfig::Fixed {
            angles: vec![0.2; n],
        },
        ..Default::default()
    }
}

fn message(cfg: &ArmConfig) -> String {
    match ArmModel::new(cfg) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
}

#[test]
fn row_count_limits() {
    assert_eq!(
        message(&arm_with(0)),
        "invalid value for `arm.dh`: 0 rows (expected 1 to 8 rows)"
    );
    for n in [1, 2, MAX_FRAMES - 1, MAX_FRAMES] {
        assert_eq!(message(&arm_with(n)), "ok", "{n} rows");
        let arm = ArmModel::new(&arm_with(n)).unwrap();
        assert_eq!(arm.kinematics(0.0).frames, n);
    }
    assert_eq!(
        message(&arm_with(MAX_FRAMES + 1)),
        "invalid value for `arm.dh`: 9 rows (expected 1 to 8 rows)"
    );
    // A trajectory for more than MAX_JOINTS joints cannot be built on its own either.
    let too_many = JointTrajectoryConfig::Fixed {
        angles: vec![0.0; MAX_JOINTS + 1],
    };
    assert_eq!(
        too_many.build().unwrap_err().to_string(),
        "invalid value for `arm.joints`: 9 (expected at most 8 joints)"
    );
    let most = JointTrajectoryConfig::Fixed {
        angles: vec![0.5; MAX_JOINTS],
    };
    assert_eq!(most.build().unwrap().eval(0.0).q, [0.5; MAX_JOINTS]);
}

#[test]
fn non_finite_dh_and_mount_entries() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for j in 0..3 {
            for (name, set) in [
                (
                    "alpha",
                    (|r: &mut DhRow, v| r.alpha = v) as fn(&mut DhRow, f64),
                ),
                ("a", |r, v| r.a = v),
                ("d", |r, v| r.d = v),
                ("theta", |r, v| r.theta = v),
            ] {
                let mut cfg = arm_with(3);
                set(&mut cfg.dh[j], bad);
                assert_eq!(
                    message(&cfg),
                    format!(
                        "invalid value for `arm.dh[{j}].{name}`: {bad} (expected a finite number)"
                    )
                );
            }
            for (name, entry) in [
                (
                    "translation",
                    (|c: &mut ArmConfig| &mut c.mount.translation)
                        as fn(&mut ArmConfig) -> &mut [f64; 3],
                ),
                ("rpy", |c| &mut c.mount.rpy),
            ] {
                let mut cfg = arm_with(3);
                entry(&mut cfg)[j] = bad;
                assert_eq!(
                    message(&cfg),
                    format!(
                        "invalid value for `arm.mount.{name}[{j}]`: {bad} (expected a finite number)"
                    )
                );
            }
        }
    }
    // Large but finite values are accepted.
    let mut cfg = arm_with(3);
    cfg.dh[2].d = 1e300;
    cfg.mount.rpy[2] = -1e300;
    assert_eq!(message(&cfg), "ok");
}

#[test]
fn link_mass_limits() {
    for n in [1, 2, 5, MAX_FRAMES] {
        for wrong in [n, n + 1].into_iter().chain(n.checked_sub(2)) {
            let mut cfg = arm_with(n);
            cfg.link_masses = vec![0.1; wrong];
            assert_eq!(
                message(&cfg),
                format!(
                    "invalid value for `arm.link_masses`: {wrong} masses (expected {} masses, \
                     one per segment between consecutive DH frames)",
                    n - 1
                ),
                "{n} rows"
            );
        }
    }
    for (m, ok) in [
        (0.0, true),
        (-0.0, true),
        (1e-300, true),
        (1e6, true),
        (-1e-300, false),
        (-1.0, false),
        (f64::NAN, false),
        (f64::INFINITY, false),
    ] {
        let mut cfg = arm_with(4);
        cfg.link_masses[1] = m;
        let want = if ok {
            "ok".to_string()
        } else {
            format!("invalid value for `arm.link_masses[1]`: {m} (expected a finite mass >= 0 kg)")
        };
        assert_eq!(message(&cfg), want, "mass {m}");
    }
}

#[test]
fn joint_count_must_match_the_joint_rows() {
    let mut cfg = arm_with(4);
    cfg.dh[3].joint = false;
    assert_eq!(cfg.joint_count(), 3);
    assert_eq!(
        message(&cfg),
        "invalid value for `arm.joints`: a trajectory for 4 joints \
         (expected 3 joints, as many as the DH table's joint rows)"
    );
    cfg.joints = JointTrajectoryConfig::Fixed {
        angles: vec![0.2; 3],
    };
    assert_eq!(message(&cfg), "ok");
    cfg.joints = JointTrajectoryConfig::Fixed {
        angles: vec![0.2, f64::NAN, 0.0],
    };
    assert_eq!(
        message(&cfg),
        "invalid value for `arm.joints.angles[1]`: NaN (expected a finite number)"
    );
    // No joint rows at all: an arm of fixed rows with an empty trajectory is valid.
    let mut cfg = arm_with(2);
    cfg.dh.iter_mut().for_each(|r| r.joint = false);
    cfg.joints = JointTrajectoryConfig::Fixed { angles: vec![] };
    assert_eq!(message(&cfg), "ok");
    // The paper trajectory drives exactly 3 joints.
    let mut cfg = arm_with(2);
    cfg.joints = JointTrajectoryConfig::Paper;
    assert_eq!(
        message(&cfg),
        "invalid value for `arm.joints`: a trajectory for 3 joints \
         (expected 2 joints, as many as the DH table's joint rows)"
    );
}

#[test]
fn dh_rows_parse_with_their_defaults_and_the_paper_values() {
    let cfg: ArmConfig = toml::from_str(
        "dh = [{ alpha = 0.5, a = 0.1 }, \
               { alpha = 0.0, a = 0.2, d = 0.05, theta = 0.3, joint = false }]\n\
         link_masses = [0.1]\n\
         [joints]\ntype = 'fixed'\nangles = [0.25]\n",
    )
    .unwrap();
    // `d` and `theta` default to 0, `joint` to true.
    assert_eq!(
        cfg.dh,
        vec![
            DhRow {
                alpha: 0.5,
                a: 0.1,
                d: 0.0,
                theta: 0.0,
                joint: true,
            },
            DhRow {
                alpha: 0.0,
                a: 0.2,
                d: 0.05,
                theta: 0.3,
                joint: false,
            },
        ]
    );
    assert_eq!(cfg.joint_count(), 1);
    assert!(ArmModel::new(&cfg).is_ok());
    // An empty `[arm]` is the paper's arm (SPEC §2), value by value.
    let paper: ArmConfig = toml::from_str("").unwrap();
    assert_eq!(paper, ArmConfig::default());
    let half = std::f64::consts::FRAC_PI_2;
    let table: Vec<(f64, f64, f64, f64, bool)> = paper
        .dh
        .iter()
        .map(|r| (r.alpha, r.a, r.d, r.theta, r.joint))
        .collect();
    assert_eq!(
        table,
        vec![
            (0.0, 0.03, 0.0, 0.0, true),
            (-half, 0.06, 0.0, 0.0, true),
            (0.0, 0.08, 0.0, 0.0, true),
            (0.0, 0.03, 0.0, 0.0, false),
        ]
    );
    assert_eq!(paper.mount.translation, [0.0, 0.0, -0.05]);
    assert_eq!(paper.mount.rpy, [std::f64::consts::PI, 0.0, 0.0]);
    assert_eq!(paper.link_masses, vec![0.05, 0.08, 0.09]);
    assert_eq!(paper.joints, JointTrajectoryConfig::Paper);
    // Unknown keys are refused (a typo must not silently fall back to a default).
    assert!(toml::from_str::<ArmConfig>("dh = [{ alpha = 0.0, a = 0.1, dd = 1.0 }]").is_err());
}
