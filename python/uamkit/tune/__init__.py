"""Tuning a controller's gains with optuna, every controller with the same budget on the
same objective (``docs/tuning.md``).

>>> import tempfile, pathlib
>>> from uamkit import tune
>>> out = pathlib.Path(tempfile.mkdtemp()) / "t"
>>> campaign = {
...     "name": "demo", "scenario": "hover", "controllers": ["se3"], "samples": 1,
...     "set": {"duration": 0.5},
...     "vary": {"payload.mass": {"distribution": "uniform", "low": 0.0, "high": 0.5}},
... }
>>> result = tune.tune("se3", campaign=campaign, trials=3, samples=2, validate=2,
...                    out=out, gains=["k_x", "k_v"])
>>> result.trials, result.best.value <= result.defaults.value
(3, True)

The module itself is callable: ``uamkit.tune(...)`` (after ``import uamkit.tune``) is
:func:`tune`.

The pieces: :mod:`~uamkit.tune.space` (gain metadata, search ranges),
:mod:`~uamkit.tune.objective` (the statistic and penalties), :mod:`~uamkit.tune.samples`
(the fixed sample sets), :mod:`~uamkit.tune.evaluate` (trials through the campaign
execution), :mod:`~uamkit.tune.search` (the optuna study), :mod:`~uamkit.tune.folder`
(the output folder, resume), :mod:`~uamkit.tune.report` (best gains, plot, importance,
validation). Built on them: :mod:`~uamkit.tune.compare` (every controller of a campaign
tuned alike, then compared: ``uamkit study compare-tuned``) and :mod:`~uamkit.tune.fair`
(the section "Fairly tuned, with sensing" of ``uamkit reproduce``).
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import json
import math
import os
import sys
import types
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import uamkit
from uamkit import limits
from uamkit._toml import tomllib
from uamkit.output import writer_lock
from uamkit.progress import progress_bar
from uamkit.runs.backends import backend_problem, dask_client
from uamkit.runs.overrides import ARM_GAIN_PREFIX, gain_key
from uamkit.study import Campaign
from uamkit.study.spec import campaign_file
from uamkit.tune.errors import TuneError
from uamkit.tune.evaluate import evaluate
from uamkit.tune.folder import open_folder, record_finished
from uamkit.tune.objective import Objective, Score, parse_objective
from uamkit.tune.report import best_toml, grouped, importances, write_report
from uamkit.tune.samples import base_campaign, sample_set
from uamkit.tune.search import SAMPLERS, complete_trials, gains_of, open_study, run_trials
from uamkit.tune.space import (
    GainInfo,
    Param,
    arm_controller,
    arm_gains,
    gain_info,
    parse_range,
    parse_ranges,
    search_space,
)

__all__ = [
    "SAMPLERS",
    "GainInfo",
    "Objective",
    "Param",
    "Score",
    "TuneError",
    "TuneResult",
    "default_gains",
    "gain_info",
    "parse_objective",
    "parse_range",
    "parse_ranges",
    "search_space",
    "tune",
]


@dataclass(frozen=True)
class TuneResult:
    """What :func:`tune` found: ``trials`` finished in the study (``ran`` now), the
    ``best`` gains (``controller.*`` keys, per axis) and their tuning :class:`Score`,
    the defaults' tuning score, both validated on fresh samples, the report folder."""

    folder: Path
    trials: int
    ran: int
    best_gains: dict[str, Any]
    best: Score
    defaults: Score
    validation_best: Score
    validation_defaults: Score
    report: Path


def default_gains(
    controller: str | type, campaign: Campaign, space: Sequence[Param]
) -> dict[str, Any]:
    """The gains a trial 0 runs: the campaign scenario's (with its ``set`` fields) for
    a native controller; the constructor's keyword defaults for a Python class (the
    range's middle — geometric for a log scale — where it has none)."""
    out: dict[str, Any] = {}
    arm: dict[str, Any] = {}
    if isinstance(controller, str) or any(p.gain.startswith(ARM_GAIN_PREFIX) for p in space):
        # The arm gains in force (``arm.controller.*``): the scenario's, with ``set``.
        scenario = uamkit.load_scenario(campaign.scenario).with_overrides(
            controller if isinstance(controller, str) else None, list(campaign.settings)
        )
        arm = arm_gains(scenario)
    if isinstance(controller, str):
        table = tomllib.loads(uamkit.NativeController(controller, scenario).config_toml())
        gains = {**table["controller"], **arm}
        for p in space:
            value = gains[p.gain]
            out[p.name] = value[int(p.name[-2])] if p.name != p.gain else value
        return out
    params = inspect.signature(controller).parameters
    for p in space:
        if p.gain in arm:
            out[p.name] = arm[p.gain]
            continue
        d: Any = params[p.name].default if p.name in params else inspect.Parameter.empty
        if d is inspect.Parameter.empty:
            d = math.sqrt(p.low * p.high) if p.scale == "log" else 0.5 * (p.low + p.high)
        out[p.name] = float(d)
    return out


def _controller_id(controller: str | type) -> str:
    if isinstance(controller, str):
        return controller
    return f"{controller.__module__}.{controller.__qualname__}"


def _objective_doc(tune_table: Mapping[str, Any] | None, objective: Any) -> Objective:
    if objective is not None:
        return parse_objective(objective)
    return parse_objective(tune_table)


def _campaign_tune_table(campaign: Any) -> Mapping[str, Any] | None:
    """The ``[tune]`` table of a campaign file (the campaign parser does not know it)."""
    table: Any = None
    if isinstance(campaign, Mapping):
        table = campaign.get("tune")
    elif isinstance(campaign, str | os.PathLike) and campaign_file(campaign).is_file():
        text = campaign_file(campaign).read_text(encoding="utf-8")
        table = tomllib.loads(text).get("tune")  # a shipped campaign's, too
    if table is not None and not isinstance(table, Mapping):
        raise TuneError(f"invalid value for `tune`: {table!r} (expected a table)")
    return table


def _strip_tune(campaign: Any) -> Any:
    if isinstance(campaign, Mapping) and "tune" in campaign:
        return {k: v for k, v in campaign.items() if k != "tune"}
    if isinstance(campaign, str | os.PathLike) and campaign_file(campaign).is_file():
        path = campaign_file(campaign)
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        if "tune" in doc:
            from uamkit.study import parse

            return parse({k: v for k, v in doc.items() if k != "tune"}, base=path.parent)
    return campaign


def tune(
    controller: str | type,
    *,
    out: str | os.PathLike[str],
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str] | None = None,
    scenario: str | os.PathLike[str] | None = None,
    trials: int = 50,
    samples: int | None = None,
    validate: int | None = None,
    seed: int = 0,
    sampler: str = "tpe",
    gains: Iterable[str] | None = None,
    ranges: Mapping[str, Any] | None = None,
    objective: Objective | Mapping[str, Any] | None = None,
    parallel: int = 1,
    resume: bool = False,
    backend: str = "local",
    scheduler: str | None = None,
    client: Any = None,
    workers: int | None = None,
    chunk_size: int | None = None,
    progress: bool = False,
) -> TuneResult:
    """Tunes ``controller`` (a native controller's name or a Python controller class with
    ``tunable``) on ``campaign`` (file, shipped name or dict; its ``[tune]`` table sets
    the objective) or on one ``scenario``, and writes ``out`` (``docs/tuning.md``).

    ``trials``: finished trials wanted in the study (trial 0 runs the defaults);
    ``samples`` (K, default 16 for a campaign, 1 for a scenario) drawn once with ``seed``;
    ``validate`` (K', default ``samples``) fresh samples with ``seed + 1``; ``sampler``
    ``"tpe"`` or ``"cmaes"`` (seeded with ``seed``); ``gains`` the gain names to tune
    (default: those tuned by default) and ``ranges`` their ranges
    (``{"k_x": (1.0, 50.0, "log")}``); ``objective`` replaces the ``[tune]`` table;
    ``parallel`` trials per batch (one campaign run; all its runs in parallel);
    ``backend`` ``"local"`` (``workers`` rayon threads) or ``"dask"`` (``client``,
    ``scheduler`` or a ``LocalCluster``), ``chunk_size`` samples per task; ``resume``
    continues the study in ``out``. Raises :class:`TuneError` (bad input).
    """
    bad = limits.outside(
        {
            "trials": trials,
            "parallel": parallel,
            "samples": samples,
            "validate": validate,
            "workers": workers,
            "chunk_size": chunk_size,
        }
    )
    if bad is not None:  # before anything is drawn, created or started
        name, value, expected = bad
        raise TuneError(f"invalid value for `{name}`: {value!r} (expected {expected})")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise TuneError(f"invalid value for `seed`: {seed!r} (expected an integer >= 0)")
    if sampler not in SAMPLERS:
        raise TuneError(f"invalid value for `sampler`: {sampler!r} (expected one of tpe, cmaes)")
    problem = backend_problem(backend, scheduler, client)
    if problem is not None:
        raise TuneError(problem)
    obj = _objective_doc(_campaign_tune_table(campaign), objective)
    base = base_campaign(_strip_tune(campaign) if campaign is not None else None, scenario)
    arm = arm_controller(
        uamkit.load_scenario(base.scenario).with_overrides(None, list(base.settings))
    )
    space = search_space(controller, gains, ranges, arm)
    _check_not_varied(space, base)
    ctype = controller if isinstance(controller, str) else base_scenario_type(base)
    k = samples if samples is not None else (16 if base.vary else 1)
    k_val = validate if validate is not None else k
    tuning_set = sample_set(base, k, seed, ctype)
    validation_set = sample_set(base, k_val, seed + 1, ctype)
    defaults = default_gains(controller, base, space)
    identity = base.to_doc()
    identity.pop("controllers", None)
    for key in ("samples", "chunk_size", "name", "description", "success", "report"):
        identity.pop(key, None)
    config: dict[str, Any] = {
        "kind": "tune",
        "controller": _controller_id(controller),
        "campaign": hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest(),
        "objective": obj.to_doc(),
        "space": [p.to_doc() for p in space],
        "samples": k,
        "validate": k_val,
        "seed": seed,
        "sampler": sampler,
        "parallel": parallel,
    }
    with contextlib.ExitStack() as stack:
        if backend == "dask":
            client = stack.enter_context(dask_client(scheduler, client, workers))
            workers = 1
        stack.enter_context(writer_lock(out))  # one writer per folder (uamkit.output)
        folder = open_folder(out, config, resume)
        study = open_study(folder, sampler, seed)

        def run(sset: Any, gain_sets: Sequence[Mapping[str, Any]]) -> list[Score]:
            cols = evaluate(
                sset, controller, gain_sets, client=client, workers=workers,
                chunk_size=chunk_size, tag=config["campaign"][:12],
            )  # fmt: skip
            return [obj.evaluate(c) for c in cols]

        def trial_eval(
            gain_sets: Sequence[Mapping[str, Any]],
        ) -> list[tuple[float, dict[str, Any]]]:
            return [
                (s.value, {"failed": s.failed, "metric_mean": s.metric_mean})
                for s in run(tuning_set, gain_sets)
            ]

        before = len(complete_trials(study))
        with progress_bar(
            trials, f"tune {config['controller']}", "trial", progress, initial=min(before, trials)
        ) as bar:

            def told(batch: int) -> None:  # the batch is in the journal: record it
                record_finished(folder, len(complete_trials(study)))
                bar.update(batch)

            ran = run_trials(study, space, defaults, trials, parallel, trial_eval, told)
        done = complete_trials(study)
        best_trial = min(done, key=lambda t: (t.value, t.number))
        default_trial = next(t for t in done if t.user_attrs.get("defaults"))
        best = gains_of(best_trial.params, space)
        validated = run(validation_set, [defaults, best])

        def score_of(t: Any) -> Score:
            return Score(t.value, int(t.user_attrs["failed"]), k, t.user_attrs["metric_mean"])

        header = (
            f"uamkit tune {config['controller']}: trial #{best_trial.number} of {len(done)}, "
            f"{obj.describe()} = {best_trial.value:.6g} on {k} samples "
            f"(defaults {default_trial.value:.6g}); validation on {k_val} fresh samples: "
            f"{validated[1].value:.6g} (defaults {validated[0].value:.6g})"
        )
        fragment = best_toml(controller, best, space, header, arm)
        doc = {
            "controller": config["controller"],
            "campaign": str(base.name),
            "sampler": sampler,
            "seed": seed,
            "trials": len(done),
            "objective": obj.to_doc(),
            "space": config["space"],
            "best_trial": best_trial.number,
            "best_gains": grouped(best, space),
            "default_gains": grouped(defaults, space),
            "best_toml": fragment,
            "tuning": {
                "samples": k,
                "seed": seed,
                "defaults": _score_doc(score_of(default_trial)),
                "best": _score_doc(score_of(best_trial)),
            },
            "validation": {
                "samples": k_val,
                "seed": seed + 1,
                "defaults": _score_doc(validated[0]),
                "best": _score_doc(validated[1]),
            },
            "importance": importances(study, seed),
        }
        rows = [
            {"trial": t.number, "value": repr(t.value), "failed": t.user_attrs["failed"],
             **{p: repr(v) for p, v in t.params.items()}}
            for t in done
        ]  # fmt: skip
        report = write_report(folder, doc, rows)
    return TuneResult(
        folder=folder,
        trials=len(done),
        ran=ran,
        best_gains=best,
        best=score_of(best_trial),
        defaults=score_of(default_trial),
        validation_best=validated[1],
        validation_defaults=validated[0],
        report=report,
    )


def _check_not_varied(space: Sequence[Param], campaign: Campaign) -> None:
    """A tuned gain is not a field the campaign varies (its scenario key,
    ``controller.NAME`` or ``arm.controller.NAME``): each trial sets it."""
    for p in space:
        if gain_key(p.name) in campaign.keys:
            raise TuneError(
                f"gain `{p.name}` is varied by the campaign (vary.{gain_key(p.name)}): "
                "tune it or vary it, not both"
            )


def _score_doc(s: Score) -> dict[str, Any]:
    return {
        "value": s.value if math.isfinite(s.value) else None,
        "failed": s.failed,
        "samples": s.samples,
        "metric_mean": s.metric_mean if math.isfinite(s.metric_mean) else None,
    }


def base_scenario_type(campaign: Campaign) -> str:
    """The controller type of the campaign's scenario (a Python class runs in its place)."""
    return str(uamkit.load_scenario(campaign.scenario).controller)


class _CallableModule(types.ModuleType):
    """``uamkit.tune(...)`` calls :func:`tune` (the module stays a module)."""

    def __call__(self, controller: str | type, **kwargs: Any) -> TuneResult:
        return tune(controller, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
