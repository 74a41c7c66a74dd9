"""``UamEnv``: one vehicle as a ``gymnasium.Env`` (a fleet of one, docs/envs.md)."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from uamkit.envs.episodes import Episodes
from uamkit.envs.task import Task, bad, task

__all__ = ["UamEnv", "make_task"]

FloatArray = NDArray[np.float64]


def make_task(name: str | Task, changes: dict[str, Any]) -> Task:
    """Task ``name`` (shipped name or :class:`Task`) with the fields in ``changes``
    replaced; an unknown field is one error naming it and the known ones."""
    t = task(name)
    if not changes:
        return t
    known = [f.name for f in dataclasses.fields(Task)]
    for key in changes:
        if key not in known:
            raise bad(f"task.{key}", changes[key], f"a known task field: {', '.join(known)}")
    return dataclasses.replace(t, **changes)


class UamEnv(gym.Env[FloatArray, FloatArray]):
    """One vehicle doing ``task`` (a shipped task name or a :class:`Task`; keywords
    replace its fields, e.g. ``UamEnv("hover", action="rates", duration=2.0)``).

    Observation: ``(obs_dim,)`` float64, the measured state relative to the reference
    (docs/envs.md). Action: ``(4,)`` in ``[-1, 1]`` (clipped), by ``task.action``. The
    step and its reward, termination and truncation are the core's (``uamkit._core.Fleet``
    of one vehicle), so a :class:`~uamkit.envs.UamVecEnv` of ``N`` equals ``N`` of these
    bit for bit. ``info`` is empty.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, task: str | Task = "hover", **changes: Any) -> None:
        super().__init__()
        self.task = make_task(task, changes)
        self._episodes = Episodes(self.task, 1)
        self.fleet = self._episodes.fleet
        self.observation_space = self._episodes.observation_space
        self.action_space = self._episodes.action_space
        d = self._episodes.obs_dim
        self._obs = np.zeros((1, d), dtype=np.float64)
        self._reward = np.zeros(1, dtype=np.float64)
        self._terminated = np.zeros(1, dtype=bool)
        self._truncated = np.zeros(1, dtype=bool)
        self._running = False

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Starts an episode (seeded: the same seed gives the same episode for the same
        actions); ``options`` are not used."""
        super().reset(seed=seed)
        self._episodes.start(0, self.np_random, self._obs[0])
        self._running = True
        return self._obs[0].copy(), {}

    def step(self, action: Any) -> tuple[FloatArray, float, bool, bool, dict[str, Any]]:
        """One control step with ``action`` (4,)."""
        if not self._running:
            raise gym.error.ResetNeeded(
                "UamEnv.step() called before reset() or after the episode ended; call reset() first"
            )
        a = self._episodes.check_actions(action, 1)
        self.fleet.step(a, self._obs, self._reward, self._terminated, self._truncated)
        terminated, truncated = bool(self._terminated[0]), bool(self._truncated[0])
        self._running = not (terminated or truncated)
        return self._obs[0].copy(), float(self._reward[0]), terminated, truncated, {}
