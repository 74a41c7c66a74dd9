"""Gymnasium environments on the uamkit vehicle (docs/envs.md; needs the ``gym`` extra).

- :class:`UamEnv`: one vehicle, a ``gymnasium.Env``;
- :class:`UamVecEnv`: ``num_envs`` vehicles, a ``gymnasium.vector.VectorEnv`` stepped in
  one call into Rust with the GIL released, threads across cores;
- :class:`Task`: what the vehicle does, as data; :data:`TASKS` the shipped ones
  (``hover``, ``track``, ``hold-arm``);
- :class:`PolicyController`: a trained policy (any callable on observations, a
  stable-baselines3 model) flown as a uamkit Python controller, with the env's own
  observation and action rules.

Every step is the core's (``uamkit._core.Fleet``): the scenario's plant, arm, payload,
disturbances and sensors, the divergence bounds as termination. A vector env of ``N``
equals ``N`` single envs seeded ``seed + i``, bit for bit.

Importing this module registers the shipped tasks with gymnasium as
``uamkit/Hover-v0``, ``uamkit/Track-v0`` and ``uamkit/HoldArm-v0``
(``gymnasium.make(id, **task_fields)``; ``gymnasium.make_vec(id, num_envs)`` builds a
:class:`UamVecEnv`).
"""

from __future__ import annotations

import gymnasium

from uamkit.envs.env import UamEnv
from uamkit.envs.policy import PolicyController, as_policy
from uamkit.envs.task import TASKS, Spread, Task, Weights, task
from uamkit.envs.vector import UamVecEnv

__all__ = [
    "IDS",
    "TASKS",
    "PolicyController",
    "Spread",
    "Task",
    "UamEnv",
    "UamVecEnv",
    "Weights",
    "as_policy",
    "task",
]

IDS = {"uamkit/Hover-v0": "hover", "uamkit/Track-v0": "track", "uamkit/HoldArm-v0": "hold-arm"}
"""The gymnasium ids of the shipped tasks."""

for _id, _name in IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(
            id=_id,
            entry_point="uamkit.envs:UamEnv",
            vector_entry_point="uamkit.envs:UamVecEnv",
            kwargs={"task": _name},
        )
