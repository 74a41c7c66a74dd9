"""``PolicyController``: a policy trained on :class:`~uamkit.envs.UamEnv` flown as a
uamkit Python controller — in :func:`uamkit.simulate`, :func:`uamkit.run_batch`, a
paired campaign (:mod:`uamkit.envs.compare`) or an FMU co-simulation (docs/envs.md).

The observation and the action are the env's own, computed by the core's fleet
(``uamkit._core.Fleet.observe`` and ``.command``, the functions the env's steps call),
so a policy sees in the closed loop exactly what it saw in training: stepping a
:class:`~uamkit.envs.UamEnv` with a policy and simulating its scenario with
``PolicyController(policy, task)`` give the same observations, actions and states,
bit for bit (tests/envs/test_policy.py).

The policy acts at the outer rate (the task's ``control_dt`` must be the scenario's
``rates.outer_dt``): ``outer`` observes the measured state, asks the policy and returns
the commanded collective thrust (with a level attitude at the reference's yaw as the
logged attitude reference, the policy commands none); ``inner`` returns the held body
torques (``wrench``, ``rotors``) or the rate loop's torque for the held set points
(``rates``) at every inner step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit.envs.env import make_task
from uamkit.envs.episodes import ACTION_DIM, Episodes
from uamkit.envs.task import Task, bad

__all__ = ["PolicyController", "as_policy"]

FloatArray = NDArray[np.float64]
Policy = Callable[[FloatArray], Any]


def as_policy(policy: Any, *, deterministic: bool = True) -> Policy:
    """``policy`` as a function ``observation (obs_dim,) -> action``: an object with a
    ``predict(obs, deterministic=...)`` method returning ``(action, state)`` (a
    stable-baselines3 model) or any callable on observations (a returned tuple stands
    for ``(action, state)``: its first item is the action)."""
    predict = getattr(policy, "predict", None)
    if callable(predict):
        return lambda obs: predict(obs, deterministic=deterministic)[0]
    if callable(policy):
        return lambda obs: _first(policy(obs))
    raise bad(
        "policy",
        policy,
        "a callable on observations or an object with predict() (a stable-baselines3 model)",
    )


def _first(out: Any) -> Any:
    return out[0] if isinstance(out, tuple) else out


class PolicyController:
    """``policy`` (:func:`as_policy`) flying ``scenario`` as trained on ``task`` (a
    shipped task name or a :class:`~uamkit.envs.Task`; keywords replace its fields, as
    for :class:`~uamkit.envs.UamEnv`).

    ``scenario``: the scenario the controller flies (a :class:`uamkit.Scenario`, name,
    path or dict); default: the task's scenario with its ``overrides`` (and its ``vary``
    campaign's ``set`` table), as :attr:`scenario`. Its hover thrust (``a₀ = 0``), arm
    and reference are the ones observed and commanded, so build one controller per
    scenario flown (a campaign's sample: :func:`uamkit.envs.compare.paired_rows`). Run it
    with ``uamkit.simulate(ctrl.scenario, ctrl)``.

    Errors (:class:`uamkit.ScenarioError` naming the field): a policy that is not
    callable, a task whose ``control_dt`` is not the scenario's ``rates.outer_dt``, and,
    while running (a :class:`uamkit.ControllerError` at the time), an action that is not
    4 finite numbers or an outer or inner step other than the scenario's.
    """

    def __init__(
        self,
        policy: Any,
        task: str | Task = "hover",
        *,
        scenario: Any = None,
        deterministic: bool = True,
        **changes: Any,
    ) -> None:
        self.policy = as_policy(policy, deterministic=deterministic)
        self.task = make_task(task, changes)
        sc = None if scenario is None else uamkit.load_scenario(scenario)
        self._episodes = Episodes(self.task, 1, scenario=sc)
        self.scenario: uamkit.Scenario = self._episodes.base
        self.fleet = self._episodes.fleet
        rates = self.scenario.to_dict()["rates"]
        self.outer_dt, self.inner_dt = float(rates["outer_dt"]), float(rates["inner_dt"])
        if not math.isclose(self.task.control_dt, self.outer_dt, rel_tol=1e-9):
            raise bad(
                "task.control_dt",
                self.task.control_dt,
                f"the scenario's rates.outer_dt = {self.outer_dt} s (the policy acts at "
                "the outer rate)",
            )
        self._obs: FloatArray = np.zeros(self._episodes.obs_dim, dtype=np.float64)
        self._kind = "input"
        self._held = (0.0, 0.0, 0.0)
        self.reset()

    def reset(self) -> None:
        """Starts a run: the rate loop's state (``rates``) and the held command cleared."""
        self.fleet.reset(0, self._obs)
        self._kind, self._held = "input", (0.0, 0.0, 0.0)

    def observe(self, t: float, state: FloatArray) -> FloatArray:
        """The env's observation (docs/envs.md) of the measured ``state`` (13,) at ``t``
        (s): a new array."""
        self.fleet.observe(0, t, np.asarray(state, dtype=np.float64).tolist(), self._obs)
        out: FloatArray = self._obs.copy()
        return out

    def act(self, obs: FloatArray) -> FloatArray:
        """The policy's action for ``obs`` as 4 float64 (not yet clipped), or the error
        naming its shape."""
        a = np.asarray(self.policy(obs), dtype=np.float64)
        if a.size != ACTION_DIM:
            raise bad("action", f"array of shape {np.shape(a)}", f"shape ({ACTION_DIM},)")
        return a.reshape(ACTION_DIM)

    def outer(self, t: float, state: FloatArray, ref: Any, dt: float) -> Any:
        """Observes, asks the policy, holds its command; returns ``(thrust N, attitude
        reference [0, 0, ψ_d] rad)``."""
        self._check_dt("rates.outer_dt", dt, self.outer_dt)
        action = self.act(self.observe(t, state))
        kind, thrust, held = self.fleet.command(0, [float(x) for x in action])
        self._kind, self._held = kind, (held[0], held[1], held[2])
        return thrust, [0.0, 0.0, float(ref.yaw)]

    def inner(self, t: float, state: FloatArray, dt: float) -> Any:
        """The body torques (N·m, B) of the held command at this inner step."""
        self._check_dt("rates.inner_dt", dt, self.inner_dt)
        if self._kind == "rates":
            return self.fleet.rate_torque(0, self._held, state[10:13])
        return self._held

    @staticmethod
    def _check_dt(name: str, dt: float, want: float) -> None:
        if not math.isclose(dt, want, rel_tol=1e-9):
            raise bad(name, dt, f"{want} s, the rate of the scenario the controller was built for")
