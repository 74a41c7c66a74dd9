"""``uamkit run SCENARIO [--controller NAME] [--set KEY=VALUE ...] [--out DIR]``: one
simulation, its summary table, and with ``--out`` a run folder (``log.csv``,
``summary.json``, ``scenario.toml``, the figures; a diverged run keeps its partial log,
marked diverged, and exits 1)."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import uamkit
from uamkit.cli import options
from uamkit.cli.common import (
    EXIT_FAILURE,
    EXIT_OK,
    CliError,
    Texts,
    _progress_enabled,
    _writing,
    jsonable,
    prepare_result_dir,
)
from uamkit.cli.scenario_args import (
    _simulate,
    _simulate_or_partial,
    scenario_arguments,
    scenario_from_args,
)
from uamkit.output import staged_folder, write_atomic
from uamkit.progress import progress_bar
from uamkit.runs.metrics import METRIC_UNITS

TEXTS = Texts(
    help="simulate one scenario and print its summary",
    description="Simulate one scenario and print its summary (RMSE in m and rad, settling "
    "times in s, efforts in N and N·m).",
    args={
        "scenario": "a shipped scenario name (see 'uamkit scenarios') or a .toml path",
        "--controller": "controller type (e.g. proposed, baseline); default: the scenario's",
        "--set": "override a scenario field by dotted key with a TOML value, e.g. --set "
        "plant.body_mass=2.0 (repeatable)",
        "--out": "write log.csv, summary.json, scenario.toml and figures into DIR",
    },
)

#: Units of the summary metrics (SPEC §6), for the printed table.
_UNITS: dict[str, str] = METRIC_UNITS


#: The arguments of ``uamkit run``, in the order ``--help`` lists them.
ARGUMENTS = (
    *scenario_arguments(),
    options.arg("--out", metavar="DIR", type=Path),
    options.PROGRESS,
)


def add_parser(sub: Any) -> None:
    options.add_command(sub, "run", TEXTS, ARGUMENTS, _cmd_run)


def _cells(value: Any) -> list[str]:
    if value is None:
        return ["—"]
    if isinstance(value, str | bool | int):
        return [str(value)]
    try:
        items = [float(v) for v in value]
    except TypeError:
        return [f"{float(value):.6g}"]
    return [f"{v:.6g}" for v in items]


def format_summary(summary: Mapping[str, Any], *, title: str = "") -> str:
    """A plain-text table of a run's summary: one value a line, each axis of a vector
    metric on its own line under the one component naming (``position_rmse_x``,
    ``attitude_rmse_phi``; see :func:`uamkit.sweep.metric_columns`); times that never
    settled (``None``) show as ``—``.
    """
    from uamkit.sweep import metric_columns

    rows: list[tuple[str, str]] = []
    for key, value in summary.items():
        cells = _cells(value)
        names = metric_columns(key) if len(cells) > 1 else [key]
        if len(names) != len(cells):
            names = [f"{key}_{i}" for i in range(len(cells))]
        unit = f" ({_UNITS[key]})" if key in _UNITS else ""
        rows.extend((f"{n}{unit}", c) for n, c in zip(names, cells, strict=True))
    width = max([len(name) for name, _ in rows] + [len("metric")])
    lines = [title] if title else []
    lines.append(f"{'metric':<{width}}  {'value':>12}")
    for name, cell in rows:
        lines.append(f"{name:<{width}}  {cell:>12}")
    return "\n".join(lines)


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    out = prepare_result_dir(args.out, "run") if args.out is not None else None
    stages = 1 + (3 if out is not None else 0)
    failure: str | None = None
    with progress_bar(
        stages, f"run {scenario.name}", "step", _progress_enabled(args.progress)
    ) as bar:
        if out is None:
            result = _simulate(scenario)
        else:
            result, failure = _simulate_or_partial(scenario)
        bar.update()
        if out is not None:
            info: dict[str, Any] = {"scenario": scenario.name, "controller": result.controller}
            if failure is not None:
                info.update(status="diverged", error=failure)
            with _writing(out), staged_folder(out, kind="run", info=info) as stage:
                written = _write_run(result, stage, args.set, bar.update, failure)
    if failure is not None:
        print(
            f"wrote the partial log ({len(result.t)} rows up to the divergence): "
            f"{', '.join(p.name for p in written)} into {out} (marked diverged)"
        )
        raise CliError(failure, EXIT_FAILURE)
    summary = result.summary()
    print(
        format_summary(
            summary,
            title=f"scenario {scenario.name}, controller "
            f"{result.controller}, {len(result.t)} rows, {scenario.duration:g} s",
        )
    )
    if out is not None:
        print(f"wrote {', '.join(p.name for p in written)} into {out}")
    return EXIT_OK


def _write_run(
    result: uamkit.Result,
    out: Path,
    settings: Sequence[str],
    tick: Callable[[], object],
    failure: str | None = None,
) -> list[Path]:
    """Writes ``log.csv``, ``summary.json``, ``scenario.toml`` and the figure set into the
    (staging) folder ``out``; a diverged run (``failure``) gets no figures and its
    ``summary.json`` says ``"status": "diverged"`` with the error."""
    log = out / "log.csv"
    result.to_csv(log)
    tick()
    summary = out / "summary.json"
    doc = {
        "scenario": result.scenario.name,
        "controller": result.controller,
        "status": "complete" if failure is None else "diverged",
        "error": failure,
        "settings": list(settings),
        "rows": len(result.t),
        "summary": jsonable(result.summary()),
        "rmse": jsonable(result.rmse()),
    }
    write_atomic(summary, json.dumps(doc, indent=2) + "\n")
    toml = out / "scenario.toml"
    write_atomic(toml, result.scenario.to_toml())
    tick()
    if failure is not None:
        return [log, summary, toml]
    from uamkit import plots  # matplotlib is loaded only when figures are wanted

    figures = plots.run_figures(result, out)
    tick()
    return [log, summary, toml, *figures]
