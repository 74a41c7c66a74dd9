//! The performance floor of issue 14: a bare 12-state quadrotor (no arm, no payload, no
//! disturbance) with a PD controller, integrated by classical RK4 — std only, nothing of
//! uamkit. Used by `benchmarks/floor/main.rs` (built with `rustc` by `benchmarks/run.py`)
//! and by the criterion bench `rust/uamkit-core/benches/floor.rs`.
//!
//! Frames and units: world ENU (z up, gravity `-g e3`), body x forward, z up; state
//! `[x, v, Φ, ω]` = position (m, W), velocity (m/s, W), ZYX Euler angles `Φ = [φ, θ, ψ]`
//! (rad) and body rates (rad/s, B). Input: total thrust `f` (N, along `+z_B`) and body
//! torques `τ` (N·m, B), held over a step.

/// Mass, kg (the paper's body mass).
pub const MASS: f64 = 1.68;
/// Diagonal body inertia, kg·m².
pub const INERTIA: [f64; 3] = [0.0211, 0.0219, 0.0366];
/// Gravity, m/s².
pub const G: f64 = 9.81;
/// Step, s (issue 14: 5 000 steps at 0.01 s).
pub const DT: f64 = 0.01;
/// Steps per run.
pub const STEPS: usize = 5_000;

/// The 12 states `[x(3), v(3), Φ(3), ω(3)]`.
pub type State = [f64; 12];

/// Thrust (N) and body torques (N·m).
#[derive(Debug, Clone, Copy)]
pub struct Input {
    /// Total thrust along `+z_B`, N.
    pub thrust: f64,
    /// Body torques, N·m (B).
    pub torque: [f64; 3],
}

/// `ẏ = f(y, u)`: Newton–Euler with the ZYX kinematics `Φ̇ = W(φ, θ) ω`.
#[inline]
pub fn rhs(y: &State, u: &Input) -> State {
    let (sf, cf) = y[6].sin_cos();
    let (st, ct) = y[7].sin_cos();
    let (sp, cp) = y[8].sin_cos();
    // Third column of R = Rz(ψ) Ry(θ) Rx(φ): the thrust direction in W.
    let bz = [cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf];
    let a = u.thrust / MASS;
    let (p, q, r) = (y[9], y[10], y[11]);
    let [jx, jy, jz] = INERTIA;
    let tt = st / ct;
    [
        y[3],
        y[4],
        y[5],
        a * bz[0],
        a * bz[1],
        a * bz[2] - G,
        p + sf * tt * q + cf * tt * r,
        cf * q - sf * r,
        (sf * q + cf * r) / ct,
        (u.torque[0] - (jz - jy) * q * r) / jx,
        (u.torque[1] - (jx - jz) * p * r) / jy,
        (u.torque[2] - (jy - jx) * p * q) / jz,
    ]
}

#[inline]
fn axpy(y: &State, k: &State, h: f64) -> State {
    let mut o = *y;
    for i in 0..12 {
        o[i] += h * k[i];
    }
    o
}

/// One classical RK4 step of `h` s with `u` held.
#[inline]
pub fn rk4(y: &State, u: &Input, h: f64) -> State {
    let k1 = rhs(y, u);
    let k2 = rhs(&axpy(y, &k1, 0.5 * h), u);
    let k3 = rhs(&axpy(y, &k2, 0.5 * h), u);
    let k4 = rhs(&axpy(y, &k3, h), u);
    let mut o = *y;
    for i in 0..12 {
        o[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    o
}

/// PD control towards the position `target` (m, W) with zero yaw: a PD position loop
/// gives the desired acceleration, hence thrust and small-angle roll/pitch references;
/// a PD attitude loop gives the torques.
#[inline]
pub fn pd(y: &State, target: &[f64; 3]) -> Input {
    const KP: f64 = 4.0;
    const KD: f64 = 4.0;
    const KA: f64 = 100.0;
    const KW: f64 = 20.0;
    let ax = KP * (target[0] - y[0]) - KD * y[3];
    let ay = KP * (target[1] - y[1]) - KD * y[4];
    let az = KP * (target[2] - y[2]) - KD * y[5];
    let (sp, cp) = y[8].sin_cos();
    // Desired roll/pitch for the horizontal acceleration (yaw-rotated, small angles).
    let theta_d = (ax * cp + ay * sp) / G;
    let phi_d = (ax * sp - ay * cp) / G;
    let thrust = MASS * (G + az) / (y[6].cos() * y[7].cos());
    let e = [phi_d - y[6], theta_d - y[7], -y[8]];
    Input {
        thrust,
        torque: [
            INERTIA[0] * (KA * e[0] - KW * y[9]),
            INERTIA[1] * (KA * e[1] - KW * y[10]),
            INERTIA[2] * (KA * e[2] - KW * y[11]),
        ],
    }
}

/// The initial state: at the origin, tilted and spinning a little.
pub fn initial() -> State {
    let mut y = [0.0; 12];
    y[6] = 0.1;
    y[7] = -0.05;
    y[8] = 0.2;
    y[9] = 0.3;
    y
}

/// The target position of a run, m (W).
pub const TARGET: [f64; 3] = [1.0, -0.5, 2.0];

/// One run: `STEPS` steps of PD update + RK4 step from [`initial`]; the final state.
pub fn run() -> State {
    let mut y = initial();
    for _ in 0..STEPS {
        let u = pd(&y, &TARGET);
        y = rk4(&y, &u, DT);
    }
    y
}
