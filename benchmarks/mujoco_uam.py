"""The torque-actuated UAM (SPEC §11) as a MuJoCo model, for the benchmark's baseline.

Built from a scenario's data alone (``Scenario.to_dict()``): a free joint at O carrying the
body (``m_b`` at O, ``J_b``), the arm's mount, one hinge about ``z_j`` per actuated
modified-DH row (``T = RotX(α) TransX(a) TransZ(d) RotZ(θ)``; fixed rows are bodies
without a joint, welded to their parent), the link point masses at the segment midpoints
with their rotational inertias (link frame axes), the payload at the last frame's origin,
the joint armature and viscous friction (``[arm.drive]``, defaults from the scenario
schema). Inputs: four site actuators at O (thrust along ``z_B``, the three body torques,
all in the body frame) and one motor per joint. Not modelled here: the torque limit (the
motors are unlimited; the benchmark's torques stay below it) and the smoothed Coulomb
friction (MuJoCo's ``frictionloss`` is a constraint; the agreement check adds uamkit's
``τ_c tanh(θ̇ / ω_c)`` to the motor input instead).

MuJoCo needs a positive mass and rotational inertia on every body that moves: a point
mass gets the rotational inertia :data:`TINY_INERTIA` (kg·m², about ``1e-4`` of the
smallest link's inertia about its joint), a difference the agreement check in
``benchmarks/run.py`` reports. Contacts and constraints are disabled (the model has no
geometry). RK4 at the scenario's inner step (1 kHz).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

import uamkit

#: Rotational inertia given to MuJoCo's point masses, kg·m² (MuJoCo refuses zero).
TINY_INERTIA = 1e-8

FloatArray = NDArray[np.float64]


def _rot_x(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rpy(rpy: list[float]) -> FloatArray:
    r, p, y = rpy
    cp, sp = math.cos(p), math.sin(p)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    out: FloatArray = _rot_z(y) @ ry @ _rot_x(r)
    return out


def _quat(rot: FloatArray) -> str:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, rot.reshape(9))
    return " ".join(repr(float(v)) for v in q)


def _vec(v: Any) -> str:
    return " ".join(repr(float(x)) for x in v)


def drive_defaults() -> dict[str, Any]:
    """The defaults of ``[arm.drive]``, from the scenario's JSON Schema (the one place
    they are declared: the Rust types); a written scenario leaves default fields out."""
    props = uamkit.scenario_schema()["$defs"]["DriveConfig"]["properties"]
    return {k: v["default"] for k, v in props.items() if "default" in v}


def per_joint(drive: dict[str, Any], key: str, n: int) -> list[float]:
    """``[arm.drive]`` field ``key`` for each of ``n`` joints (one number or a list)."""
    v = {**drive_defaults(), **drive}[key]
    return [float(v)] * n if isinstance(v, (int, float)) else [float(x) for x in v]


def mjcf(scenario: dict[str, Any], dt: float) -> str:
    """The MJCF text of the scenario's UAM (``Scenario.to_dict()``), step ``dt`` s."""
    plant, arm = scenario["plant"], scenario["arm"]
    dh: list[dict[str, Any]] = arm["dh"]
    n = sum(1 for r in dh if r["joint"])
    drive = arm.get("drive", {}) or {}
    armature = per_joint(drive, "armature", n)
    viscous = per_joint(drive, "viscous", n)
    inertias: list[list[float]] = arm.get("link_inertias") or []
    payload = float(scenario.get("payload", {}).get("mass", 0.0))
    g = float(plant["gravity"])

    def inertial(mass: float, pos: FloatArray, diag: list[float] | None) -> str:
        d = [max(float(v), TINY_INERTIA) for v in (diag or [0.0, 0.0, 0.0])]
        return f'<inertial pos="{_vec(pos)}" mass="{max(mass, 1e-9)!r}" diaginertia="{_vec(d)}"/>'

    mount = arm["mount"]
    lines = [
        '<mujoco model="uam">',
        '<compiler angle="radian"/>',
        f'<option timestep="{dt!r}" integrator="RK4" gravity="0 0 {-g!r}">',
        '<flag contact="disable" constraint="disable"/>',
        "</option>",
        "<worldbody>",
        '<body name="base" pos="0 0 1">',
        "<freejoint/>",
        inertial(float(plant["body_mass"]), np.zeros(3), list(plant["body_inertia"])),
        '<site name="O" pos="0 0 0"/>',
        f'<body name="frame0" pos="{_vec(mount["translation"])}" '
        f'quat="{_quat(_rpy(mount["rpy"]))}">',
    ]
    k = 0
    for i, row in enumerate(dh):
        pos = np.array([row["a"], 0.0, 0.0]) + _rot_x(row["alpha"]) @ np.array([0.0, 0.0, row["d"]])
        rot = _rot_x(row["alpha"]) @ _rot_z(row["theta"])
        lines.append(f'<body name="frame{i + 1}" pos="{_vec(pos)}" quat="{_quat(rot)}">')
        if row["joint"]:
            lines.append(
                f'<joint name="j{k}" type="hinge" axis="0 0 1" '
                f'armature="{armature[k]!r}" damping="{viscous[k]!r}"/>'
            )
            k += 1
        if i + 1 < len(dh):
            nxt = dh[i + 1]
            end = np.array([nxt["a"], 0.0, 0.0]) + _rot_x(nxt["alpha"]) @ np.array(
                [0.0, 0.0, nxt["d"]]
            )
            lines.append(
                inertial(float(arm["link_masses"][i]), 0.5 * end, inertias[i] if inertias else None)
            )
        else:
            lines.append(inertial(payload, np.zeros(3), None))
    lines += ["</body>"] * (len(dh) + 2)
    lines += ["</worldbody>", "<actuator>"]
    for gear in ("0 0 1 0 0 0", "0 0 0 1 0 0", "0 0 0 0 1 0", "0 0 0 0 0 1"):
        lines.append(f'<general site="O" gear="{gear}"/>')
    for j in range(n):
        lines.append(f'<motor joint="j{j}" gear="1"/>')
    lines += ["</actuator>", "</mujoco>"]
    return "\n".join(lines)


def model(scenario: dict[str, Any], dt: float) -> mujoco.MjModel:
    """The compiled MuJoCo model of :func:`mjcf`."""
    return mujoco.MjModel.from_xml_string(mjcf(scenario, dt))


def set_state(m: mujoco.MjModel, d: mujoco.MjData, y: FloatArray, n: int) -> None:
    """uamkit's ``[X, V, q(w,x,y,z), Ω, θ, θ̇]`` into MuJoCo's ``qpos``/``qvel`` (the free
    joint's linear velocity is in the world frame, its angular velocity in the body frame,
    as uamkit's ``V`` and ``Ω``)."""
    d.qpos[:3] = y[0:3]
    d.qpos[3:7] = y[6:10]
    d.qpos[7 : 7 + n] = y[13 : 13 + n]
    d.qvel[:3] = y[3:6]
    d.qvel[3:6] = y[10:13]
    d.qvel[6 : 6 + n] = y[13 + n : 13 + 2 * n]
    mujoco.mj_forward(m, d)


def accelerations(
    m: mujoco.MjModel, d: mujoco.MjData, y: FloatArray, n: int, ctrl: FloatArray
) -> FloatArray:
    """MuJoCo's ``ν̇ = (V̇ (W), Ω̇ (B), θ̈)`` at the uamkit state ``y`` for the inputs
    ``ctrl = [f, τx, τy, τz, τ_1 … τ_n]``."""
    d.ctrl[:] = ctrl
    set_state(m, d, y, n)
    return np.array(d.qacc, dtype=float)
