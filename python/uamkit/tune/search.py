"""The optuna study: sampler, storage, the default gains as trial 0, the trial loop.

Trials are asked in batches of ``parallel`` (default 1), each batch run as one campaign
(:mod:`uamkit.tune.evaluate`) and told back; a trial's user attributes keep its failed
count and the plain metric mean. The study lives in ``DIR/journal.log`` (optuna's
``JournalStorage``): a trial is there as soon as it is told, so an interruption keeps
every finished one; trials left running by an interruption are marked failed on resume
and do not count. With a seed the sampler (TPE, or CMA-ES) is deterministic: the same
trials and the same best for an uninterrupted run (a resumed run continues from the
stored trials with a fresh sampler state, so its later trials differ).
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna

from uamkit.tune.errors import TuneError
from uamkit.tune.folder import JOURNAL, recorded_finished
from uamkit.tune.journal import JournalError, check_finished, open_journal
from uamkit.tune.space import Param

__all__ = ["SAMPLERS", "complete_trials", "gains_of", "open_study", "run_trials"]

SAMPLERS = ("tpe", "cmaes")

Evaluate = Callable[[Sequence[Mapping[str, Any]]], list[tuple[float, dict[str, Any]]]]


def _sampler(name: str, seed: int) -> optuna.samplers.BaseSampler:
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    raise TuneError(f"invalid value for `sampler`: {name!r} (expected one of tpe, cmaes)")


def open_study(folder: Path, sampler: str, seed: int) -> optuna.Study:
    """The study stored in ``folder`` (created if new), its journal verified
    (:func:`uamkit.tune.journal.open_journal`; a record optuna cannot replay is refused
    with its line)."""
    from optuna.storages import JournalStorage

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    finished = recorded_finished(folder)
    journal = open_journal(folder / JOURNAL, finished)
    try:
        study = optuna.create_study(
            study_name="uamkit-tune",
            storage=JournalStorage(journal),
            sampler=_sampler(sampler, seed),
            direction="minimize",
            load_if_exists=True,
        )
    except (KeyError, TypeError, ValueError, AttributeError, IndexError, AssertionError) as exc:
        raise JournalError(
            f"tuning journal '{journal.path}' line {journal.last_read + 1} cannot be replayed "
            f"({type(exc).__name__}: {' '.join(str(exc).split())}); expected the records "
            "optuna wrote"
        ) from None
    check_finished(journal, len(complete_trials(study)), finished)
    return study


def complete_trials(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The finished trials, in order."""
    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def gains_of(params: Mapping[str, Any], space: Sequence[Param]) -> dict[str, Any]:
    """A trial's parameters as gains (``controller.*`` keys: ``lambda[0]``, …)."""
    return {p.name: params[p.name] for p in space}


@contextlib.contextmanager
def _storage_write() -> Iterator[None]:
    """Defers Ctrl-C (SIGINT) while the journal is written, so that an interruption
    never leaves a half-written record or a stale journal lock; the deferred
    ``KeyboardInterrupt`` is raised right after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _suggest(trial: optuna.Trial, space: Sequence[Param]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for p in space:
        if p.switch:
            out[p.name] = trial.suggest_categorical(p.name, [False, True])
        elif p.choices:
            out[p.name] = trial.suggest_categorical(p.name, list(p.choices))
        else:
            out[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.scale == "log")
    return out


def run_trials(
    study: optuna.Study,
    space: Sequence[Param],
    defaults: Mapping[str, Any],
    trials: int,
    parallel: int,
    evaluate: Evaluate,
    progress: Callable[[int], None] | None = None,
) -> int:
    """Runs trials until ``trials`` are complete (the defaults first, if no finished trial
    holds them); returns how many ran now. A non-finite objective is stored as the
    divergence score by the caller's ``evaluate``, never as an error."""
    with _storage_write():
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            study.tell(t.number, state=optuna.trial.TrialState.FAIL)  # killed mid-batch
        done = complete_trials(study)
        if not any(t.user_attrs.get("defaults") for t in done):
            waiting = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,))
            if not waiting:
                study.enqueue_trial({p.name: defaults[p.name] for p in space})
    ran = 0
    while len(done) + ran < trials:
        batch = min(parallel, trials - len(done) - ran)
        with _storage_write(), warnings.catch_warnings():
            # Trial 0 runs the defaults even where a given range excludes them (they are
            # the reference the best is compared to): optuna's warning about a fixed
            # parameter outside its distribution says nothing new (docs/tuning.md).
            warnings.filterwarnings("ignore", "Fixed parameter .* is out of range", UserWarning)
            asked = [study.ask() for _ in range(batch)]
            gain_sets = [_suggest(t, space) for t in asked]
        results = evaluate(gain_sets)
        with _storage_write():
            for trial, gains, (value, attrs) in zip(asked, gain_sets, results, strict=True):
                is_default = all(gains[p.name] == defaults[p.name] for p in space) and not any(
                    t.user_attrs.get("defaults") for t in complete_trials(study)
                )
                trial.set_user_attr("defaults", is_default)
                for k, v in attrs.items():
                    trial.set_user_attr(k, v)
                study.tell(trial, value if math.isfinite(value) else float("inf"))
        ran += batch
        if progress is not None:
            progress(batch)
    return ran
