"""Tasks as data: what the vehicle should do, how it is rewarded and when an episode ends.

A :class:`Task` names a scenario (its vehicle, arm, payload, disturbances and sensors),
a reference (a fixed point, or the scenario's trajectory), the action kind, the control
step and episode length, the reward weights, the termination limits, the spread of the
initial state and, optionally, a campaign whose ``vary`` table randomises the scenario at
every reset. The shipped tasks are in :data:`TASKS` (``task("hover")``); any field can be
replaced with :func:`dataclasses.replace`. See docs/envs.md for the tables.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from uamkit.errors import ScenarioError

__all__ = ["TASKS", "Spread", "Task", "Weights", "task"]

REFERENCES = ("point", "scenario")
"""``point``: hold ``target`` (default: the scenario's initial position) with yaw
``target_yaw``; ``scenario``: track the scenario's trajectory."""


def bad(field_name: str, value: Any, expected: str) -> ScenarioError:
    """The one error for an invalid task field: names the field, the value and the
    accepted range (the core's wording)."""
    return ScenarioError(
        f"invalid value for `{field_name}`: {value!r} (expected {expected})",
        field=field_name,
        value=repr(value),
        expected=expected,
    )


@dataclass(frozen=True)
class Weights:
    """Reward weights: per control step
    ``r = alive - position‖e_X‖ - velocity‖e_V‖ - tilt·θ - rate‖Ω‖ - action‖a‖²`` on the
    true state (``e_X = X - X_d`` m, ``e_V = V - Ẋ_d`` m/s, ``θ`` the angle between
    ``z_B`` and ``z_W`` rad, ``Ω`` rad/s, ``a`` the clipped action)."""

    alive: float = 1.0
    position: float = 1.0
    velocity: float = 0.1
    tilt: float = 0.2
    rate: float = 0.01
    action: float = 0.01

    def as_tuple(self) -> tuple[float, float, float, float, float, float]:
        return (self.alive, self.position, self.velocity, self.tilt, self.rate, self.action)


@dataclass(frozen=True)
class Spread:
    """Half-widths of the uniform spread of the initial state around the scenario's,
    drawn at every reset: ``position`` m (W, per axis), ``velocity`` m/s (W, per axis),
    ``euler`` rad (ZYX angles, per angle), ``omega`` rad/s (B, per axis)."""

    position: float = 0.0
    velocity: float = 0.0
    euler: float = 0.0
    omega: float = 0.0

    def validate(self, prefix: str) -> None:
        for name in ("position", "velocity", "euler", "omega"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise bad(f"{prefix}.{name}", v, "a finite half-width >= 0")

    @property
    def any(self) -> bool:
        return any(v > 0 for v in (self.position, self.velocity, self.euler, self.omega))


@dataclass(frozen=True)
class Task:
    """One task (module docs; fields and units in docs/envs.md).

    ``scenario``: a shipped scenario name or a TOML path; ``overrides``: fixed scenario
    overrides (dotted key, TOML literal) applied first; ``vary``: a campaign (shipped
    name or TOML path) whose ``set`` and ``vary`` tables are drawn at every reset.
    ``action``: ``wrench`` (normalised collective thrust + body torques), ``rotors``
    (normalised rotor thrusts; needs ``plant.actuators.type = "rotors"``) or ``rates``
    (normalised collective thrust + body rates, tracked by the cascaded PID's rate loop).
    """

    name: str
    scenario: str = "hover"
    reference: str = "point"
    target: tuple[float, float, float] | None = None
    target_yaw: float = 0.0
    action: str = "wrench"
    control_dt: float = 0.01
    duration: float = 5.0
    torque_max: tuple[float, float, float] = (1.0, 1.0, 0.5)
    rate_max: tuple[float, float, float] = (3.0, 3.0, 2.0)
    bounds: tuple[float, float, float] = (1e4, 1e3, 1e3)
    max_distance: float = 2.0
    max_tilt: float = 1.2
    weights: Weights = field(default_factory=Weights)
    initial: Spread = field(default_factory=Spread)
    overrides: tuple[tuple[str, str], ...] = ()
    vary: str | None = None

    def validate(self) -> None:
        """Checks the fields' kinds and what the core does not check (the values are
        checked when the env is built); raises :class:`~uamkit.ScenarioError` naming
        ``task.<field>``."""
        for name in ("control_dt", "duration", "target_yaw", "max_distance", "max_tilt"):
            if not _real(getattr(self, name)):
                raise bad(f"task.{name}", getattr(self, name), "a number")
        for name in ("torque_max", "rate_max", "bounds"):
            if not _triple(getattr(self, name)):
                raise bad(f"task.{name}", getattr(self, name), "3 numbers")
        if self.target is not None and not _triple(self.target):
            raise bad("task.target", self.target, "None or 3 numbers (m, W)")
        if not isinstance(self.action, str):
            raise bad("task.action", self.action, "one of 'wrench', 'rotors', 'rates'")
        if not isinstance(self.weights, Weights) or not all(
            _real(w) for w in self.weights.as_tuple()
        ):
            raise bad("task.weights", self.weights, "a uamkit.envs.Weights of numbers")
        if not isinstance(self.initial, Spread):
            raise bad("task.initial", self.initial, "a uamkit.envs.Spread")
        if self.reference not in REFERENCES:
            raise bad("task.reference", self.reference, "one of 'point', 'scenario'")
        if self.target is not None and self.reference != "point":
            raise bad("task.target", self.target, "None for reference = 'scenario'")
        self.initial.validate("task.initial")
        for i, item in enumerate(self.overrides):
            if not (isinstance(item, tuple) and len(item) == 2):
                raise bad(f"task.overrides[{i}]", item, "a (dotted key, TOML literal) pair")


def _real(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _triple(v: Any) -> bool:
    return isinstance(v, tuple | list) and len(v) == 3 and all(_real(x) for x in v)


TASKS: dict[str, Task] = {
    "hover": Task(
        name="hover",
        scenario="hover",
        target=(0.0, 0.0, 1.0),
        overrides=(("initial.position", "[0.0, 0.0, 1.0]"),),
        initial=Spread(position=0.3, velocity=0.2, euler=0.1, omega=0.1),
    ),
    "track": Task(
        name="track",
        scenario="gusty-circle",
        reference="scenario",
        duration=10.0,
        overrides=(("initial.position", "[0.0, 0.0, 1.0]"),),
        initial=Spread(position=0.1),
    ),
    "hold-arm": Task(
        name="hold-arm",
        scenario="paper-attitude-s1",
        duration=10.0,
        initial=Spread(position=0.05),
    ),
}
"""The shipped tasks: ``hover`` (hover at (0, 0, 1) m from a spread start, arm fixed,
no disturbance), ``track`` (the gusty circle: wind, Dryden turbulence, a gust, 1 kg
payload, the arm per Eq. 48), ``hold-arm`` (hold the initial position under the paper's
constant disturbances while the arm moves per Eq. 48 with the 1 kg payload)."""


def task(name: str | Task) -> Task:
    """The shipped task ``name`` (or ``name`` itself if it is a :class:`Task`)."""
    if isinstance(name, Task):
        return name
    if name not in TASKS:
        known = ", ".join(TASKS)
        raise ScenarioError(
            f"unknown task `{name}` (known: {known})", field="task", value=name, expected=known
        )
    return TASKS[name]
