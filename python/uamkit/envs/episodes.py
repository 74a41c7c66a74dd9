"""The fleet behind an env and how each episode starts — one place for the single and
the vector env, so that sub-env ``i`` of a vector env and a single env seeded alike
draw the same numbers in the same order.

At every reset of a vehicle, from its generator ``rng`` (``numpy.random.Generator``):

1. the episode seed ``rng.integers(0, 2**63)`` (the sensors' streams and the Dryden
   turbulence of the episode; the core derives the turbulence's seed from it);
2. with a ``vary`` campaign, one sample of its ``vary`` table: ``draw(vary, 1,
   seed=rng.integers(0, 2**63), method="random")`` applied to the task's scenario by the
   campaign's one override rule (``uamkit.runs``);
3. with an initial spread, ``rng.uniform(-1, 1, 12)`` scaled by the half-widths and
   added to the initial position, velocity, ZYX angles and body rates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

import uamkit
from uamkit import _core
from uamkit.envs.task import Task, bad

__all__ = ["ACTION_DIM", "Episodes"]

ACTION_DIM = 4
"""Values per action (thrust + 3 torques, 4 rotor thrusts, or thrust + 3 rates)."""

FloatArray = NDArray[np.float64]


def _initial_of(scenario: uamkit.Scenario) -> FloatArray:
    """The scenario's initial state ``[X, V, q, Ω]`` (13,)."""
    i = scenario.to_dict()["initial"]
    q = uamkit.quat_from_euler(np.asarray(i["euler"], dtype=np.float64))
    return np.concatenate([i["position"], i["velocity"], q, i["omega"]]).astype(np.float64)


class Episodes:
    """``num_envs`` vehicles of ``task`` (a :class:`~uamkit.envs.Task`) and their resets.

    ``scenario``: the vehicles' scenario as it is (default: the task's ``scenario`` with
    its ``overrides`` and its ``vary`` campaign's ``set`` table) — a policy run as a
    controller observes and acts through the fleet of the scenario it flies."""

    def __init__(
        self, task: Task, num_envs: int, *, scenario: uamkit.Scenario | None = None
    ) -> None:
        task.validate()
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise bad("num_envs", num_envs, "an integer >= 1")
        num_envs = int(num_envs)
        if num_envs < 1:
            raise bad("num_envs", num_envs, "an integer >= 1")
        self.task = task
        items = list(task.overrides)
        self.vary: tuple[Any, ...] = ()
        if task.vary is not None:
            from uamkit.study import spec

            campaign = spec.load(task.vary)
            items += list(campaign.settings)
            self.vary = campaign.vary
        if scenario is not None:
            self.base = scenario
        else:
            base = uamkit.load_scenario(task.scenario)
            self.base = base.with_overrides(None, items) if items else base
        target = task.target
        if task.reference == "point" and target is None:
            p = self.base.to_dict()["initial"]["position"]
            target = (float(p[0]), float(p[1]), float(p[2]))
        self.fleet = _core.Fleet(
            self.base,
            num_envs,
            action=task.action,
            control_dt=task.control_dt,
            duration=task.duration,
            target=target,
            target_yaw=task.target_yaw,
            torque_max=task.torque_max,
            rate_max=task.rate_max,
            bounds=task.bounds,
            max_distance=task.max_distance,
            max_tilt=task.max_tilt,
            weights=task.weights.as_tuple(),
        )
        self.num_envs = num_envs
        self.obs_dim: int = self.fleet.obs_dim
        self.initial: FloatArray = np.asarray(self.fleet.initial_state, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float64)

    def start(self, i: int, rng: np.random.Generator, out: FloatArray) -> None:
        """Starts vehicle ``i``'s episode with the draws of the module docs from ``rng``
        and writes its first observation into ``out`` (obs_dim,)."""
        seed = int(rng.integers(0, 2**63))
        scenario = None
        initial = self.initial
        spread = self.task.initial
        if self.vary:
            from uamkit.runs.overrides import sample_items
            from uamkit.runs.sampling import draw

            rows = draw(self.vary, 1, seed=int(rng.integers(0, 2**63)), method="random")
            keys = [d.key for d in self.vary]
            items = sample_items(keys, [rows[k][0] for k in keys])
            scenario = self.base.with_overrides(None, items)
            if spread.any:
                initial = _initial_of(scenario)
        state = None
        if spread.any:
            u = rng.uniform(-1.0, 1.0, 12)
            euler = uamkit.euler_from_quat(initial[6:10]) + spread.euler * u[6:9]
            state = np.concatenate(
                [
                    initial[0:3] + spread.position * u[0:3],
                    initial[3:6] + spread.velocity * u[3:6],
                    uamkit.quat_from_euler(euler),
                    initial[10:13] + spread.omega * u[9:12],
                ]
            ).tolist()
        self.fleet.reset(i, out, scenario=scenario, state=state, seed=seed)

    def check_actions(self, actions: Any, rows: int) -> FloatArray:
        """``actions`` as a C-contiguous float64 ``(rows, 4)`` array (no copy when it is
        one already), or the error naming the shape expected."""
        a = np.ascontiguousarray(actions, dtype=np.float64)
        if a.size != rows * ACTION_DIM:
            want = f"({ACTION_DIM},)" if rows == 1 else f"({rows}, {ACTION_DIM})"
            raise bad("action", f"array of shape {np.shape(actions)}", f"shape {want}")
        return a.reshape(rows, ACTION_DIM)
