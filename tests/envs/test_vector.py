"""uamkit.envs.UamVecEnv: a vector step equals num_envs single steps bit for bit (also
against gymnasium's own SyncVectorEnv of UamEnvs, in both autoreset modes), seeding,
the autoreset modes, buffers, gymnasium's vector conventions and wrappers, bad
arguments."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import batch_space

import uamkit
from uamkit.envs import Spread, Task, UamEnv, UamVecEnv

# Sensors (mocap noise and latency), a spread start, the moving arm and payload, and
# episodes short enough (0.3 s) that sub-envs end and restart within the runs below.
NOISY = Task(
    name="noisy",
    scenario="paper-attitude-s1-mocap",
    duration=0.3,
    initial=Spread(position=0.2, velocity=0.2, euler=0.1, omega=0.2),
    max_distance=0.25,
)


def actions(n: int, steps: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (steps, n, 4))


def singles(task: Task, n: int, seed: int, acts: np.ndarray) -> list[tuple[np.ndarray, ...]]:
    """``n`` UamEnvs seeded ``seed + i``, each reset right after it ended (the next-step
    rule: that step's action ignored, reward 0, flags false): the per-step batches."""
    envs = [UamEnv(task, action=task.action) for _ in range(n)]
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    out = [(obs,)]
    ended = [False] * n
    for a in acts:
        rows = []
        for i, e in enumerate(envs):
            if ended[i]:
                o, _ = e.reset()
                rows.append((o, 0.0, False, False))
                ended[i] = False
            else:
                o, r, te, tr, _ = e.step(a[i])
                rows.append((o, r, te, tr))
                ended[i] = te or tr
        out.append(tuple(np.array(c) for c in zip(*rows, strict=True)))
    return out


def test_a_vector_step_equals_num_envs_single_steps_bit_for_bit() -> None:
    n, steps = 5, 70
    acts = actions(n, steps)
    want = singles(NOISY, n, 11, acts)
    env = UamVecEnv(NOISY, n)
    obs, info = env.reset(seed=11)
    assert np.array_equal(obs, want[0][0]) and info == {}
    ends = 0
    for k, a in enumerate(acts):
        got = env.step(a)
        for x, y in zip(got[:4], want[k + 1], strict=True):
            assert np.array_equal(x, y), k
        ends += int((got[2] | got[3]).sum())
    # Both ends happened: terminations (distance) and truncations (0.3 s).
    assert ends >= 5


def test_many_vehicles_on_threads_equal_single_envs() -> None:
    # 40 vehicles: stepped in chunks on rayon's threads (16 or more); the same numbers.
    n = 40
    acts = actions(n, 12, seed=3)
    env = UamVecEnv(NOISY, n)
    env.reset(seed=100)
    for a in acts:
        obs, rew, *_ = env.step(a)
    for i in (0, 17, 39):
        one = UamEnv(NOISY)
        one.reset(seed=100 + i)
        for a in acts:
            o, r, *_ = one.step(a[i])
        assert np.array_equal(o, obs[i]) and r == rew[i]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_it_equals_gymnasiums_sync_vector_env_of_uam_envs(mode: AutoresetMode) -> None:
    n, steps = 3, 60
    acts = actions(n, steps, seed=9)
    ours = UamVecEnv(NOISY, n, autoreset_mode=mode)
    theirs = SyncVectorEnv([lambda: UamEnv(NOISY) for _ in range(n)], autoreset_mode=mode)
    assert ours.metadata["autoreset_mode"] == mode == theirs.metadata["autoreset_mode"]
    assert ours.single_observation_space == theirs.single_observation_space
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    a, b = ours.reset(seed=4), theirs.reset(seed=4)
    assert np.array_equal(a[0], b[0])
    finals = 0
    for act in acts:
        x, y = ours.step(act), theirs.step(act)
        for u, v in zip(x[:4], y[:4], strict=True):
            assert np.array_equal(u, v)
        if mode == AutoresetMode.SAME_STEP and "final_obs" in y[4]:
            finals += 1
            mask = y[4]["_final_obs"]
            assert np.array_equal(x[4]["_final_obs"], mask)
            for i in np.flatnonzero(mask):
                assert np.array_equal(x[4]["final_obs"][i], y[4]["final_obs"][i])
    assert mode == AutoresetMode.NEXT_STEP or finals > 0


def test_next_step_autoreset_returns_the_first_observation_with_zero_reward() -> None:
    env = UamVecEnv(NOISY, 2)
    env.reset(seed=0)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    fall = np.zeros((2, 4))
    fall[:, 0] = -1.0  # no thrust: falls and leaves the 0.25 m ball
    k = 0
    while True:
        obs, rew, te, tr, _ = env.step(fall)
        k += 1
        if te.any():
            break
    assert te.all() and not tr.any()
    # The next step ignores the action and starts new episodes.
    obs2, rew2, te2, tr2, _ = env.step(fall)
    assert (rew2 == 0).all() and not te2.any() and not tr2.any()
    assert not np.array_equal(obs2, obs)
    assert np.abs(obs2[:, :3]).max() <= 0.2  # the spread start, relative to the target
    assert env.fleet.time(0) == 0.0


def test_reset_seeds_like_gymnasium() -> None:
    env = UamVecEnv(NOISY, 3)
    a = env.reset(seed=5)[0]
    b = env.reset(seed=[5, 6, 7])[0]
    assert np.array_equal(a, env.reset(seed=np.int64(5))[0])
    c = UamVecEnv(NOISY, 3).reset(seed=5)[0]
    assert np.array_equal(a, b) and np.array_equal(a, c)
    assert not np.array_equal(a[0], a[1])
    # seed=None keeps each sub-env's generator: a new, different episode.
    d = env.reset()[0]
    assert not np.array_equal(a, d)


def test_reset_mask_resets_only_the_masked_sub_envs() -> None:
    env = UamVecEnv(NOISY, 3, autoreset_mode=AutoresetMode.DISABLED)
    env.reset(seed=1)
    obs = env.step(np.zeros((3, 4)))[0]
    again, _ = env.reset(options={"reset_mask": np.array([False, True, False])})
    assert np.array_equal(again[0], obs[0]) and np.array_equal(again[2], obs[2])
    assert not np.array_equal(again[1], obs[1])
    assert env.fleet.time(1) == 0.0 and env.fleet.time(0) == pytest.approx(0.01)


def test_copies_by_default_and_the_buffers_with_copy_false() -> None:
    env = UamVecEnv(NOISY, 2)
    o1 = env.reset(seed=0)[0]
    o2 = env.step(np.zeros((2, 4)))[0]
    assert o1 is not o2 and not np.shares_memory(o1, o2)
    raw = UamVecEnv(NOISY, 2, copy=False)
    r1 = raw.reset(seed=0)[0]
    step = raw.step(np.zeros((2, 4)))
    assert step[0] is r1  # the same buffer, written in place
    assert np.array_equal(step[0], o2)
    assert step[2].dtype == np.bool_ and step[1].dtype == np.float64


def test_gymnasiums_vector_wrappers_run_on_it() -> None:
    env = gym.wrappers.vector.RecordEpisodeStatistics(UamVecEnv(NOISY, 4))
    env.reset(seed=0)
    episodes = 0
    for a in actions(4, 40):
        _, _, te, tr, info = env.step(a)
        if "episode" in info:
            episodes += int(info["_episode"].sum())
    assert episodes >= 4
    env = gym.wrappers.vector.ClipAction(UamVecEnv(NOISY, 2))
    env.reset(seed=0)
    env.step(np.full((2, 4), 5.0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": 2.5}, "num_envs"),
        ({"autoreset_mode": "Sometimes"}, "autoreset_mode"),
        ({"num_envs": 2, "control_dt": -1.0}, "task.control_dt"),
    ],
)
def test_bad_arguments_name_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(uamkit.ScenarioError) as e:
        UamVecEnv(NOISY, **kwargs)  # type: ignore[arg-type]
    assert e.value.field == field and e.value.expected
    assert str(e.value).startswith(f"invalid value for `{field}`: ")


def test_bad_actions_and_seeds_name_the_problem() -> None:
    env = UamVecEnv(NOISY, 3)
    env.reset(seed=0)
    with pytest.raises(uamkit.ScenarioError, match=r"shape \(3, 4\)"):
        env.step(np.zeros((2, 4)))
    a = np.zeros((3, 4))
    a[2, 1] = math.inf
    with pytest.raises(uamkit.ScenarioError, match=r"`actions\[2, 1\]`: inf"):
        env.step(a)
    with pytest.raises(uamkit.ScenarioError, match="a list of 3 seeds"):
        env.reset(seed=[1, 2])


def test_the_shipped_tasks_are_registered_with_gymnasium() -> None:
    import uamkit.envs

    assert set(uamkit.envs.IDS) <= set(gym.registry)
    env = gym.make("uamkit/Hover-v0", duration=0.5)
    assert isinstance(env.unwrapped, UamEnv) and env.unwrapped.task.duration == 0.5
    obs, _ = env.reset(seed=2)
    assert np.array_equal(obs, UamEnv("hover", duration=0.5).reset(seed=2)[0])
    vec = gym.make_vec("uamkit/HoldArm-v0", num_envs=3)
    assert isinstance(vec, UamVecEnv) and vec.num_envs == 3 and vec.task.name == "hold-arm"


def test_too_many_turbulent_vehicles_for_the_memory_limit_is_an_error(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Each track vehicle holds its own Dryden series: 10 s at 1 ms, 240,048 bytes.
    monkeypatch.setenv("UAMKIT_MAX_LOG_BYTES", str(240_048 * 10))
    UamVecEnv("track", 9)
    with pytest.raises(uamkit.ScenarioError) as e:
        UamVecEnv("track", 10)
    assert e.value.field == "num_envs" and e.value.value == "10"
    assert str(e.value).startswith(
        "invalid value for `num_envs`: 10 (expected at most 9 vehicles: each holds 0.2 MB"
    )


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_gymnasiums_vector_conventions(mode: AutoresetMode) -> None:
    # What gymnasium's vector envs promise (gymnasium ships no vector checker: these are
    # the rules its SyncVectorEnv keeps): batched spaces, data in them, the dtypes and
    # shapes of a step, the declared autoreset mode, seeded determinism, no reuse.
    n = 3
    env = UamVecEnv(NOISY, n, autoreset_mode=mode)
    assert env.metadata["autoreset_mode"] is mode
    assert env.observation_space == batch_space(env.single_observation_space, n)
    assert env.action_space == batch_space(env.single_action_space, n)
    env.action_space.seed(4)
    obs, info = env.reset(seed=9)
    assert isinstance(info, dict) and env.observation_space.contains(obs)
    steps = []
    for _ in range(40):
        step = env.step(env.action_space.sample())
        o, r, te, tr, info = step
        assert env.observation_space.contains(o)
        assert r.shape == te.shape == tr.shape == (n,)
        assert r.dtype == np.float64 and te.dtype == tr.dtype == np.bool_
        assert isinstance(info, dict)
        steps.append(step)
    assert any(s[2].any() or s[3].any() for s in steps)  # sub-envs ended and restarted
    # The returned data is never modified by a later step.
    assert not np.shares_memory(steps[0][0], steps[1][0])
    again = UamVecEnv(NOISY, n, autoreset_mode=mode)
    again.action_space.seed(4)
    assert data_equivalence(again.reset(seed=9), (obs, {}), exact=True)
    for s in steps:
        assert data_equivalence(again.step(again.action_space.sample()), s, exact=True)


def test_gymnasiums_info_and_normalising_wrappers_run_on_it() -> None:
    env = gym.wrappers.vector.DictInfoToList(
        UamVecEnv(NOISY, 2, autoreset_mode=AutoresetMode.SAME_STEP)
    )
    env.reset(seed=0)
    finals = 0
    for a in actions(2, 40):
        _, _, te, tr, infos = env.step(a)
        assert isinstance(infos, list) and len(infos) == 2
        for i in np.flatnonzero(te | tr):
            assert infos[i]["final_obs"].shape == (20,)
            finals += 1
    assert finals >= 2
    env2 = gym.wrappers.vector.NormalizeObservation(UamVecEnv(NOISY, 4))
    env2.reset(seed=0)
    for a in actions(4, 20):
        o = env2.step(a)[0]
    assert np.isfinite(o).all() and np.abs(o).max() < 10
