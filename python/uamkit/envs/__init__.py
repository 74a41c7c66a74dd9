"""Gymnasium environments on the uamkit vehicle (docs/envs.md; needs the ``gym`` extra).

- :class:`UamEnv`: one vehicle, a ``gymnasium.Env``;
- :class:`UamVecEnv`: ``num_envs`` vehicles, a ``gymnasium.vector.VectorEnv`` stepped in
  one call into Rust with the GIL released, threads across cores;
- :class:`Task`: what the vehicle does, as data; :data:`TASKS` the shipped ones
  (``hover``, ``track``, ``hold-arm``).

Every step is the core's (``uamkit._core.Fleet``): the scenario's plant, arm, payload,
disturbances and sensors, the divergence bounds as termination. A vector env of ``N``
equals ``N`` single envs seeded ``seed + i``, bit for bit.
"""

from __future__ import annotations

from uamkit.envs.env import UamEnv
from uamkit.envs.task import TASKS, Spread, Task, Weights, task
from uamkit.envs.vector import UamVecEnv

__all__ = ["TASKS", "Spread", "Task", "UamEnv", "UamVecEnv", "Weights", "task"]
