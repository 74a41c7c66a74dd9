"""The plant against an independent rigid-body library (SPEC §11c, first bullet).

The reference is Pinocchio (PyPI ``pin``, a test extra): its own articulated-body and
composite-rigid-body algorithms on a model built here from SPEC §2 and §11 alone — a
free-flyer root at O carrying the body (``m_b`` at O, ``J_b``), the mount, one revolute
joint about ``z_j`` per actuated modified-DH row (fixed rows fold into the placements),
the link point masses at the segment midpoints with their rotational inertias (link frame
axes, about the point mass), the payload at the last frame's origin and the joint
armature. Nothing of uamkit's model code is used; only the state convention is shared:
uamkit's ``ν = (V (W), Ω (B), θ̇)``, Pinocchio's free-flyer velocity is the body twist
``(Rᵀ V, Ω)`` (both parts in the local frame), so ``ν_pin = P ν`` with
``P = diag(Rᵀ, I, I)``, ``M = Pᵀ M_pin P`` and ``V̇ = R (v̇_pin + Ω × Rᵀ V)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import uamkit

_F = np.ndarray[Any, np.dtype[np.float64]]

#: SPEC §11c: forward dynamics agree to 1e-10 relative.
REL_TOL = 1e-10


@dataclass
class Case:
    """One random UAM: DH table, mount, masses, inertias, drives and gravity."""

    dh: list[dict[str, Any]]
    rpy: list[float]
    translation: list[float]
    link_masses: list[float]
    link_inertias: list[list[float]]
    payload: float
    body_mass: float
    body_inertia: list[float]
    gravity: float
    armature: list[float] = field(default_factory=list)

    @property
    def joints(self) -> int:
        return sum(1 for r in self.dh if r["joint"])


def _rot_x(a: float) -> _F:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> _F:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(a: float) -> _F:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat_matrix(q: _F) -> _F:
    """Body-to-world rotation of the unit quaternion ``[w, x, y, z]``."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _se3(rot: _F | None = None, p: Any = (0.0, 0.0, 0.0)) -> pin.SE3:
    return pin.SE3(np.eye(3) if rot is None else rot, np.asarray(p, dtype=float))


def pinocchio_model(case: Case) -> pin.Model:
    """The UAM of ``case`` as a Pinocchio model (SPEC §2, §11), see the module doc."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.0, 0.0, -case.gravity, 0.0, 0.0, 0.0]))
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(
        base, pin.Inertia(case.body_mass, np.zeros(3), np.diag(case.body_inertia)), _se3()
    )
    roll, pitch, yaw = case.rpy
    # Frame 0 in B (ZYX Euler angles), then each row's frame in its parent joint's frame.
    placement = _se3(_rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll), case.translation)
    parent = base
    frames: list[tuple[int, pin.SE3]] = []
    for j, row in enumerate(case.dh):
        # T = RotX(α) TransX(a) RotZ(θ) TransZ(d) = RotX(α) TransX(a) TransZ(d) RotZ(θ).
        pre = (
            placement * _se3(_rot_x(row["alpha"]), (row["a"], 0.0, 0.0)) * _se3(p=(0, 0, row["d"]))
        )
        if row["joint"]:
            parent = model.addJoint(
                parent, pin.JointModelRZ(), pre * _se3(_rot_z(row["theta"])), f"joint{j}"
            )
            placement = _se3()
        else:
            placement = pre * _se3(_rot_z(row["theta"]))
        frames.append((parent, placement))
    for i, mass in enumerate(case.link_masses):
        nxt = case.dh[i + 1]
        # o_{i+1} in frame i: a x̂ + d RotX(α) ẑ of the next row; the mass at the midpoint.
        end = np.array([nxt["a"], 0.0, 0.0]) + _rot_x(nxt["alpha"]) @ np.array([0.0, 0.0, nxt["d"]])
        inertia = np.diag(case.link_inertias[i]) if case.link_inertias else np.zeros((3, 3))
        joint, at = frames[i]
        model.appendBodyToJoint(joint, pin.Inertia(mass, 0.5 * end, inertia), at)
    if case.payload > 0.0:
        joint, at = frames[-1]
        model.appendBodyToJoint(joint, pin.Inertia(case.payload, np.zeros(3), np.zeros((3, 3))), at)
    if case.armature:
        model.armature = np.concatenate([np.zeros(6), case.armature])
    return model


def pinocchio_state(y: _F, n: int) -> tuple[_F, _F, _F]:
    """Pinocchio's ``(q, v)`` of uamkit's state ``[X, V, q(w,x,y,z), Ω, θ, θ̇]``, and ``R``."""
    x, v, quat, omega = y[0:3], y[3:6], y[6:10], y[10:13]
    rot = _quat_matrix(quat)
    w, qx, qy, qz = quat
    config = np.concatenate([x, [qx, qy, qz, w], y[13 : 13 + n]])
    velocity = np.concatenate([rot.T @ v, omega, y[13 + n : 13 + 2 * n]])
    return config, velocity, rot


def _symmetric(m: _F) -> _F:
    """Pinocchio's CRBA fills the upper triangle."""
    return np.triu(m) + np.triu(m, 1).T


def reference_mass_matrix(model: pin.Model, y: _F, n: int) -> _F:
    """``M`` for uamkit's ``ν = (V (W), Ω (B), θ̇)``: ``Pᵀ M_pin P``."""
    config, _, rot = pinocchio_state(y, n)
    m_pin = _symmetric(pin.crba(model, model.createData(), config))
    p = np.eye(6 + n)
    p[:3, :3] = rot.T
    return np.asarray(p.T @ m_pin @ p)


def reference_accelerations(model: pin.Model, y: _F, n: int, q_gen: _F) -> _F:
    """``ν̇ = (V̇ (W), Ω̇ (B), θ̈)`` by Pinocchio's ABA for uamkit's generalized forces
    ``q_gen = (F (W, at O), τ (B), joint torques)``."""
    config, velocity, rot = pinocchio_state(y, n)
    tau = np.concatenate([rot.T @ q_gen[:3], q_gen[3:]])
    a = pin.aba(model, model.createData(), config, velocity, tau)
    v_dot = rot @ (a[:3] + np.cross(velocity[3:6], velocity[:3]))
    return np.concatenate([v_dot, a[3:]])


def _principal_moments(rng: np.random.Generator, low: float, high: float) -> list[float]:
    """Three principal moments of inertia (kg·m²) obeying the triangle inequality."""
    a, b = rng.uniform(low, high, 2)
    return [float(a), float(b), float(rng.uniform(abs(a - b), a + b))]


def random_case(rng: np.random.Generator, joints: int | None = None) -> Case:
    """A random UAM: 1–8 rows (``joints`` of them actuated if given), any α, ``d ≠ 0``,
    rotated mount, link inertias obeying the triangle inequality, armature."""
    rows = int(rng.integers(max(2, joints or 1), 9))
    if joints is None:
        flags = rng.random(rows) < 0.75
        flags[int(rng.integers(rows))] = True
    else:
        flags = np.zeros(rows, dtype=bool)
        flags[rng.choice(rows, size=joints, replace=False)] = True
    dh = [
        {
            "alpha": float(rng.uniform(-math.pi, math.pi)),
            "a": float(rng.uniform(-0.12, 0.12)),
            "d": float(rng.choice([-1.0, 1.0]) * rng.uniform(0.01, 0.1)),
            "theta": float(rng.uniform(-math.pi, math.pi)),
            "joint": bool(f),
        }
        for f in flags
    ]
    inertias = [_principal_moments(rng, 1e-5, 4e-4) for _ in range(rows - 1)]
    n = int(flags.sum())
    return Case(
        dh=dh,
        rpy=[float(v) for v in rng.uniform(-math.pi, math.pi, 3)],
        translation=[float(v) for v in rng.uniform(-0.1, 0.1, 3)],
        link_masses=[float(v) for v in rng.uniform(0.02, 0.3, rows - 1)],
        link_inertias=inertias,
        payload=float(rng.choice([0.0, rng.uniform(0.05, 1.0)])),
        body_mass=float(rng.uniform(0.8, 3.0)),
        body_inertia=_principal_moments(rng, 0.01, 0.05),
        gravity=float(rng.uniform(8.0, 11.0)),
        armature=[float(v) for v in rng.uniform(1e-5, 1e-3, n)],
    )


#: The grasp time of the scenarios here, s (before it the payload is not held).
T_GRASP = 1.0


def scenario(case: Case, **arm: Any) -> uamkit.Scenario:
    """A scenario with ``case``'s vehicle (thrust at O), the payload held from
    :data:`T_GRASP` on."""
    d = uamkit.Scenario.builtin("paper-attitude-s1").to_dict()
    d["plant"].update(
        body_mass=case.body_mass,
        body_inertia=case.body_inertia,
        gravity=case.gravity,
        thrust_line="at-body-origin",
    )
    d["arm"].update(
        dh=case.dh,
        mount={"rpy": case.rpy, "translation": case.translation},
        link_masses=case.link_masses,
        **arm,
    )
    d["payload"] = {"mass": case.payload, "t_grasp": T_GRASP}
    return uamkit.Scenario.from_dict(d)


def random_base_state(rng: np.random.Generator) -> _F:
    quat = rng.normal(size=4)
    return np.concatenate(
        [
            rng.uniform(-5, 5, 3),
            rng.uniform(-3, 3, 3),
            quat / np.linalg.norm(quat),
            rng.uniform(-4, 4, 3),
        ]
    )


def _assert_close(got: _F, want: _F, what: str) -> None:
    scale = float(np.max(np.abs(want)))
    err = float(np.max(np.abs(got - want)))
    assert scale > 0.0, what
    assert err <= REL_TOL * scale, (
        f"{what}: max |uamkit - pinocchio| = {err:.3e} (scale {scale:.3e})"
    )


def paper_joints(t: float) -> tuple[_F, _F]:
    """SPEC §2 Eq. 48 at ``t`` (θ̈ = 0): angles and rates."""
    c = 0.01 * math.pi
    return np.array([c * t, c * (25 - t), c * (1.2 * t - 60)]), np.array([c, -c, 1.2 * c])


@pytest.mark.parametrize("seed", range(60))
def test_prescribed_base_rows_equal_the_reference_under_the_prescribed_motion(seed: int) -> None:
    """SPEC §3b (the prescribed arm, thrust at O) is the reference's base rows with ``θ``,
    ``θ̇``, ``θ̈`` set to Eq. 48's: ``M_bb a_b = Q_b - rnea(q, v, [0, θ̈])_b``. Random DH
    tables with three joints and fixed rows, rotated mounts, random states and inputs."""
    rng = np.random.default_rng(1000 + seed)
    case = random_case(rng, joints=3)
    case.link_inertias, case.armature = [], []  # SPEC §3b: point masses only
    plant = uamkit.Plant(scenario(case))
    held, before = pinocchio_model(case), pinocchio_model(replace(case, payload=0.0))
    for k in range(5):
        t = 0.5 * T_GRASP if k == 0 else float(rng.uniform(T_GRASP, 50.0))
        model = held if t >= T_GRASP else before
        base = random_base_state(rng)
        plant.reset(base, t)
        u = rng.uniform(-5, 5, 4)
        u[0] = rng.uniform(0.0, 40.0)
        f_ext, tau_ext = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)
        got = plant.derivative(u, f_ext=f_ext, tau_ext=tau_ext)
        theta, theta_dot = paper_joints(t)
        y = np.concatenate([base, theta, theta_dot])
        config, velocity, rot = pinocchio_state(y, 3)
        data = model.createData()
        m_bb = _symmetric(pin.crba(model, data, config))[:6, :6]
        bias = pin.rnea(model, data, config, velocity, np.zeros(9))[:6]
        force = u[0] * rot[:, 2] + f_ext
        q_b = np.concatenate([rot.T @ force, u[1:] + tau_ext])
        a = np.linalg.solve(m_bb, q_b - bias)
        v_dot = rot @ (a[:3] + np.cross(velocity[3:6], velocity[:3]))
        _assert_close(np.concatenate([got[3:6], got[10:13]]), np.concatenate([v_dot, a[3:]]), "§3b")


#: SPEC §11: the smoothing rate of the Coulomb friction, rad/s.
COULOMB_RATE = 0.01


def actuated_scenario(
    case: Case, rng: np.random.Generator
) -> tuple[uamkit.Scenario, dict[str, _F]]:
    """``case`` with ``arm.actuation = "torque"``, its link inertias and random drives
    (torque limit, armature, viscous and Coulomb friction); returns the drives too."""
    n = case.joints
    drive = {
        "torque_max": rng.uniform(0.5, 3.0, n),
        "armature": np.asarray(case.armature),
        "viscous": rng.uniform(0.0, 0.05, n),
        "coulomb": rng.uniform(0.0, 0.05, n),
    }
    sc = scenario(
        case,
        actuation="torque",
        link_inertias=case.link_inertias,
        drive={k: [float(x) for x in v] for k, v in drive.items()},
        joints={"type": "fixed", "angles": [0.0] * n},
    )
    return sc, drive


def random_joint_state(rng: np.random.Generator, n: int) -> tuple[_F, _F]:
    return rng.uniform(-math.pi, math.pi, n), rng.uniform(-3.0, 3.0, n)


def joint_forces(drive: dict[str, _F], tau_cmd: _F, theta_dot: _F) -> _F:
    """SPEC §11: ``clamp(τ_cmd, ±τ_max) - b θ̇ - τ_c tanh(θ̇ / ω_c)`` per joint."""
    applied = np.clip(tau_cmd, -drive["torque_max"], drive["torque_max"])
    return (
        applied
        - drive["viscous"] * theta_dot
        - drive["coulomb"] * np.tanh(theta_dot / COULOMB_RATE)
    )


@pytest.mark.parametrize("seed", range(100))
def test_forward_dynamics_equal_the_reference(seed: int) -> None:
    """SPEC §11c: ``uamkit.Plant.derivative`` of the actuated plant equals Pinocchio's ABA
    to 1e-10 relative (100 random UAMs × 3 states and inputs = 300: 1–8 DH rows, any α,
    ``d ≠ 0``, fixed rows, rotated mounts, link inertias, armature, friction, torque
    limits, payload held, not yet held or none), and the kinematic rows are
    ``(V, q̇, θ̇)``."""
    rng = np.random.default_rng(seed)
    case = random_case(rng)
    n = case.joints
    sc, drive = actuated_scenario(case, rng)
    plant = uamkit.Plant(sc)
    held = pinocchio_model(case)
    before = pinocchio_model(replace(case, payload=0.0))
    for _ in range(3):
        theta, theta_dot = random_joint_state(rng, n)
        y = np.concatenate([random_base_state(rng), theta, theta_dot])
        t = float(rng.choice([0.5 * T_GRASP, T_GRASP, 2.0 * T_GRASP]))
        model = held if t >= T_GRASP else before
        plant.reset(y, t)
        u = np.concatenate([[rng.uniform(0.0, 40.0)], rng.uniform(-2, 2, 3)])
        f_ext, tau_ext = rng.uniform(-3, 3, 3), rng.uniform(-1, 1, 3)
        tau = rng.uniform(-4.0, 4.0, n)  # beyond τ_max for some joints
        got = plant.derivative(u, tau_joint=tau, f_ext=f_ext, tau_ext=tau_ext)
        assert got.shape == (13 + 2 * n,)
        rot = _quat_matrix(y[6:10])
        q_gen = np.concatenate(
            [u[0] * rot[:, 2] + f_ext, u[1:] + tau_ext, joint_forces(drive, tau, theta_dot)]
        )
        want = reference_accelerations(model, y, n, q_gen)
        _assert_close(np.concatenate([got[3:6], got[10:13], got[13 + n :]]), want, "ν̇")
        w, x, yq, z = y[6:10]
        p, q, r = y[10:13]
        q_dot = 0.5 * np.array(
            [
                -x * p - yq * q - z * r,
                w * p + yq * r - z * q,
                w * q + z * p - x * r,
                w * r + x * q - yq * p,
            ]
        )
        np.testing.assert_array_equal(got[0:3], y[3:6])
        np.testing.assert_allclose(got[6:10], q_dot, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(got[13 : 13 + n], theta_dot)


@pytest.mark.parametrize("seed", range(30))
def test_mass_matrix_equals_the_reference(seed: int) -> None:
    """``uamkit.Plant.mass_matrix()`` is Pinocchio's CRBA mass matrix in uamkit's
    velocities, ``Pᵀ M_pin P`` (armature on the joint diagonal), to 1e-12 relative."""
    rng = np.random.default_rng(500 + seed)
    case = random_case(rng)
    n = case.joints
    sc, _ = actuated_scenario(case, rng)
    plant = uamkit.Plant(sc)
    model = pinocchio_model(case)
    theta, theta_dot = random_joint_state(rng, n)
    y = np.concatenate([random_base_state(rng), theta, theta_dot])
    plant.reset(y, 2.0 * T_GRASP)
    got = plant.mass_matrix()
    want = reference_mass_matrix(model, y, n)
    assert got.shape == (6 + n, 6 + n)
    assert float(np.max(np.abs(got - want))) <= 1e-12 * float(np.max(np.abs(want)))
    np.testing.assert_array_equal(got, got.T)
