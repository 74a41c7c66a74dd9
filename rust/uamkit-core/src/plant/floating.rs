//! The torque-actuated arm (SPEC §11): the UAM as a floating-base multibody with `6 + n`
//! degrees of freedom, the joint angles being states driven by joint torques.
//!
//! Coordinates `ξ = (X, q, θ)` and velocities `ν = (V, Ω, θ̇)`: `X` position of O (m, W),
//! `V = Ẋ` (m/s, W), `q = [w, x, y, z]` body to world (the convention of [`State`]), `Ω`
//! body rates (rad/s, B), `θ`, `θ̇` the actuated joints (rad, rad/s) in DH-row order. The
//! state vector has `13 + 2n` entries `[X, V, q, Ω, θ, θ̇]`.
//!
//! Bodies (SPEC §2, §11): the base (mass `m_b` at O, inertia `J_b` about O, B axes); link
//! point masses at the segment midpoints, each with an optional rotational inertia
//! (diagonal in its link frame, about the point mass; point mass `i` moves with frame
//! `i`, see [`crate::arm::frames`]); the payload, a point mass at the last frame's origin
//! while held. The equations of motion are
//!
//! ```text
//! M(q, θ) ν̇ + c(ξ, ν) = Q
//! ```
//!
//! with `M` the mass matrix of the kinetic energy `T = ½ νᵀ M ν` plus the joint armature
//! `I_a,j` on joint `j`'s diagonal entry, `c` the Coriolis, centrifugal and gravity terms,
//! and `Q` the generalized forces of the thrust `f R e3` at O (W), the control torque `τ`
//! and `τ_ext` (B) on the base, `F_ext` at O (W), and per joint the internal torque
//! `τ_j - b_j θ̇_j - τ_c,j tanh(θ̇_j / ω_c) + τ_lim,j` ([`JointDrive::internal_torque`])
//! about the joint axis, on the link with its reaction on the preceding body (so it only
//! enters joint `j`'s row of `Q`).
//!
//! `M` and `c` are assembled by Kane's method from the arm's Jacobians
//! ([`ArmFrames`]): with `P_i` the partial velocities of point mass `i` (B axes) in body
//! form `(Rᵀ V, Ω, θ̇) ↦ Rᵀ V + Ω × ρ_i + J_i θ̇`, `M_body = Σ m_i P_iᵀ P_i + Σ A_fᵀ I_f A_f +
//! diag(m_b I, J_b, I_a)` and `c_body = Σ P_iᵀ m_i (a_i⁰ + g Rᵀ e3) + Σ A_fᵀ (I_f α_f⁰ + ω_f
//! × I_f ω_f) + (0, Ω × J_b Ω, 0)`, where `A_f` are link `f`'s angular partial velocities,
//! `a_i⁰ = Ω×(Ω×ρ_i) + 2 Ω×ρ̇_i + ρ̈_i|_{θ̈=0}` and `α_f⁰ = ω̇_f|_{θ̈=0} + Ω × ω_f` the
//! accelerations at `ν̇ = 0`, `I_f` link `f`'s inertia in B axes and `ω_f` its angular
//! velocity (B axes). For `ν` with `V` in W, `M = Pᵀ M_body P` with `P = diag(Rᵀ, I, I)`:
//! the top-left block is `m I` (`m` the total mass) and the base block is exactly SPEC
//! §3b's. The solve eliminates `V̇` and factors the rest (see [`FloatingSystem`]).

use nalgebra::{Quaternion, SVector, UnitQuaternion};

use super::{compose_derivative, Loads, Payload, PlantConfig, State, ThrustLine};
pub use crate::arm::drive::{JointDrive, JointLimits, COULOMB_RATE};
use crate::arm::frames::ArmFrames;
use crate::arm::{ArmConfig, ArmModel, JointState, MAX_JOINTS, MAX_MASSES};
use crate::integrate::{rk4_step_to, Dynamics};
use crate::math::{skew, Mat3, Vec3};
use crate::{Error, Result};

/// Largest number of degrees of freedom: 6 for the base plus [`MAX_JOINTS`].
pub const MAX_DOF: usize = 6 + MAX_JOINTS;
/// Largest state dimension `13 + 2 n`.
pub const MAX_STATE: usize = 13 + 2 * MAX_JOINTS;
/// The `13 + 2n` state of the actuated plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloatingState {
    /// Position of O, m (W).
    pub x: Vec3,
    /// Velocity of O, m/s (W).
    pub v: Vec3,
    /// Attitude, body to world.
    pub q: UnitQuaternion<f64>,
    /// Body rates, rad/s (B).
    pub omega: Vec3,
    /// Number of joints `n`.
    pub n: usize,
    /// Joint angles (the first `n`), rad.
    pub theta: [f64; MAX_JOINTS],
    /// Joint rates (the first `n`), rad/s.
    pub theta_dot: [f64; MAX_JOINTS],
}

impl FloatingState {
    /// The base state `base` with joint angles `theta` (rad) and rates `theta_dot`
    /// (rad/s), one per joint (at most [`MAX_JOINTS`]).
    pub fn new(base: &State, theta: &[f64], theta_dot: &[f64]) -> Result<Self> {
        if theta.len() > MAX_JOINTS {
            return Err(Error::invalid(
                "theta",
                format!("{} angles", theta.len()),
                format!("at most {MAX_JOINTS} joint angles"),
            ));
        }
        if theta_dot.len() != theta.len() {
            return Err(Error::invalid(
                "theta_dot",
                format!("{} rates", theta_dot.len()),
                format!("{} rates, one per joint angle", theta.len()),
            ));
        }
        let mut s = FloatingState {
            x: base.x,
            v: base.v,
            q: base.q,
            omega: base.omega,
            n: theta.len(),
            theta: [0.0; MAX_JOINTS],
            theta_dot: [0.0; MAX_JOINTS],
        };
        s.theta[..theta.len()].copy_from_slice(theta);
        s.theta_dot[..theta.len()].copy_from_slice(theta_dot);
        Ok(s)
    }

    /// The 13-component base state `[X, V, q, Ω]`.
    pub fn base(&self) -> State {
        State {
            x: self.x,
            v: self.v,
            q: self.q,
            omega: self.omega,
        }
    }

    /// State dimension `13 + 2n`.
    pub fn dimension(&self) -> usize {
        13 + 2 * self.n
    }

    /// As a flat vector `[X, V, q(w,x,y,z), Ω, θ (n), θ̇ (n)]`, zero beyond `13 + 2n`.
    pub fn to_vector(&self) -> SVector<f64, MAX_STATE> {
        let mut y = SVector::<f64, MAX_STATE>::zeros();
        y.fixed_rows_mut::<13>(0)
            .copy_from(&self.base().to_vector());
        for j in 0..self.n {
            y[13 + j] = self.theta[j];
            y[13 + self.n + j] = self.theta_dot[j];
        }
        y
    }

    /// From the `13 + 2n` numbers `[X, V, q(w,x,y,z), Ω, θ (n), θ̇ (n)]` of a plant with
    /// `n` joints (e.g. from Python); the quaternion is renormalised. Errors on another
    /// length, a non-finite entry or a zero quaternion, naming the entry.
    pub fn from_slice(y: &[f64], n: usize) -> Result<Self> {
        let want = 13 + 2 * n;
        if n > MAX_JOINTS || y.len() != want {
            return Err(Error::invalid(
                "state",
                format!("{} entries", y.len()),
                format!("{want} entries [X, V, q, Ω, θ, θ̇] (13 + 2n with n = {n} joints)"),
            ));
        }
        if let Some((i, v)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::invalid(format!("state[{i}]"), v, "a finite number"));
        }
        let norm = y[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            return Err(Error::invalid(
                "state[6..10]",
                "[0, 0, 0, 0]",
                "a non-zero quaternion [w, x, y, z]",
            ));
        }
        let mut v = SVector::<f64, MAX_STATE>::zeros();
        v.as_mut_slice()[..want].copy_from_slice(y);
        Ok(Self::from_vector(&v, n))
    }

    /// From a flat vector with `n` joints (see [`FloatingState::to_vector`]); the
    /// quaternion is renormalised.
    pub fn from_vector(y: &SVector<f64, MAX_STATE>, n: usize) -> Self {
        let mut s = Self::from_stage_vector(y, n);
        s.q = UnitQuaternion::from_quaternion(*s.q.quaternion());
        s
    }

    /// From a flat vector with `n` joints without renormalising the quaternion (an RK4
    /// stage state).
    pub fn from_stage_vector(y: &SVector<f64, MAX_STATE>, n: usize) -> Self {
        let mut s = FloatingState {
            x: y.fixed_rows::<3>(0).into_owned(),
            v: y.fixed_rows::<3>(3).into_owned(),
            q: UnitQuaternion::new_unchecked(Quaternion::new(y[6], y[7], y[8], y[9])),
            omega: y.fixed_rows::<3>(10).into_owned(),
            n,
            theta: [0.0; MAX_JOINTS],
            theta_dot: [0.0; MAX_JOINTS],
        };
        for j in 0..n {
            s.theta[j] = y[13 + j];
            s.theta_dot[j] = y[13 + n + j];
        }
        s
    }

    /// The joint state `(θ, θ̇, θ̈ = 0)`.
    fn joints(&self) -> JointState {
        JointState {
            n: self.n,
            q: self.theta,
            qd: self.theta_dot,
            qdd: [0.0; MAX_JOINTS],
        }
    }
}

/// Inputs held over a step of the actuated plant, with the external loads.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FloatingInput {
    /// Total thrust `f`, N (along `+z_B`, at O).
    pub thrust: f64,
    /// Control torque `τ` on the base, N·m (B).
    pub torque: Vec3,
    /// Applied drive torques `τ_j` (after the torque limit, [`JointDrive::apply`]), N·m;
    /// friction and limit torques are added from the state.
    pub joint_torque: [f64; MAX_JOINTS],
    /// External force `F_ext` on O, N (W).
    pub force: Vec3,
    /// External pure moment `τ_ext` on the base, N·m (B).
    pub ext_torque: Vec3,
}

/// Accelerations `ν̇` of the actuated plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloatingAccel {
    /// `V̇ = Ẍ`, m/s² (W).
    pub v_dot: Vec3,
    /// `Ω̇`, rad/s² (B).
    pub omega_dot: Vec3,
    /// Number of joints.
    pub n: usize,
    /// `θ̈` (the first `n`), rad/s².
    pub theta_ddot: [f64; MAX_JOINTS],
}

/// Momentum of the whole vehicle (bodies only; the armature is a reflected inertia on
/// the joint coordinate, not a body, and carries none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloatingMomentum {
    /// Linear momentum, N·s (W).
    pub linear: Vec3,
    /// Angular momentum about the world origin, N·m·s (W).
    pub angular: Vec3,
    /// System CoG, m (W).
    pub cog: Vec3,
}

impl FloatingMomentum {
    /// Angular momentum about the fixed world point `point` (m, W), N·m·s (W):
    /// `L_0 - point × p`; about the CoG with `point = cog`.
    pub fn about(&self, point: &Vec3) -> Vec3 {
        self.angular - point.cross(&self.linear)
    }
}

/// Size of the reduced system in `(Ω̇, θ̈)` left after eliminating `V̇`.
const MAX_REDUCED: usize = 3 + MAX_JOINTS;

/// The assembled equations `M ν̇ + c = Q` at one state, with the frames they came from
/// and the factorisation: the scratch space of [`FloatingBase`] (no allocation).
///
/// Stored in body form (rows of `a_O = Rᵀ V̇` in B), where the blocks do not depend on the
/// attitude: `M_body = [[m I, X], [Xᵀ, C]]` with `m` the total mass, `X` (3 × (3+n)) the
/// coupling of `a_O` with `(Ω̇, θ̈)` — `X = [-S(Σ m_i ρ_i), Σ m_i J_i]` — and `C` the block
/// of `(Ω, θ̇)`. [`FloatingSystem::mass_matrix`] and [`FloatingSystem::bias`] give `M` and
/// `c` for `ν = (V (W), Ω (B), θ̇)`. Solves eliminate `a_O` (the block `m I` is trivial)
/// and factor the Schur complement `C - Xᵀ X / m` (for the base rows alone its leading
/// 3 × 3 block is the inertia about the CoG, SPEC §3b's `J_c`) as `L D Lᵀ`, the square-root
/// free Cholesky factorisation, on fixed-size arrays.
#[derive(Debug, Clone)]
pub struct FloatingSystem {
    /// Degrees of freedom `6 + n`.
    pub dof: usize,
    /// The arm's frames at `(θ, θ̇, θ̈ = 0)`.
    pub frames: ArmFrames,
    /// `R`, body to world.
    rot: Mat3,
    /// Total mass `m`, kg.
    total: f64,
    /// Columns of `X` (B axes): kg·m for `Ω`, kg·m/rad for the joints.
    coupling: [Vec3; MAX_REDUCED],
    /// `C`, symmetric: kg·m² by entry.
    inertia: [[f64; MAX_REDUCED]; MAX_REDUCED],
    /// `c` of the `a_O` rows, N (B).
    bias_a: Vec3,
    /// `c` of the `(Ω, θ̇)` rows, N·m.
    bias_r: [f64; MAX_REDUCED],
    /// Unit lower factor `L` (strict lower part) of the last factorisation.
    factor: [[f64; MAX_REDUCED]; MAX_REDUCED],
    /// `1 / D` of the last factorisation.
    inv_d: [f64; MAX_REDUCED],
}

impl Default for FloatingSystem {
    fn default() -> Self {
        FloatingSystem {
            dof: 0,
            frames: ArmFrames::zeroed(),
            rot: Mat3::identity(),
            total: 0.0,
            coupling: [Vec3::zeros(); MAX_REDUCED],
            inertia: [[0.0; MAX_REDUCED]; MAX_REDUCED],
            bias_a: Vec3::zeros(),
            bias_r: [0.0; MAX_REDUCED],
            factor: [[0.0; MAX_REDUCED]; MAX_REDUCED],
            inv_d: [0.0; MAX_REDUCED],
        }
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl FloatingSystem {
    /// The mass matrix `M` for `ν = (V (W), Ω (B), θ̇)` (the first `dof` rows and columns;
    /// kg, kg·m, kg·m² by block): `M = Pᵀ M_body P` with `P = diag(Rᵀ, I, I)`. All zero
    /// before the first [`FloatingBase::assemble`].
    pub fn mass_matrix(&self) -> [[f64; MAX_DOF]; MAX_DOF] {
        let mut m = [[0.0; MAX_DOF]; MAX_DOF];
        if self.dof == 0 {
            return m;
        }
        let r = self.dof - 3;
        for i in 0..3 {
            m[i][i] = self.total;
        }
        for c in 0..r {
            let v = self.rot * self.coupling[c];
            for i in 0..3 {
                m[i][3 + c] = v[i];
                m[3 + c][i] = v[i];
            }
            for k in 0..r {
                m[3 + c][3 + k] = self.inertia[c][k];
            }
        }
        m
    }

    /// The bias `c` (Coriolis, centrifugal and gravity terms) for the rows of `ν`: N (W)
    /// for `V`, N·m for `Ω` (B) and the joints. All zero before the first
    /// [`FloatingBase::assemble`].
    pub fn bias(&self) -> [f64; MAX_DOF] {
        let mut c = [0.0; MAX_DOF];
        if self.dof == 0 {
            return c;
        }
        let v = self.rot * self.bias_a;
        c[..3].copy_from_slice(v.as_slice());
        c[3..self.dof].copy_from_slice(&self.bias_r[..self.dof - 3]);
        c
    }

    /// Factors the leading `d × d` block of the Schur complement `C - Xᵀ X / m` as
    /// `L D Lᵀ`; `false` if it is not positive definite.
    fn factor_reduced(&mut self, d: usize) -> bool {
        let d = d.min(MAX_REDUCED);
        let inv_m = 1.0 / self.total;
        // Row i is built in place (only its first i + 1 entries are ever read).
        let mut t = [0.0; MAX_REDUCED];
        for i in 0..d {
            let xi = self.coupling[i];
            let (done, rest) = self.factor.split_at_mut(i);
            let row = &mut rest[0];
            for (j, v) in row.iter_mut().enumerate().take(i + 1) {
                *v = self.inertia[i][j] - xi.dot(&self.coupling[j]) * inv_m;
            }
            // t_j = L_ij D_j, then L_ij = t_j / D_j (t's first j entries are row i's).
            for j in 0..i {
                let tj = row[j] - dot(&t[..j], &done[j][..j]);
                t[j] = tj;
                row[j] = tj * self.inv_d[j];
            }
            let di = row[i] - dot(&t[..i], &row[..i]);
            if !(di > 0.0 && di.is_finite()) {
                return false;
            }
            self.inv_d[i] = 1.0 / di;
        }
        true
    }

    /// Solves with the last factorisation of the leading `d × d` block, `b` overwritten.
    fn solve_factored(&self, d: usize, b: &mut [f64; MAX_REDUCED]) {
        let d = d.min(MAX_REDUCED);
        for i in 0..d {
            b[i] -= dot(&self.factor[i][..i], &b[..i]);
        }
        for i in 0..d {
            b[i] *= self.inv_d[i];
        }
        for i in (0..d).rev() {
            let mut s = b[i];
            for k in i + 1..d {
                s -= self.factor[k][i] * b[k];
            }
            b[i] = s;
        }
    }

    /// Solves the body-form system for the unknowns `a_O` and the first `d` reduced
    /// unknowns, given `beta_a` (N, B) and `beta_r` (the right-hand sides, with any known
    /// reduced unknowns' columns already moved over): `(a_O, x_r)`, NaN if not positive
    /// definite.
    fn solve_body(
        &mut self,
        d: usize,
        beta_a: &Vec3,
        beta_r: &[f64; MAX_REDUCED],
    ) -> (Vec3, [f64; MAX_REDUCED]) {
        let inv_m = 1.0 / self.total;
        let mut x = [0.0; MAX_REDUCED];
        if !self.factor_reduced(d) {
            return (Vec3::from_element(f64::NAN), [f64::NAN; MAX_REDUCED]);
        }
        for c in 0..d {
            x[c] = beta_r[c] - self.coupling[c].dot(beta_a) * inv_m;
        }
        self.solve_factored(d, &mut x);
        let mut a = *beta_a;
        for c in 0..d {
            a -= self.coupling[c] * x[c];
        }
        (a * inv_m, x)
    }
}

/// Refuses the plant idealisations that have no joint reactions (SPEC §11):
/// `plant.thrust_line = "through-cog"` and `plant.ideal_attitude`, with
/// `arm.actuation = "torque"`.
pub fn check_plant_for_torque(plant: &PlantConfig) -> Result<()> {
    if plant.thrust_line != ThrustLine::AtBodyOrigin {
        return Err(Error::invalid(
            "plant.thrust_line",
            "\"through-cog\"",
            "\"at-body-origin\" with arm.actuation = \"torque\" (a thrust line through \
             the moving CoG has no joint reactions)",
        ));
    }
    if plant.ideal_attitude {
        return Err(Error::invalid(
            "plant.ideal_attitude",
            true,
            "false with arm.actuation = \"torque\" (a frozen attitude takes no joint \
             reactions)",
        ));
    }
    Ok(())
}

/// The actuated UAM (SPEC §11): body, arm with link masses and inertias, joint drives and
/// payload. Thrust acts at O (SPEC §3b's rigid rotor frame).
#[derive(Debug, Clone)]
pub struct FloatingBase {
    arm: ArmModel,
    n: usize,
    body_mass: f64,
    j_b: Mat3,
    gravity: f64,
    /// Link point masses, kg (the payload slot zero).
    link_masses: [f64; MAX_MASSES],
    /// Diagonal link inertias in their link frames, kg·m².
    link_inertias: [Vec3; MAX_MASSES],
    drives: [JointDrive; MAX_JOINTS],
    payload: Payload,
}

impl FloatingBase {
    /// Builds the model (validates every field). `link_inertias` holds one diagonal per
    /// link mass (kg·m², about the point mass) or is empty for none: entry `i` in the axes
    /// of frame `i` (DH row `i`, 0-based), the frame link mass `i` (segment `i`) is fixed in;
    /// `drives` one per joint or is empty for ideal drives. Refuses `plant.thrust_line =
    /// "through-cog"` and `plant.ideal_attitude` (SPEC §11: those idealisations have no
    /// joint reactions).
    pub fn new(
        plant: &PlantConfig,
        arm: &ArmConfig,
        link_inertias: &[[f64; 3]],
        drives: &[JointDrive],
        payload: &Payload,
    ) -> Result<Self> {
        plant.validate("plant")?;
        check_plant_for_torque(plant)?;
        payload.validate()?;
        let model = ArmModel::new(arm)?;
        let n = model.joint_count();
        let segments = arm.link_masses.len();
        crate::arm::actuation::check_link_inertias("arm.link_inertias", link_inertias, segments)?;
        let mut inertias = [Vec3::zeros(); MAX_MASSES];
        for (i, d) in link_inertias.iter().enumerate() {
            inertias[i] = Vec3::from(*d);
        }
        if !drives.is_empty() && drives.len() != n {
            return Err(Error::invalid(
                "arm.drive",
                format!("{} drives", drives.len()),
                format!("{n} drives, one per joint (or none for ideal drives)"),
            ));
        }
        let mut dr = [JointDrive::default(); MAX_JOINTS];
        for (j, d) in drives.iter().enumerate() {
            d.validate("arm.drive", j)?;
            dr[j] = *d;
        }
        let mut masses = [0.0; MAX_MASSES];
        masses[..segments].copy_from_slice(&arm.link_masses);
        Ok(FloatingBase {
            arm: model,
            n,
            body_mass: plant.body_mass,
            j_b: Mat3::from_diagonal(&Vec3::from(plant.body_inertia)),
            gravity: plant.gravity,
            link_masses: masses,
            link_inertias: inertias,
            drives: dr,
            payload: *payload,
        })
    }

    /// The arm.
    pub fn arm(&self) -> &ArmModel {
        &self.arm
    }

    /// Number of joints `n`.
    pub fn joint_count(&self) -> usize {
        self.n
    }

    /// Degrees of freedom `6 + n`.
    pub fn dof(&self) -> usize {
        6 + self.n
    }

    /// The drive of joint `j`.
    pub fn drive(&self, j: usize) -> &JointDrive {
        &self.drives[j]
    }

    /// The payload.
    pub fn payload(&self) -> &Payload {
        &self.payload
    }

    /// Whether the payload is held at time `t` (s).
    pub fn payload_held(&self, t: f64) -> bool {
        self.payload.mass > 0.0 && t >= self.payload.t_grasp
    }

    /// Total mass with the payload held or not, kg.
    pub fn total_mass(&self, held: bool) -> f64 {
        let mut m = self.body_mass + self.link_masses.iter().sum::<f64>();
        if held {
            m += self.payload.mass;
        }
        m
    }

    /// Point mass `i` (kg): a link mass, or the payload in the last slot while held.
    #[inline]
    fn mass(&self, i: usize, frames: usize, held: bool) -> f64 {
        if i == frames - 1 {
            if held {
                self.payload.mass
            } else {
                0.0
            }
        } else {
            self.link_masses[i]
        }
    }

    /// Assembles `M` and `c` at the state `s` with the payload held or not into `sys`.
    pub fn assemble(&self, s: &FloatingState, held: bool, sys: &mut FloatingSystem) {
        let n = self.n;
        let r = 3 + n;
        sys.dof = 6 + n;
        self.arm.frames_into(&s.joints(), &mut sys.frames);
        let rot = s.q.to_rotation_matrix().into_inner();
        sys.rot = rot;
        let f = &sys.frames;
        let (c, cr, x) = (&mut sys.inertia, &mut sys.bias_r, &mut sys.coupling);
        // Only the joint block's upper triangle and the joint rows of `c` accumulate; every
        // other entry up to `r` is written below.
        for k in 0..n {
            for row in c[3..=3 + k].iter_mut() {
                row[3 + k] = 0.0;
            }
            cr[3 + k] = 0.0;
        }
        // g Rᵀ e3: gravity's "upward" acceleration in B (the third row of R).
        let g_up: Vec3 = self.gravity * rot.row(2).transpose();
        let w = s.omega;
        let mut s0 = Vec3::zeros();
        let mut total = self.body_mass;
        let mut m_ww = self.j_b;
        let mut c_a = self.body_mass * g_up;
        let mut c_w = w.cross(&(self.j_b * w));
        let mut m_ak = [Vec3::zeros(); MAX_JOINTS];
        let mut m_wk = [Vec3::zeros(); MAX_JOINTS];
        let frames = f.frames;
        for i in 0..f.kin.masses {
            let mi = self.mass(i, frames, held);
            if mi == 0.0 {
                continue;
            }
            let p = f.kin.rho[i];
            let a0 = w.cross(&w.cross(&p)) + 2.0 * w.cross(&f.kin.rho_dot[i]) + f.kin.rho_ddot[i];
            // Inertia plus gravity at ν̇ = 0 (B).
            let fi = mi * (a0 + g_up);
            total += mi;
            s0 += mi * p;
            m_ww += mi * (p.norm_squared() * Mat3::identity() - p * p.transpose());
            c_a += fi;
            c_w += p.cross(&fi);
            let jac = &f.jac[i];
            for k in 0..f.moved_by[i] {
                let jk = jac[k];
                let mjk = mi * jk;
                m_ak[k] += mjk;
                m_wk[k] += p.cross(&mjk);
                cr[3 + k] += jk.dot(&fi);
                for l in 0..=k {
                    c[3 + l][3 + k] += jac[l].dot(&mjk);
                }
            }
        }
        for fr in 0..frames.min(MAX_MASSES) {
            let d = self.link_inertias[fr];
            if d == Vec3::zeros() {
                continue;
            }
            let rf = f.rot[fr];
            let ib = rf * Mat3::from_diagonal(&d) * rf.transpose();
            let wf = w + f.omega[fr];
            let alpha0 = f.omega_dot[fr] + w.cross(&f.omega[fr]);
            let tq = ib * alpha0 + wf.cross(&(ib * wf));
            m_ww += ib;
            c_w += tq;
            for k in 0..f.moved_by[fr] {
                let iz = ib * f.axis[k];
                m_wk[k] += iz;
                cr[3 + k] += f.axis[k].dot(&tq);
                for l in 0..=k {
                    c[3 + l][3 + k] += f.axis[l].dot(&iz);
                }
            }
        }
        for k in 0..n {
            c[3 + k][3 + k] += self.drives[k].armature;
            x[3 + k] = m_ak[k];
            for i in 0..3 {
                c[i][3 + k] = m_wk[k][i];
            }
        }
        // X's rotation columns: -S(Σ m ρ).
        let ms = -skew(&s0);
        for i in 0..3 {
            x[i] = ms.column(i).into_owned();
            cr[i] = c_w[i];
            for k in 0..3 {
                c[i][k] = m_ww[(i, k)];
            }
        }
        // Mirror the upper triangle.
        for i in 0..r {
            for k in 0..i {
                c[i][k] = c[k][i];
            }
        }
        sys.total = total;
        sys.bias_a = c_a;
    }

    /// The joint rows of the bias `c` with the base at rest and the joints still
    /// (`V = Ω = 0`, `θ̇ = 0`) at attitude `q` and joint angles `theta` (rad): the gravity
    /// torques `ĝ` (N·m), the first `n` entries. The same numbers as those rows of
    /// [`FloatingSystem::bias`] after [`FloatingBase::assemble`] at that state, without
    /// the rest of the assembly (at rest the inertia terms vanish); `frames` is scratch.
    pub fn joint_gravity(
        &self,
        q: &UnitQuaternion<f64>,
        theta: &[f64; MAX_JOINTS],
        held: bool,
        frames: &mut ArmFrames,
    ) -> [f64; MAX_JOINTS] {
        let js = JointState {
            n: self.n,
            q: *theta,
            qd: [0.0; MAX_JOINTS],
            qdd: [0.0; MAX_JOINTS],
        };
        self.arm.frames_into(&js, frames);
        let rot = q.to_rotation_matrix().into_inner();
        let g_up: Vec3 = self.gravity * rot.row(2).transpose();
        let mut g = [0.0; MAX_JOINTS];
        for i in 0..frames.kin.masses {
            let mi = self.mass(i, frames.frames, held);
            if mi == 0.0 {
                continue;
            }
            let fi = mi * g_up;
            for (gk, jk) in g.iter_mut().zip(&frames.jac[i][..frames.moved_by[i]]) {
                *gk += jk.dot(&fi);
            }
        }
        g
    }

    /// Generalized forces `Q` (without gravity, which is in `c`): `f R e3 + F_ext` (N, W),
    /// `τ + τ_ext` (N·m, B) and each joint's internal torque (N·m).
    pub fn generalized_forces(&self, s: &FloatingState, u: &FloatingInput) -> [f64; MAX_DOF] {
        self.generalized_forces_at(&s.q.to_rotation_matrix().into_inner(), s, u)
    }

    /// [`FloatingBase::generalized_forces`] with the attitude's rotation `rot` (body to
    /// world) already at hand.
    fn generalized_forces_at(
        &self,
        rot: &Mat3,
        s: &FloatingState,
        u: &FloatingInput,
    ) -> [f64; MAX_DOF] {
        let mut q = [0.0; MAX_DOF];
        let fv = u.thrust * rot.column(2).into_owned() + u.force;
        let tw = u.torque + u.ext_torque;
        for r in 0..3 {
            q[r] = fv[r];
            q[3 + r] = tw[r];
        }
        for j in 0..self.n {
            q[6 + j] =
                self.drives[j].internal_torque(u.joint_torque[j], s.theta[j], s.theta_dot[j]);
        }
        q
    }

    /// The body-form right-hand sides `Q - c` of an assembled system: `Rᵀ Q_V - c_a`
    /// (N, B) and the `(Ω, θ̇)` rows.
    fn right_hand_side(
        &self,
        s: &FloatingState,
        u: &FloatingInput,
        sys: &FloatingSystem,
    ) -> (Vec3, [f64; MAX_REDUCED]) {
        let q = self.generalized_forces_at(&sys.rot, s, u);
        let beta_a = sys.rot.transpose() * Vec3::new(q[0], q[1], q[2]) - sys.bias_a;
        let mut beta_r = [0.0; MAX_REDUCED];
        for i in 0..3 + self.n {
            beta_r[i] = q[3 + i] - sys.bias_r[i];
        }
        (beta_a, beta_r)
    }

    /// Forward dynamics: `ν̇` at the state `s` for the input `u`, with the payload held or
    /// not; `sys` is scratch space (left holding `M`, `c` and the frames). NaN
    /// accelerations if `M` is not positive definite (a joint with neither armature nor
    /// anything to move).
    pub fn accelerations(
        &self,
        s: &FloatingState,
        u: &FloatingInput,
        held: bool,
        sys: &mut FloatingSystem,
    ) -> FloatingAccel {
        self.assemble(s, held, sys);
        let (beta_a, beta_r) = self.right_hand_side(s, u, sys);
        let (a, x) = sys.solve_body(3 + self.n, &beta_a, &beta_r);
        let mut theta_ddot = [0.0; MAX_JOINTS];
        theta_ddot[..self.n].copy_from_slice(&x[3..3 + self.n]);
        FloatingAccel {
            v_dot: sys.rot * a,
            omega_dot: Vec3::new(x[0], x[1], x[2]),
            n: self.n,
            theta_ddot,
        }
    }

    /// Inverse dynamics of the joints for a prescribed `θ̈` (rad/s²): the base
    /// accelerations from the base rows of `M ν̇ + c = Q` with `θ̈` given (SPEC §3b's
    /// system, with the link inertias), and the joint generalized forces that produce that
    /// motion (N·m, drive plus friction plus limit torques; `u.joint_torque` is not used).
    pub fn prescribed_joint_motion(
        &self,
        s: &FloatingState,
        u: &FloatingInput,
        held: bool,
        theta_ddot: &[f64; MAX_JOINTS],
        sys: &mut FloatingSystem,
    ) -> (FloatingAccel, [f64; MAX_JOINTS]) {
        self.assemble(s, held, sys);
        let n = self.n;
        let (mut beta_a, mut beta_r) = self.right_hand_side(s, u, sys);
        for k in 0..n {
            let t = theta_ddot[k];
            beta_a -= sys.coupling[3 + k] * t;
            for i in 0..3 {
                beta_r[i] -= sys.inertia[i][3 + k] * t;
            }
        }
        let (a, x) = sys.solve_body(3, &beta_a, &beta_r);
        let mut tau = [0.0; MAX_JOINTS];
        for (k, t) in tau.iter_mut().enumerate().take(n) {
            let row = &sys.inertia[3 + k];
            *t = sys.bias_r[3 + k]
                + sys.coupling[3 + k].dot(&a)
                + dot(&row[..3], &x[..3])
                + dot(&row[3..3 + n], &theta_ddot[..n]);
        }
        let mut td = [0.0; MAX_JOINTS];
        td[..n].copy_from_slice(&theta_ddot[..n]);
        let acc = FloatingAccel {
            v_dot: sys.rot * a,
            omega_dot: Vec3::new(x[0], x[1], x[2]),
            n,
            theta_ddot: td,
        };
        (acc, tau)
    }

    /// State derivative `[V, V̇, q̇, Ω̇, θ̇, θ̈]` (zero beyond `13 + 2n`), with
    /// `q̇ = ½ q ⊗ (0, Ω)` as the prescribed plant.
    pub fn derivative(
        &self,
        s: &FloatingState,
        u: &FloatingInput,
        held: bool,
        sys: &mut FloatingSystem,
    ) -> SVector<f64, MAX_STATE> {
        let a = self.accelerations(s, u, held, sys);
        let base = compose_derivative(&s.base(), &a.v_dot, &a.omega_dot, false);
        let mut d = SVector::<f64, MAX_STATE>::zeros();
        d.fixed_rows_mut::<13>(0).copy_from(&base);
        let n = self.n;
        for j in 0..n {
            d[13 + j] = s.theta_dot[j];
            d[13 + n + j] = a.theta_ddot[j];
        }
        d
    }

    /// One RK4 step from `t0` to `t1` (s) of the state `s` with the thrust, base torque
    /// and applied joint torques of `u` held and the external loads of `loads` evaluated
    /// at the stage times on the base state (the last stage exactly at `t1`); the
    /// quaternion is renormalised after the step. The payload is held over the whole step
    /// iff it is held at `t0` (callers split steps at `t_grasp`); `sys` is scratch space.
    pub fn step_to<L: Loads + ?Sized>(
        &self,
        t0: f64,
        t1: f64,
        s: &FloatingState,
        u: &FloatingInput,
        loads: &mut L,
        sys: &mut FloatingSystem,
    ) -> Result<FloatingState> {
        super::check_step(t0, t1)?;
        let mut rhs = FloatingRhs {
            model: self,
            sys,
            u: *u,
            loads,
            held: self.payload_held(t0),
        };
        let y = rk4_step_to(&mut rhs, t0, t1, &s.to_vector());
        Ok(FloatingState::from_vector(&y, self.n))
    }

    /// Kinetic energy `T`, J, summed body by body (independently of `M`): translation and
    /// rotation of the base, of every point mass, the rotation of every link inertia, and
    /// the armature's `½ I_a θ̇²`.
    pub fn kinetic_energy(&self, s: &FloatingState, held: bool) -> f64 {
        let f = self.arm.frames(&s.joints());
        let rot = s.q.to_rotation_matrix().into_inner();
        let v_b = rot.transpose() * s.v;
        let w = s.omega;
        let mut t = 0.5 * (self.body_mass * s.v.norm_squared() + w.dot(&(self.j_b * w)));
        for i in 0..f.kin.masses {
            let mi = self.mass(i, f.frames, held);
            let vi = v_b + w.cross(&f.kin.rho[i]) + f.kin.rho_dot[i];
            t += 0.5 * mi * vi.norm_squared();
            if i < f.frames - 1 {
                let wf = w + f.omega[i];
                let ib =
                    f.rot[i] * Mat3::from_diagonal(&self.link_inertias[i]) * f.rot[i].transpose();
                t += 0.5 * wf.dot(&(ib * wf));
            }
        }
        for j in 0..self.n {
            t += 0.5 * self.drives[j].armature * s.theta_dot[j] * s.theta_dot[j];
        }
        t
    }

    /// Gravitational potential energy `Σ m g z` of every mass, J (zero at `z = 0`).
    pub fn potential_energy(&self, s: &FloatingState, held: bool) -> f64 {
        let f = self.arm.frames(&s.joints());
        let rot = s.q.to_rotation_matrix().into_inner();
        let mut e = self.body_mass * s.x.z;
        for i in 0..f.kin.masses {
            let mi = self.mass(i, f.frames, held);
            e += mi * (s.x + rot * f.kin.rho[i]).z;
        }
        self.gravity * e
    }

    /// Linear momentum, angular momentum about the world origin and the CoG, body by body
    /// (see [`FloatingMomentum`]).
    pub fn momentum(&self, s: &FloatingState, held: bool) -> FloatingMomentum {
        let f = self.arm.frames(&s.joints());
        let rot = s.q.to_rotation_matrix().into_inner();
        let w = s.omega;
        let mut total = self.body_mass;
        let mut p = self.body_mass * s.v;
        let mut l = s.x.cross(&(self.body_mass * s.v)) + rot * (self.j_b * w);
        let mut mx = self.body_mass * s.x;
        for i in 0..f.kin.masses {
            let mi = self.mass(i, f.frames, held);
            let pos = s.x + rot * f.kin.rho[i];
            let vi = s.v + rot * (w.cross(&f.kin.rho[i]) + f.kin.rho_dot[i]);
            total += mi;
            mx += mi * pos;
            p += mi * vi;
            l += pos.cross(&(mi * vi));
            if i < f.frames - 1 {
                let wf = w + f.omega[i];
                let ib =
                    f.rot[i] * Mat3::from_diagonal(&self.link_inertias[i]) * f.rot[i].transpose();
                l += rot * (ib * wf);
            }
        }
        FloatingMomentum {
            linear: p,
            angular: l,
            cog: mx / total,
        }
    }
}

/// The actuated plant as a [`Dynamics`] system for one step (inputs held, payload phase
/// fixed); the loads are evaluated at each stage on its base state.
struct FloatingRhs<'a, L: Loads + ?Sized> {
    model: &'a FloatingBase,
    sys: &'a mut FloatingSystem,
    u: FloatingInput,
    loads: &'a mut L,
    held: bool,
}

impl<L: Loads + ?Sized> Dynamics<MAX_STATE> for FloatingRhs<'_, L> {
    fn rhs(&mut self, t: f64, y: &SVector<f64, MAX_STATE>) -> SVector<f64, MAX_STATE> {
        // Stage states are not renormalised (standard RK4, as the prescribed plant).
        let s = FloatingState::from_stage_vector(y, self.model.n);
        let (f_ext, tau_ext) = self.loads.loads(t, &s.base());
        self.u.force = f_ext;
        self.u.ext_torque = tau_ext;
        self.model.derivative(&s, &self.u, self.held, self.sys)
    }
}

#[cfg(test)]
mod tests;
