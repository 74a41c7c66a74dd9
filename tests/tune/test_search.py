"""``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies."""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from tests.tune.helpers import _study, optuna
from uamkit import tune
from uamkit.tune import search as tsearch

# --- search ---------------------------------------------------------------------------
SPACE = [
    tune.Param("k_x", "k_x", 1.0, 100.0, "log"),
    tune.Param("k_r[1]", "k_r", 0.5, 2.0, "linear"),
    tune.Param("rate_feedforward", "rate_feedforward", 0.0, 1.0, "linear", True),
    tune.Param("mode", "mode", 0.0, 1.0, "linear", False, ("a", "b", "c")),
]
DEFAULTS = {"k_x": 10.0, "k_r[1]": 1.0, "rate_feedforward": False, "mode": "b"}


def _value(g: Mapping[str, Any]) -> float:
    return float(math.log(g["k_x"]) ** 2 + g["k_r[1]"] + (g["mode"] == "a"))


def test_run_trials_batches_defaults_and_attributes() -> None:
    study = _study()
    batches: list[int] = []
    progress: list[int] = []

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        batches.append(len(gain_sets))
        out = []
        for g in gain_sets:
            v = math.nan if g["k_x"] > 90.0 else _value(g)
            out.append((v, {"failed": 0, "tag": g["mode"]}))
        return out

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 5, 2, ev, progress.append) == 5
    assert batches == progress == [2, 2, 1]
    done = tsearch.complete_trials(study)
    assert [t.number for t in done] == [0, 1, 2, 3, 4]
    assert done[0].params == DEFAULTS and done[0].user_attrs["defaults"] is True
    assert done[0].value == _value(DEFAULTS)
    assert [t.user_attrs["defaults"] for t in done[1:]] == [False] * 4
    for t in done:
        p = t.params
        assert 1.0 <= p["k_x"] <= 100.0 and 0.5 <= p["k_r[1]"] <= 2.0
        assert isinstance(p["rate_feedforward"], bool) and p["mode"] in ("a", "b", "c")
        assert t.user_attrs["tag"] == p["mode"] and t.user_attrs["failed"] == 0
        assert t.value == (math.inf if p["k_x"] > 90.0 else _value(p))
        dist: Any = t.distributions
        assert dist["k_x"].log and not dist["k_r[1]"].log
    assert tsearch.gains_of(done[0].params, SPACE[:2]) == {"k_x": 10.0, "k_r[1]": 1.0}
    # enough trials: nothing runs; more: no second defaults trial
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 5, 2, ev, progress.append) == 0
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 7, 5, ev) == 2
    assert batches[-1] == 2 and progress == [2, 2, 1]
    assert sum(t.user_attrs["defaults"] for t in tsearch.complete_trials(study)) == 1


def test_only_the_first_trial_with_the_defaults_gains_is_the_defaults_trial() -> None:
    study = _study()

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        return [(_value(g), {}) for g in gain_sets]

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 1, 1, ev) == 1
    study.enqueue_trial(DEFAULTS)  # the same gains asked again (a user's enqueue, a sampler)
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 2, 1, ev) == 1
    done = tsearch.complete_trials(study)
    assert [t.params for t in done] == [DEFAULTS, DEFAULTS]
    assert [t.user_attrs["defaults"] for t in done] == [True, False]


def test_run_trials_fails_running_trials_and_keeps_a_waiting_defaults_trial() -> None:
    study = _study()
    study.enqueue_trial(DEFAULTS)
    seen: list[dict[str, Any]] = []

    def ev(gain_sets: Sequence[Mapping[str, Any]]) -> list[tuple[float, dict[str, Any]]]:
        seen.extend(dict(g) for g in gain_sets)
        return [(_value(g), {}) for g in gain_sets]

    assert tsearch.run_trials(study, SPACE, DEFAULTS, 2, 1, ev) == 2
    assert seen[0] == DEFAULTS and seen[1] != DEFAULTS
    states = [t.state for t in study.trials]
    assert states == [optuna.trial.TrialState.COMPLETE] * 2
    killed = study.ask()  # left running by an interruption
    assert tsearch.run_trials(study, SPACE, DEFAULTS, 3, 1, ev) == 1
    assert study.trials[killed.number].state == optuna.trial.TrialState.FAIL
    assert len(tsearch.complete_trials(study)) == 3
    # a study without a defaults trial gets one first (the trial with the defaults' gains)
    fresh = _study()
    fresh.enqueue_trial(DEFAULTS)
    fresh.optimize(lambda t: _value(tsearch._suggest(t, SPACE)), n_trials=1)
    seen.clear()
    tsearch.run_trials(fresh, SPACE, DEFAULTS, 2, 1, ev)
    assert seen == [DEFAULTS]  # enqueued again: no finished trial is marked as the defaults
    marked = [t.user_attrs.get("defaults") for t in tsearch.complete_trials(fresh)]
    assert marked == [None, True]


def test_storage_write_defers_ctrl_c() -> None:
    before = signal.getsignal(signal.SIGINT)
    reached = []
    with pytest.raises(KeyboardInterrupt):
        with tsearch._storage_write():
            signal.raise_signal(signal.SIGINT)
            reached.append(True)  # still running: the interrupt waits
    assert reached == [True]
    assert signal.getsignal(signal.SIGINT) is before
    with tsearch._storage_write():
        pass  # no signal: no interrupt
    errors: list[BaseException] = []

    def in_thread() -> None:
        try:
            with tsearch._storage_write():
                reached.append(False)
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    th = threading.Thread(target=in_thread)
    th.start()
    th.join()
    assert errors == [] and reached == [True, False]
