"""The vehicle's drawn geometry, shared by the animation (:mod:`uamkit.animate`) and the
rerun view (:mod:`uamkit.viewer`): the X-frame and its rotors, arrows for the external
force and moment, the mass without the payload (to tell when it is held) and angle
wrapping for attitude errors. Lengths in m, angles in rad; frames as noted.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from numpy.typing import NDArray

import uamkit

FloatArray = NDArray[np.float64]

#: Half-diagonal of the X-frame of the rotor model's default, m (used for ideal actuators).
DEFAULT_ARM_LENGTH = 0.225


def rotor_arm_length(scenario: uamkit.Scenario) -> float:
    """Half-diagonal of the X-frame, m: ``plant.actuators.arm_length`` for the rotor
    model, :data:`DEFAULT_ARM_LENGTH` (the rotor model's default) for ideal actuators."""
    if sys.version_info >= (3, 11):
        import tomllib

        doc = tomllib.loads(scenario.to_toml())
        act = doc.get("plant", {}).get("actuators", {})
        if isinstance(act, dict) and act.get("type") == "rotors" and "arm_length" in act:
            return float(act["arm_length"])
    return DEFAULT_ARM_LENGTH


def base_mass(scenario: uamkit.Scenario) -> float:
    """Mass without the payload, kg (from the core's plant with ``payload.mass = 0``)."""
    return float(uamkit.Plant(scenario.with_override("payload.mass", "0.0")).mass)


def wrap(angle: FloatArray) -> FloatArray:
    """Angles wrapped into ``[-π, π)``, rad."""
    wrapped: FloatArray = (angle + np.pi) % (2.0 * np.pi) - np.pi
    return wrapped


def arrow_segments(base: FloatArray, vec: FloatArray) -> list[FloatArray]:
    """A 3-D arrow from ``base`` along ``vec`` as line segments (shaft and two barbs, the
    head a quarter of the length); none for a vector shorter than 1e-12."""
    n = float(np.linalg.norm(vec))
    if n < 1e-12:
        return []
    tip = base + vec
    u = vec / n
    side = np.cross(u, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(u, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    head = 0.25 * n
    segs = [np.array([base, tip])]
    for s in (1.0, -1.0):
        segs.append(np.array([tip, tip - head * u + s * 0.5 * head * side]))
    return segs


#: Radius of a drawn rotor, in units of the arm length.
ROTOR_RADIUS = 0.45


def frame_corners(arm_length: float) -> FloatArray:
    """The four rotor centres of the X-frame in B, m: the two diagonals are rows 0–1
    and 2–3."""
    d = arm_length / math.sqrt(2.0)
    return np.array([[d, d, 0.0], [-d, -d, 0.0], [d, -d, 0.0], [-d, d, 0.0]])


def rotor_circle(arm_length: float, points: int) -> FloatArray:
    """A closed circle of ``points`` points (first = last) of radius
    :data:`ROTOR_RADIUS` × ``arm_length`` about the origin in the B x-y plane, m."""
    phi = np.linspace(0.0, 2.0 * np.pi, points)
    r = ROTOR_RADIUS * arm_length
    return np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)], axis=1)


def frame_strips(arm_length: float, points: int = 25) -> list[FloatArray]:
    """The X-frame (two diagonals) and the four rotor circles in B, m."""
    corners = frame_corners(arm_length)
    strips: list[FloatArray] = [corners[0:2], corners[2:4]]
    circle = rotor_circle(arm_length, points)
    strips += [c + circle for c in corners]
    return strips
