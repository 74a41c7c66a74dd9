"""``UamVecEnv``: ``num_envs`` vehicles as a ``gymnasium.vector.VectorEnv``, stepped in
one call into Rust (GIL released, vehicles spread over threads), the results written
into preallocated arrays (docs/envs.md)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from uamkit.envs.env import make_task
from uamkit.envs.episodes import Episodes
from uamkit.envs.task import Task, bad

__all__ = ["UamVecEnv"]

FloatArray = NDArray[np.float64]

MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)


class UamVecEnv(VectorEnv[FloatArray, FloatArray, NDArray[Any]]):
    """``num_envs`` independent vehicles doing ``task`` (as :class:`~uamkit.envs.UamEnv`).

    ``autoreset_mode`` (``metadata["autoreset_mode"]``): ``NEXT_STEP`` (default: the step
    after a sub-env ended resets it, ignores its action and returns its first observation
    with reward 0 and both flags false), ``SAME_STEP`` (the ending step resets it and
    returns the new first observation; the last one is ``infos["final_obs"][i]``, with the
    mask ``infos["_final_obs"]``) or ``DISABLED`` (reset ended sub-envs with
    ``reset(options={"reset_mask": mask})``).

    Seeding as gymnasium's ``SyncVectorEnv``: ``reset(seed=s)`` seeds sub-env ``i`` with
    ``s + i`` (or ``seed[i]`` for a list), so sub-env ``i`` equals a
    ``UamEnv`` reset with that seed, bit for bit. ``copy=False`` returns the env's own
    buffers (overwritten by the next step) instead of copies.
    """

    def __init__(
        self,
        task: str | Task = "hover",
        num_envs: int = 1,
        *,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        **changes: Any,
    ) -> None:
        mode = _mode(autoreset_mode)
        self.task = make_task(task, changes)
        self._episodes = Episodes(self.task, num_envs)
        self.fleet = self._episodes.fleet
        self.num_envs = num_envs = self._episodes.num_envs
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_observation_space = self._episodes.observation_space
        self.single_action_space = self._episodes.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.copy = copy
        n, d = num_envs, self._episodes.obs_dim
        self._obs = np.zeros((n, d), dtype=np.float64)
        self._reward = np.zeros(n, dtype=np.float64)
        self._terminated = np.zeros(n, dtype=bool)
        self._truncated = np.zeros(n, dtype=bool)
        self._autoreset = np.zeros(n, dtype=bool)
        self._pending = False  # any sub-env to reset at the next step (NEXT_STEP)
        self._rngs: list[np.random.Generator | None] = [None] * n

    def _out(self, a: NDArray[Any]) -> NDArray[Any]:
        return a.copy() if self.copy else a

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[FloatArray, dict[str, Any]]:
        """Resets every sub-env (or those of ``options["reset_mask"]``); ``seed``: an int
        (sub-env ``i`` gets ``seed + i``), a list of one seed per sub-env, or None (keep
        each sub-env's generator; fresh entropy for one never seeded)."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise bad("seed", seed, f"an int, None or a list of {n} seeds")
        mask = np.ones(n, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (n,):
                raise bad("reset_mask", options["reset_mask"], f"{n} booleans")
        if isinstance(seed, int | np.integer):
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        for i in np.flatnonzero(mask):
            self._start(int(i), seeds[i])
        self._autoreset[mask] = False
        self._pending = bool(self._autoreset.any())
        return self._out(self._obs), {}

    def _start(self, i: int, seed: int | None) -> None:
        rng = self._rngs[i]
        if seed is not None or rng is None:
            rng, _ = seeding.np_random(seed)
            self._rngs[i] = rng
        self._episodes.start(i, rng, self._obs[i])

    def step(
        self, actions: Any
    ) -> tuple[FloatArray, NDArray[Any], NDArray[Any], NDArray[Any], dict[str, Any]]:
        """One control step of every sub-env with ``actions`` (num_envs, 4)."""
        a = self._episodes.check_actions(actions, self.num_envs)
        obs, rew, te, tr = self._obs, self._reward, self._terminated, self._truncated
        self.fleet.step(a, obs, rew, te, tr)
        infos: dict[str, Any] = {}
        mode = self.metadata["autoreset_mode"]
        if mode == AutoresetMode.NEXT_STEP:
            if self._pending:
                for i in np.flatnonzero(self._autoreset):
                    self._start(int(i), None)
                rew[self._autoreset] = 0.0
                te[self._autoreset] = False
                tr[self._autoreset] = False
            np.logical_or(te, tr, out=self._autoreset)
            self._pending = bool(self._autoreset.any())
        elif mode == AutoresetMode.SAME_STEP:
            for i in np.flatnonzero(te | tr):
                final = {"final_obs": obs[i].copy(), "final_info": {}}
                infos = self._add_info(infos, final, int(i))
                self._start(int(i), None)
        return self._out(obs), self._out(rew), self._out(te), self._out(tr), infos


def _mode(value: AutoresetMode | str) -> AutoresetMode:
    """``value`` as an autoreset mode (the enum or its value, e.g. ``"SameStep"``)."""
    for m in MODES:
        if value == m or value == m.value:
            return m
    known = ", ".join(f"AutoresetMode.{m.name}" for m in MODES)
    raise bad("autoreset_mode", value, f"one of {known}")
