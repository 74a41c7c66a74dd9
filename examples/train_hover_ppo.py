"""Trains a hover policy with stable-baselines3 PPO on ``UamVecEnv`` and compares it with
the four native controllers in a paired campaign (docs/envs.md, "A learned policy in the
comparison").

    pip install 'uamkit[rl,study,gym]'
    python examples/train_hover_ppo.py --minutes 12 --out out/ppo
    python examples/train_hover_ppo.py --model out/ppo/hover_ppo.zip --samples 50  # compare only

Training: PPO (``MlpPolicy``, 2 × 64 tanh) on ``--num-envs`` vehicles of the ``hover``
task (hover at (0, 0, 1) m from a start spread by ±0.3 m, ±0.2 m/s, ±0.1 rad,
±0.1 rad/s; normalised thrust + body torques), stepped as one ``UamVecEnv`` in
``AutoresetMode.SAME_STEP`` behind :class:`Sb3VecEnv` (stable-baselines3's ``VecEnv``
interface) and stable-baselines3's ``VecMonitor`` wrapper, until ``--steps`` env steps or
``--minutes`` of wall clock. Torch runs on one thread. Writes ``hover_ppo.zip`` (the
model) and ``training.json`` (steps, time, the mean episode return and length per
rollout).

Comparison: the campaign of :data:`CAMPAIGN` (the hover scenario from a start spread as
in training and a payload of 0–0.3 kg the policy never saw) with ``proposed``,
``baseline``, ``se3``, ``pid`` and the policy as a :class:`uamkit.envs.PolicyController`
on the same samples (:func:`uamkit.envs.compare.paired_report`); prints the success rates
and the position error and writes ``report.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium.vector import AutoresetMode
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

from uamkit.envs import PolicyController, UamVecEnv
from uamkit.envs.compare import paired_report

CAMPAIGN: dict[str, Any] = {
    "name": "hover-ppo",
    "description": "Hover at (0, 0, 1) m from a spread start with an unseen payload",
    "scenario": "hover",
    "controllers": ["proposed", "baseline", "se3", "pid"],
    "samples": 50,
    "seed": 2026,
    "chunk_size": 50,
    "set": {"duration": 5.0},
    "vary": {
        **{
            f"initial.position[{i}]": {"distribution": "uniform", "low": lo, "high": hi}
            for i, (lo, hi) in enumerate([(-0.3, 0.3), (-0.3, 0.3), (0.7, 1.3)])
        },
        **{
            f"initial.velocity[{i}]": {"distribution": "uniform", "low": -0.2, "high": 0.2}
            for i in range(3)
        },
        "payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.3},
    },
    "success": [{"metric": "position_rmse", "max": 0.25}],
    "report": {"primary": "position_rmse", "reference": "proposed"},
}
"""The paired campaign of the comparison (docs/study.md's format)."""


class Sb3VecEnv(VecEnv):
    """A :class:`uamkit.envs.UamVecEnv` behind stable-baselines3's ``VecEnv`` interface:
    one ``UamVecEnv.step`` per ``step_wait`` (SAME_STEP autoreset: an ended sub-env's last
    observation is ``infos[i]["terminal_observation"]``, a time limit
    ``infos[i]["TimeLimit.truncated"]``); ``seed(s)`` seeds sub-env ``i`` with ``s + i``
    at the next reset, as stable-baselines3's own vector envs do."""

    def __init__(self, env: UamVecEnv) -> None:
        if env.metadata["autoreset_mode"] != AutoresetMode.SAME_STEP:
            raise ValueError("Sb3VecEnv needs a UamVecEnv with autoreset_mode=SAME_STEP")
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions = np.zeros((env.num_envs, 4))

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        obs, _ = self.env.reset(seed=seeds)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(info.get("_final_obs", np.zeros(self.num_envs, dtype=bool))):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
        return [getattr(self.env, method_name)(*args, **kw)] * len(self._get_indices(indices))

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))


class Budget(BaseCallback):
    """Stops training after ``seconds`` of wall clock; keeps the mean episode return and
    length of each rollout (VecMonitor's episodes)."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.monotonic()
        self.curve: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        return time.monotonic() - self.start < self.seconds

    def _on_rollout_end(self) -> None:
        eps = list(self.model.ep_info_buffer)
        if eps:
            self.curve.append(
                {
                    "steps": int(self.num_timesteps),
                    "seconds": round(time.monotonic() - self.start, 1),
                    "return": float(np.mean([e["r"] for e in eps])),
                    "length": float(np.mean([e["l"] for e in eps])),
                }
            )


def train(out: Path, steps: int, minutes: float, num_envs: int, seed: int) -> Path:
    """Trains the policy; writes ``hover_ppo.zip`` and ``training.json`` into ``out``."""
    torch.set_num_threads(1)
    env = UamVecEnv("hover", num_envs, autoreset_mode=AutoresetMode.SAME_STEP)
    venv = VecMonitor(Sb3VecEnv(env))
    venv.seed(seed)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=256,
        batch_size=512,
        n_epochs=5,
        learning_rate=3e-4,
        gamma=0.99,
        gae_lambda=0.95,
        clip_range=0.2,
        policy_kwargs={"net_arch": [64, 64], "log_std_init": -1.0},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    budget = Budget(60.0 * minutes)
    t0 = time.monotonic()
    model.learn(total_timesteps=steps, callback=budget)
    seconds = time.monotonic() - t0
    out.mkdir(parents=True, exist_ok=True)
    path = out / "hover_ppo.zip"
    model.save(path)
    doc = {
        "steps": int(model.num_timesteps),
        "seconds": round(seconds, 1),
        "num_envs": num_envs,
        "seed": seed,
        "curve": budget.curve,
    }
    (out / "training.json").write_text(json.dumps(doc, indent=1) + "\n")
    c = budget.curve
    print(
        f"trained {doc['steps']} steps in {seconds:.0f} s; mean episode return "
        f"{c[0]['return']:.1f} (length {c[0]['length']:.0f}) -> {c[-1]['return']:.1f} "
        f"(length {c[-1]['length']:.0f}) of at most 500"
    )
    return path


def compare(model_path: Path, out: Path, samples: int) -> dict[str, Any]:
    """The paired campaign with the policy as ``ppo``; writes ``report.json``."""
    torch.set_num_threads(1)
    model = PPO.load(model_path, device="cpu")
    report = paired_report(
        CAMPAIGN,
        {"ppo": lambda sc: PolicyController(model, "hover", scenario=sc)},
        samples=samples,
    )
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    print(f"{samples} samples, position_rmse (m) and success (position_rmse <= 0.25 m):")
    print(f"{'controller':>10} {'success':>8} {'median':>8} {'p95':>8} {'max':>8}  vs proposed")
    for label, c in report["controllers"].items():
        m = c["metrics"]["position_rmse"]
        paired = report["paired"].get(label, {}).get("position_rmse")
        diff = "" if paired is None else f"{paired['mean']:+.4f} {paired['ci']}"
        cells = [m["median"], m["p95"], m["max"]]
        text = " ".join(f"{x:8.4f}" if x is not None else "     nan" for x in cells)
        print(f"{label:>10} {c['success_rate']:8.2f} {text}  {diff}")
    return report


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("out/ppo"))
    ap.add_argument("--steps", type=int, default=30_000_000, help="env steps at most")
    ap.add_argument("--minutes", type=float, default=12.0, help="wall clock at most")
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--samples", type=int, default=50, help="campaign samples")
    ap.add_argument("--model", type=Path, help="compare this saved model (no training)")
    a = ap.parse_args()
    path = a.model or train(a.out, a.steps, a.minutes, a.num_envs, a.seed)
    compare(path, a.out, a.samples)


if __name__ == "__main__":
    main()
