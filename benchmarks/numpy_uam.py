"""An independent NumPy implementation of the uamkit paper model (SPEC §2, §3a, §5a, §6).

Written as a competent NumPy user would write it, with no help from uamkit: arrays
preallocated where the loop reuses them, the arm's point masses handled as ``(n, 3)``
arrays (vectorised over the masses), small 3-vector helpers instead of ``np.cross``
(which costs ~20 µs per call on 3-vectors), and a per-time cache of everything that
depends on time only (the arm is prescribed, so kinematics, CoG offset, system inertia
and its derivative, and the relative angular momentum are functions of ``t``; an RK4
step needs them at three distinct times, one of which the next step reuses).

Scope (what the benchmark compares against ``uamkit.simulate("paper-attitude-s1")``):

- arm: paper Table 1 (Craig modified DH), mount ``RotX(π)`` at ``(0, 0, -0.05)`` m in B,
  point masses ``0.05, 0.08, 0.09`` kg at the segment midpoints, payload ``1.0`` kg at
  ``o4`` from ``t = 0``, joints per Eq. 48 (SPEC §2);
- plant: ``ThrustLine::ThroughCog`` (SPEC §3a), 13 states ``[X, V, q, Ω]``, fixed-step
  RK4 with the input held, stage quaternions not renormalised, renormalised after each
  step (SPEC §3);
- disturbances of paper-attitude-s1: ``F_ext = (0.5, 0.3, -0.2)`` N (W) and
  ``τ_ext = (0.25, 0.25, 0.10)`` N·m (B), constant (SPEC §4);
- controller: Proposed (SPEC §5a) with the paper gains, nominal ``m = M = 2.9`` kg and
  ``J = J_b``;
- loop: SPEC §6 — outer update at 100 Hz (with the dirty derivative of ``Φ_r``), then
  ten times (inner update, one 1 ms RK4 step); one log row per outer step.

Conventions (SPEC §1): SI units; world frame W is ENU (z up), gravity ``-g e3``; body
frame B is x forward, y left, z up with origin O at the rotor-plane centre; quaternions
``[w, x, y, z]`` map B to W; Euler angles are ZYX ``[φ, θ, ψ]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

G = 9.81
"""Gravity, m/s² (SPEC §1)."""

E3 = np.array([0.0, 0.0, 1.0])

# --- parameters (SPEC §2) ------------------------------------------------------------

BODY_MASS = 1.68
"""Body mass ``m_b``, kg."""
J_BODY = np.array([0.0211, 0.0219, 0.0366])
"""Diagonal of the body inertia ``J_b`` about O, kg·m² (B)."""
LINK_MASSES = np.array([0.05, 0.08, 0.09])
"""Point masses at the midpoints of the segments o1–o2, o2–o3, o3–o4, kg."""
PAYLOAD_MASS = 1.0
"""Payload point mass at o4, kg (held from ``t_grasp = 0``)."""
DH_TABLE: tuple[tuple[float, float, float, bool], ...] = (
    # (alpha_{j-1} rad, a_{j-1} m, d_j m, actuated)
    (0.0, 0.03, 0.0, True),
    (-math.pi / 2.0, 0.06, 0.0, True),
    (0.0, 0.08, 0.0, True),
    (0.0, 0.03, 0.0, False),
)
"""Paper Table 1, modified DH: ``T = RotX(α_{j-1}) TransX(a_{j-1}) RotZ(θ_j) TransZ(d_j)``."""
MOUNT_TRANSLATION = np.array([0.0, 0.0, -0.05])
"""Origin of the arm's base frame 0 in B, m."""

F_EXT = np.array([0.5, 0.3, -0.2])
"""External force on O, N (W), paper-attitude-s1."""
TAU_EXT = np.array([0.25, 0.25, 0.10])
"""External pure moment, N·m (B), paper-attitude-s1."""


def rot_x(a: float) -> FloatArray:
    """Rotation matrix about x by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_z(a: float) -> FloatArray:
    """Rotation matrix about z by ``a`` rad."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


MOUNT_ROTATION = rot_x(math.pi)
"""Rotation of frame 0 in B (z0 points down, the arm hangs below the body)."""
DH_ROT_X = tuple(rot_x(row[0]) for row in DH_TABLE)
DH_OFFSET = tuple(
    np.array([row[1], 0.0, 0.0]) + rx @ np.array([0.0, 0.0, row[2]])
    for row, rx in zip(DH_TABLE, DH_ROT_X, strict=True)
)


def cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of two 3-vectors (``np.cross`` is ~15× slower at this size)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def cross_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise cross product of two ``(n, 3)`` arrays."""
    return a[:, (1, 2, 0)] * b[:, (2, 0, 1)] - a[:, (2, 0, 1)] * b[:, (1, 2, 0)]


def quat_to_rot(q: FloatArray) -> FloatArray:
    """Rotation matrix (B to W) of a quaternion ``[w, x, y, z]``.

    Uses the homogeneous form (``w² + x² - y² - z²`` on the diagonal), which is what the
    Rust core (nalgebra) evaluates, also at RK4 stage states that are not exactly unit.
    """
    w, x, y, z = q
    ww, xx, yy, zz = w * w, x * x, y * y, z * z
    xy, wz, wy, xz, yz, wx = 2 * x * y, 2 * w * z, 2 * w * y, 2 * x * z, 2 * y * z, 2 * w * x
    return np.array(
        [
            [ww + xx - yy - zz, xy - wz, wy + xz],
            [wz + xy, ww - xx + yy - zz, yz - wx],
            [xz - wy, wx + yz, ww - xx - yy + zz],
        ]
    )


def euler_from_quat(q: FloatArray) -> FloatArray:
    """ZYX Euler angles ``[φ, θ, ψ]`` (rad) of a unit quaternion ``[w, x, y, z]`` (SPEC §1)."""
    w, x, y, z = q
    return np.array(
        [
            math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
            math.asin(min(1.0, max(-1.0, 2.0 * (w * y - z * x)))),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
        ]
    )


def paper_reference(t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``X_d, Ẋ_d, Ẍ_d`` at ``t`` s (m, m/s, m/s²; W) of the paper reference (SPEC §6)."""
    s2, c2 = math.sin(0.2 * t), math.cos(0.2 * t)
    s1, c1 = math.sin(0.1 * t), math.cos(0.1 * t)
    return (
        np.array([2.0 * s2, 2.0 * (1.0 - c2), 1.5 - c1]),
        np.array([0.4 * c2, 0.4 * s2, 0.1 * s1]),
        np.array([-0.08 * s2, 0.08 * c2, 0.01 * c1]),
    )


# --- arm and mass properties (SPEC §2, §3a) -------------------------------------------


@dataclass(frozen=True)
class ArmBlock:
    """Everything the ThroughCog plant needs that depends on time only (B axes).

    ``mass`` total mass ``M`` (kg); ``r, r_dot, r_ddot`` CoG offset from O and its
    derivatives relative to B (m, m/s, m/s²); ``jc_inv`` inverse of the system inertia
    about the CoG (1/(kg·m²)); ``jc_dot`` its derivative (kg·m²/s); ``h, h_dot`` the
    angular momentum of the masses' motion relative to B about the CoG and its derivative
    (kg·m²/s, N·m); ``jc`` the system inertia (kg·m²).
    """

    mass: float
    r: FloatArray
    r_dot: FloatArray
    r_ddot: FloatArray
    jc: FloatArray
    jc_inv: FloatArray
    jc_dot: FloatArray
    h: FloatArray
    h_dot: FloatArray


def arm_kinematics(t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Positions, velocities, accelerations ``(4, 3)`` of the point masses at ``t`` s.

    Rows: midpoints of o1–o2, o2–o3, o3–o4, then the payload at o4 (m, m/s, m/s²;
    relative to B, in B axes). Forward recursion of SPEC §2 with Eq. 48 joints.
    """
    k = 0.01 * math.pi
    q = (k * t, k * (25.0 - t), k * (1.2 * t - 60.0))
    qd = (k, -k, 1.2 * k)  # Eq. 48 rates (rad/s); accelerations are zero
    n = len(DH_TABLE)
    origins = np.empty((n, 3))
    vel = np.empty((n, 3))
    acc = np.empty((n, 3))
    rot = MOUNT_ROTATION
    o = MOUNT_TRANSLATION
    v = np.zeros(3)
    a = np.zeros(3)
    w = np.zeros(3)
    wd = np.zeros(3)
    ji = 0
    for j, (_alpha, _a, _d, joint) in enumerate(DH_TABLE):
        r_local = rot @ DH_OFFSET[j]
        o = o + r_local
        w_x_r = cross(w, r_local)
        v = v + w_x_r
        a = a + cross(wd, r_local) + cross(w, w_x_r)
        if joint:
            theta, thd, thdd = q[ji], qd[ji], 0.0
            ji += 1
        else:
            theta, thd, thdd = 0.0, 0.0, 0.0
        rot = rot @ DH_ROT_X[j] @ rot_z(theta)
        z = rot[:, 2]
        wd = wd + thdd * z + cross(w, thd * z)
        w = w + thd * z
        origins[j] = o
        vel[j] = v
        acc[j] = a
    rho = np.empty((n, 3))
    rho_d = np.empty((n, 3))
    rho_dd = np.empty((n, 3))
    rho[:-1] = 0.5 * (origins[:-1] + origins[1:])
    rho_d[:-1] = 0.5 * (vel[:-1] + vel[1:])
    rho_dd[:-1] = 0.5 * (acc[:-1] + acc[1:])
    rho[-1], rho_d[-1], rho_dd[-1] = origins[-1], vel[-1], acc[-1]
    return rho, rho_d, rho_dd


POINT_MASSES = np.append(LINK_MASSES, PAYLOAD_MASS)
"""Arm point masses incl. the payload at o4, kg."""
ALL_MASSES = np.append(BODY_MASS, POINT_MASSES)
"""Body (at O) first, then the point masses, kg."""
TOTAL_MASS = float(ALL_MASSES.sum())
"""``M`` = 2.9 kg."""


def arm_block(t: float) -> ArmBlock:
    """Mass properties about the CoG at ``t`` s, vectorised over the masses (SPEC §3a)."""
    rho, rho_d, rho_dd = arm_kinematics(t)
    m = POINT_MASSES
    big_m = TOTAL_MASS
    r = m @ rho / big_m
    rd = m @ rho_d / big_m
    rdd = m @ rho_dd / big_m
    # Positions of every mass (body at O first) relative to the CoG, and derivatives.
    d = np.vstack((-r, rho - r))
    dd = np.vstack((-rd, rho_d - rd))
    ddd = np.vstack((-rdd, rho_dd - rdd))
    mk = ALL_MASSES
    eye = np.eye(3)
    md = mk[:, None] * d
    jc = np.diag(J_BODY) + float(np.sum(md * d)) * eye - md.T @ d
    mdd = mk[:, None] * dd
    jc_dot = 2.0 * float(np.sum(md * dd)) * eye - mdd.T @ d - md.T @ dd
    h = (mk[:, None] * cross_rows(d, dd)).sum(axis=0)
    h_dot = (mk[:, None] * cross_rows(d, ddd)).sum(axis=0)
    return ArmBlock(big_m, r, rd, rdd, jc, np.linalg.inv(jc), jc_dot, h, h_dot)


class ThroughCogPlant:
    """The ThroughCog plant (SPEC §3a) with a two-entry per-time cache of :class:`ArmBlock`.

    State ``y`` (13): ``X`` (m, W), ``V`` (m/s, W), ``q = [w, x, y, z]``, ``Ω`` (rad/s, B).
    """

    def __init__(self) -> None:
        self._cache_t = [math.nan, math.nan]
        self._cache_b: list[ArmBlock | None] = [None, None]
        self._next = 0
        self._dy = np.empty(13)

    def block(self, t: float) -> ArmBlock:
        """The arm block at ``t`` s, cached for the last two time points."""
        for i in (0, 1):
            if self._cache_t[i] == t:
                b = self._cache_b[i]
                assert b is not None
                return b
        b = arm_block(t)
        self._cache_t[self._next] = t
        self._cache_b[self._next] = b
        self._next ^= 1
        return b

    def derivative(self, t: float, y: FloatArray, thrust: float, torque: FloatArray) -> FloatArray:
        """``ẏ`` at ``t`` s for thrust ``f`` (N, +z_B) and torque ``τ`` (N·m, B) held."""
        b = self.block(t)
        q = y[6:10]
        w = y[10:13]
        rot = quat_to_rot(q)
        rhs = torque + TAU_EXT - b.jc_dot @ w - b.h_dot - cross(w, b.jc @ w + b.h)
        wd = b.jc_inv @ rhs
        rel = cross(wd, b.r) + cross(w, cross(w, b.r)) + 2.0 * cross(w, b.r_dot) + b.r_ddot
        xdd = (thrust / b.mass) * rot[:, 2] + F_EXT / b.mass - rot @ rel
        xdd[2] -= G
        dy = np.empty(13)
        dy[0:3] = y[3:6]
        dy[3:6] = xdd
        # q̇ = ½ q ⊗ (0, Ω)
        qw, qv = q[0], q[1:4]
        dy[6] = -0.5 * float(qv @ w)
        dy[7:10] = 0.5 * (qw * w + cross(qv, w))
        dy[10:13] = wd
        return dy

    def step(
        self, t: float, y: FloatArray, thrust: float, torque: FloatArray, h: float
    ) -> FloatArray:
        """One classical RK4 step of ``h`` s; the quaternion is renormalised after it."""
        k1 = self.derivative(t, y, thrust, torque)
        k2 = self.derivative(t + 0.5 * h, y + (0.5 * h) * k1, thrust, torque)
        k3 = self.derivative(t + 0.5 * h, y + (0.5 * h) * k2, thrust, torque)
        k4 = self.derivative(t + h, y + h * k3, thrust, torque)
        out = y + (k1 + 2.0 * k2 + 2.0 * k3 + k4) * (h / 6.0)
        out[6:10] /= math.sqrt(float(out[6:10] @ out[6:10]))
        return out


# --- the proposed controller (SPEC §5a) ----------------------------------------------


class ProposedController:
    """The paper's proposed controller (SPEC §5a), paper gains.

    ``outer`` at 100 Hz returns thrust (N) and ``Φ_r`` (rad, ZYX) and updates the dirty
    derivative ``Φ̇_r`` (rad/s); ``inner`` at 1 kHz returns body torques (N·m, B).
    """

    LAMBDA = 3.0
    BETA = 1.5
    RHO1 = 0.6
    EPS = 0.1
    K_ANGLE = 6.0
    K_RATE = 6.0
    XI = 0.02
    NU = 0.01
    RHO_L = 0.001
    RHO_A = 0.4
    ALPHA = 0.01
    TAU_D = 0.05

    def __init__(self, mass: float = TOTAL_MASS, inertia: FloatArray = J_BODY) -> None:
        self.m = mass
        self.j = np.asarray(inertia, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        """Back to the initial internal state."""
        self.att_ref = np.zeros(3)
        self.att_rate = np.zeros(3)
        self._z: FloatArray | None = None
        self._omega_r: FloatArray | None = None
        self.delta_hat = np.zeros(3)
        self.f_hat = np.zeros(3)

    def outer(
        self,
        x: FloatArray,
        v: FloatArray,
        ref: tuple[FloatArray, FloatArray, FloatArray],
        yaw: float = 0.0,
        dt: float = 0.01,
    ) -> tuple[float, FloatArray]:
        """Position update: ``(f N, Φ_r rad)`` from ``X`` (m, W), ``V`` (m/s, W)."""
        pos, vel, acc = ref
        delta = x - pos
        delta_dot = v - vel
        s = delta_dot + self.LAMBDA * delta
        sat = np.clip(s * (self.RHO1 / self.EPS), -1.0, 1.0)
        a = acc - self.LAMBDA * delta_dot - self.BETA * sat - (self.RHO1**2 / self.EPS) * s
        a[2] += G
        norm = math.sqrt(float(a @ a))
        thrust = self.m * norm
        sp, cp = math.sin(yaw), math.cos(yaw)
        t0 = (cp * a[0] + sp * a[1]) / norm
        t1 = (sp * a[0] - cp * a[1]) / norm
        t2 = a[2] / norm
        att = np.array([math.asin(min(1.0, max(-1.0, t1))), math.atan2(t0, t2), yaw])
        # Dirty derivative of Φ_r: output from the current z, then advance z.
        z = att if self._z is None else self._z
        self.att_rate = (att - z) / self.TAU_D
        self._z = z + (1.0 - math.exp(-dt / self.TAU_D)) * (att - z)
        self.att_ref = att
        return thrust, att

    def inner(self, euler: FloatArray, omega: FloatArray, dt: float = 0.001) -> FloatArray:
        """Attitude update: torques (N·m, B) from ``Φ`` (rad) and ``Ω`` (rad/s, B)."""
        e = euler - self.att_ref
        omega_rf = -self.K_ANGLE * e - self.RHO_L * np.sign(e) + self.att_rate
        omega_r = omega_rf if self._omega_r is None else self._omega_r
        omega_r_dot = (omega_rf - omega_r) / self.ALPHA
        chi = omega - omega_r
        f_hat = self.RHO_A**2 * chi / (self.RHO_A * np.abs(chi) + self.NU)
        j = self.j
        p, q, r = omega
        gyro = np.array([(j[2] - j[1]) * q * r, (j[0] - j[2]) * p * r, (j[1] - j[0]) * p * q])
        tau: FloatArray = (
            -self.K_RATE * chi - e + gyro + self.m * self.delta_hat + j * omega_r_dot - f_hat
        )
        self._omega_r = omega_rf + (omega_r - omega_rf) * math.exp(-dt / self.ALPHA)
        self.delta_hat = self.delta_hat - dt * self.XI * self.m * chi
        self.f_hat = f_hat
        return tau


# --- the multi-rate loop (SPEC §6) ---------------------------------------------------


@dataclass
class Log:
    """One row per outer step: ``t`` (s), ``x`` (m, W), ``v`` (m/s, W), ``euler`` (rad),
    ``euler_ref`` (rad), ``thrust`` (N; applied over the next inner step; the last row
    repeats the last applied thrust, as uamkit logs it)."""

    t: FloatArray
    x: FloatArray
    v: FloatArray
    euler: FloatArray
    euler_ref: FloatArray
    thrust: FloatArray


def simulate(duration: float, outer_dt: float = 0.01, inner_dt: float = 0.001) -> Log:
    """Runs paper-attitude-s1 for ``duration`` s and returns the 100 Hz log.

    Loop order (SPEC §6), for ``k = 0 … N``: read the state; outer update with
    ``X_d(t_k)`` (and the dirty derivative); log row ``k``; unless ``k = N``, ten times:
    inner update with the current state, one RK4 step of ``inner_dt`` with ``(f, τ)`` held.
    """
    n_inner = round(outer_dt / inner_dt)
    n_outer = round(duration / outer_dt)
    plant = ThroughCogPlant()
    ctrl = ProposedController()
    rows = n_outer + 1
    log = Log(
        t=np.empty(rows),
        x=np.empty((rows, 3)),
        v=np.empty((rows, 3)),
        euler=np.empty((rows, 3)),
        euler_ref=np.empty((rows, 3)),
        thrust=np.empty(rows),
    )
    y = np.zeros(13)
    y[6] = 1.0  # level, at rest at the origin
    last_thrust = 0.0
    for k in range(n_outer + 1):
        t_k = k * outer_dt
        thrust, att = ctrl.outer(y[0:3], y[3:6], paper_reference(t_k), 0.0, outer_dt)
        log.t[k] = t_k
        log.x[k] = y[0:3]
        log.v[k] = y[3:6]
        log.euler_ref[k] = att
        if k == n_outer:
            log.euler[k] = euler_from_quat(y[6:10])
            log.thrust[k] = last_thrust
            break
        log.thrust[k] = thrust
        last_thrust = thrust
        for j in range(n_inner):
            n = k * n_inner + j
            t_a = t_k if j == 0 else n * inner_dt
            t_b = (n + 1) * inner_dt
            euler = euler_from_quat(y[6:10])
            if j == 0:
                log.euler[k] = euler
            tau = ctrl.inner(euler, y[10:13], inner_dt)
            y = plant.step(t_a, y, thrust, tau, t_b - t_a)
    return log
