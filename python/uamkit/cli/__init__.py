"""The ``uamkit`` command line: run scenarios, reproduce the paper, build FMUs.

``uamkit run SCENARIO [--controller NAME] [--set KEY=VALUE ...] [--out DIR]``,
``uamkit reproduce [--out DIR] [--tuned]``, ``uamkit scenarios``, ``uamkit schema [--markdown]``,
``uamkit fmu build [--fmi 2|3] [--model plant|controller|trivial|reference] [--out DIR]``,
``uamkit fmu system SCENARIO [--controller NAME] [--fmi 2|3] [--out DIR] [--run]``,
``uamkit sweep SCENARIO --vary KEY=LOW:HIGH [--vary ...] [--samples N] [--out DIR]``,
``uamkit animate RUN_DIR|SCENARIO [--out FILE.gif|FILE.mp4] [--fps N] [--speed X] [--rerun DEST]``,
``uamkit study run CAMPAIGN --out DIR [--backend local|dask] [--scheduler ADDR] [--resume]``,
``uamkit study report DIR [--animate-worst]``, ``uamkit study list``,
``uamkit tune CONTROLLER --campaign FILE|NAME|--scenario SCENARIO --trials N --out DIR``.

Errors are one line on stderr, ``uamkit: error: <message>``; the exit status is 0 on
success, 2 for bad usage or input (unknown scenario, bad ``--set``, ``--workers 0``, an
unusable output folder), 1 when the simulation fails (divergence, controller failure,
an FMU build) or writing fails (full disk, permission), 130 after Ctrl-C (SIGINT,
``uamkit: interrupted``) and 143 after SIGTERM (``uamkit: terminated``). Results are
written through :mod:`uamkit.output`: an interrupted or failed command leaves the
previous result folder as it was and no partial files. Progress bars go to stderr, and
only when stderr is a terminal, unless ``--progress`` or ``--no-progress`` says otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import json
import os
import signal
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import Any, NoReturn

from tqdm import tqdm

import uamkit
from uamkit.output import OutputFolderError, check_replaceable, staged_folder, write_atomic
from uamkit.schema_docs import render as render_scenario_docs
from uamkit.study.metrics import METRIC_UNITS

__all__ = ["CliError", "Terminated", "format_summary", "main", "prepare_out_dir"]

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2
#: Exit status after Ctrl-C (SIGINT): 128 + 2.
EXIT_INTERRUPTED = 130
#: Exit status after SIGTERM: 128 + 15.
EXIT_TERMINATED = 143


class Terminated(KeyboardInterrupt):
    """Raised by the CLI's SIGTERM handler: handled like Ctrl-C (every native run stops
    within milliseconds, staged output is removed), then exit 143."""


#: Units of the summary metrics (SPEC §6), for the printed table.
_UNITS: dict[str, str] = METRIC_UNITS


class CliError(Exception):
    """A failure reported as ``uamkit: error: <message>`` with exit ``status``."""

    def __init__(self, message: str, status: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.status = status


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, ``uamkit: error: …``, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"uamkit: error: {message} (see '{self.prog} --help')\n")


def jsonable(value: Any) -> Any:
    """:func:`uamkit.reproduce.jsonable`, imported when needed (it loads matplotlib, which
    would slow every command's start)."""
    from uamkit.reproduce import jsonable as convert

    return convert(value)


def _one_line(message: object) -> str:
    return " ".join(str(message).split())


def _version() -> str:
    return str(getattr(uamkit, "__version__", "unknown"))


# --- helpers ----------------------------------------------------------------------


def prepare_out_dir(path: str | Path) -> Path:
    """Creates the output folder ``path`` if needed and checks that it is writable.

    Called before any simulation runs. Raises :class:`CliError` (exit 2) when the path
    is a file, cannot be created (e.g. it lies under a regular file) or is read-only.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise CliError(f"output folder '{out}' exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(f"cannot create output folder '{out}': {exc.strerror or exc}") from exc
    try:
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise CliError(f"output folder '{out}' is not writable: {exc.strerror or exc}") from exc
    return out


def prepare_result_dir(path: str | Path, kind: str = "run") -> Path:
    """Checks, before anything runs, that ``path`` can become a result folder of ``kind``
    (see :func:`uamkit.output.check_replaceable`: never a folder of another kind) and
    that its parent can be written; returns it. Nothing is created but the parent.
    Errors are :class:`CliError` (exit 2)."""
    try:
        out = check_replaceable(path, kind)
    except OutputFolderError as exc:
        raise CliError(_one_line(exc)) from exc
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CliError(
            f"cannot create output folder '{path}': {exc.strerror or exc} ('{parent}')"
        ) from exc
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        raise CliError(
            f"output folder '{path}': cannot write into '{parent}': {exc.strerror or exc}"
        ) from exc
    return out


@contextlib.contextmanager
def _writing(what: str | Path) -> Iterator[None]:
    """A failed write (full disk, permission, a file-size limit) as one line, exit 1;
    the previous result is intact (the writers stage everything)."""
    try:
        yield
    except OutputFolderError as exc:
        raise CliError(_one_line(exc)) from exc
    except OSError as exc:
        reason = exc.strerror or _one_line(exc)
        raise CliError(
            f"writing '{what}' failed: {reason}; nothing was written and any previous "
            "result there is intact",
            EXIT_FAILURE,
        ) from exc


def _progress_enabled(flag: bool | None) -> bool:
    """``--progress``/``--no-progress`` if given, else whether stderr is a terminal."""
    if flag is not None:
        return flag
    return sys.stderr.isatty()


def _known_scenarios() -> list[str]:
    return list(uamkit.scenarios())


def _looks_like_path(text: str) -> bool:
    return text.endswith(".toml") or os.sep in text or (os.altsep or os.sep) in text


def load_scenario_arg(text: str) -> uamkit.Scenario:
    """The scenario named by ``text``: a shipped name or a TOML path (exit 2 if neither)."""
    known = _known_scenarios()
    if text not in known:
        if not _looks_like_path(text) and not Path(text).exists():
            raise CliError(
                f"unknown scenario '{text}' (known: {', '.join(known)}; or a .toml path)"
            )
        if not Path(text).is_file():
            raise CliError(f"scenario file '{text}' not found")
    try:
        return uamkit.load_scenario(text)
    except uamkit.UamkitError as exc:
        raise CliError(f"scenario '{text}': {_one_line(exc)}") from exc


def split_setting(item: str) -> tuple[str, str]:
    """``KEY=VALUE`` → ``(KEY, VALUE)``; the key is a dotted scenario path (exit 2 if bad)."""
    if "\n" in item or "\r" in item:
        shown = item.splitlines()[0] if item.splitlines() else ""
        raise CliError(
            f"--set {shown}...: the setting holds a line break; give one KEY=VALUE per --set"
        )
    key, sep, value = item.partition("=")
    key = key.strip()
    if not sep:
        raise CliError(f"--set {key}: expected KEY=VALUE, e.g. plant.body_mass=2.0 (no '=')")
    if not key:
        raise CliError(f"--set {item}: the key before '=' is empty")
    if not value.strip():
        raise CliError(f"--set {key}: the value after '=' is empty")
    return key, value.strip()


def _blame(message: str, pairs: Sequence[tuple[str, str]], controller: str | None) -> str:
    """The flag an override error is about: the first ``--set`` whose key (or a leading
    part of it) the message names, else ``--controller``, else ``--set``."""
    for key, value in pairs:
        parts = key.split(".")
        if any(".".join(parts[: i + 1]) in message for i in range(len(parts))):
            return f"--set {key}={value}"
    if controller:
        return f"--controller {controller}"
    return "--set"


def apply_settings(
    scenario: uamkit.Scenario, items: Sequence[str], controller: str | None = None
) -> uamkit.Scenario:
    """``--controller`` and every ``--set KEY=VALUE`` by the one override rule (the type
    first, then every setting, then one validation; order never matters). The error
    names the flag and the key (exit 2)."""
    pairs = [split_setting(item) for item in items]
    try:
        return scenario.with_overrides(controller, pairs)
    except uamkit.UamkitError as exc:
        msg = _one_line(exc)
        raise CliError(f"{_blame(msg, pairs, controller)}: {msg}") from exc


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


# --- subcommands ------------------------------------------------------------------


def scenario_from_args(args: argparse.Namespace) -> uamkit.Scenario:
    """SCENARIO, then ``--controller`` and every ``--set`` by the one override rule: the
    scenario file's own controller type keeps its gains (errors exit 2)."""
    controller = args.controller
    if controller is not None and not controller.strip():
        known = ", ".join(uamkit.controllers())
        raise CliError(f"--controller: the name is empty (known: {known})")
    return apply_settings(load_scenario_arg(args.scenario), args.set, controller)


def _cmd_run(args: argparse.Namespace) -> int:
    scenario = scenario_from_args(args)
    out = prepare_result_dir(args.out, "run") if args.out is not None else None
    stages = 1 + (3 if out is not None else 0)
    failure: str | None = None
    with tqdm(
        total=stages,
        desc=f"run {scenario.name}",
        unit="step",
        file=sys.stderr,
        disable=not _progress_enabled(args.progress),
        leave=False,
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


def _simulate(scenario: uamkit.Scenario) -> uamkit.Result:
    """Runs one scenario; a divergence or a controller failure is exit status 1."""
    try:
        return uamkit.simulate(scenario)
    except (uamkit.DivergenceError, uamkit.ControllerError) as exc:
        raise CliError(f"simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    except uamkit.ScenarioError as exc:
        raise CliError(_one_line(exc)) from exc
    except uamkit.UamkitError as exc:
        raise CliError(f"simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc


def _simulate_or_partial(scenario: uamkit.Scenario) -> tuple[uamkit.Result, str | None]:
    """:func:`_simulate`, but a diverged run gives its partial log and the error line."""
    try:
        return _simulate(scenario), None
    except CliError as exc:
        cause = exc.__cause__
        if isinstance(cause, uamkit.DivergenceError) and isinstance(cause.result, uamkit.Result):
            return cause.result, str(exc)
        raise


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


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from uamkit.reproduce import reproduce

    _check_counts(args, ("tuned_trials", "tuned_samples"))
    tuned = None
    if args.tuned:
        n, k = args.tuned_trials, args.tuned_samples
        tuned = {"trials": n, "samples": k, "validate": k}
    out = prepare_result_dir(args.out, "reproduce")
    try:
        with _writing(out):
            folder = reproduce(
                out, progress=_progress_enabled(args.progress), workers=args.workers, tuned=tuned
            )
    except (uamkit.DivergenceError, uamkit.ControllerError) as exc:
        raise CliError(f"simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    report = Path(folder) / "report.md"
    doc = json.loads((Path(folder) / "results.json").read_text(encoding="utf-8"))
    print(_claims_text(doc))
    if args.tuned:
        _reproduce_tuned(args, Path(folder))
    print(f"wrote figures, results.json and {report}")
    return EXIT_OK


def _reproduce_tuned(args: argparse.Namespace, folder: Path) -> None:
    """Prints the tuned section's numbers (``uamkit reproduce --tuned``, docs/tuning.md)."""
    doc = json.loads((folder / "tuned.json").read_text(encoding="utf-8"))
    for c, v in doc["controllers"].items():
        print(
            f"tuned {c}: objective {v['tuning']['best']:.4g} (paper gains "
            f"{v['tuning']['defaults']:.4g}); validation {v['validation']['best']:.4g} "
            f"(paper gains {v['validation']['defaults']:.4g})"
        )


def _parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` → ``(width, height)`` in pixels (exit 2 if malformed)."""
    from uamkit.animate import SIZE_RANGE

    w, sep, h = text.lower().partition("x")
    if not (sep and w.strip().isdigit() and h.strip().isdigit()):
        lo, hi = SIZE_RANGE
        raise CliError(
            f"--size must be WIDTHxHEIGHT with each in [{lo}, {hi}] pixels, got '{text}'"
        )
    return int(w), int(h)


def _animate_target(args: argparse.Namespace) -> uamkit.Result:
    """The run to animate: a run folder's log (nothing simulated) or a scenario, run now."""
    from uamkit.animate import AnimationError, load_run

    target = args.target
    if Path(target).is_dir():
        if args.controller or args.set:
            raise CliError(
                f"--controller and --set apply to a SCENARIO, not to the run folder '{target}'"
            )
        try:
            return load_run(target)
        except AnimationError as exc:
            raise CliError(_one_line(exc)) from exc
    if not target.endswith(".toml") and target not in _known_scenarios():
        if _looks_like_path(target):
            raise CliError(f"run folder '{target}' not found")
    args.scenario = target
    return _simulate(scenario_from_args(args))


def _cmd_animate(args: argparse.Namespace) -> int:
    from uamkit.animate import AnimationError, Options, check_output, render

    opts = Options(
        fps=args.fps,
        speed=args.speed,
        size=_parse_size(args.size),
        camera=args.camera,
        span=args.span,
    )
    try:
        opts.check(prefix="--")
        if args.out is None and args.rerun is None:
            raise CliError("animate needs --out FILE.gif|FILE.mp4 and/or --rerun FILE.rrd|viewer")
        if args.out is not None:
            check_output(
                args.out,
                opts.size,
                fps=opts.fps,
                field="--out",
                size_field="--size",
                fps_field="--fps",
            )
            prepare_out_dir(args.out.parent if str(args.out.parent) else Path("."))
        if args.rerun is not None:
            from uamkit.viewer import check_destination

            check_destination(args.rerun, field="--rerun")
    except AnimationError as exc:
        raise CliError(_one_line(exc)) from exc
    result = _animate_target(args)
    progress = _progress_enabled(args.progress)
    if args.out is not None:
        try:
            path = render(result, args.out, opts, progress=progress)
        except AnimationError as exc:
            raise CliError(_one_line(exc)) from exc
        except (OSError, RuntimeError) as exc:
            raise CliError(f"rendering {args.out} failed: {_one_line(exc)}", EXIT_FAILURE) from exc
        print(f"wrote {path} ({args.size}, {args.fps} fps, speed x{args.speed:g})")
    if args.rerun is not None:
        from uamkit.viewer import log_run

        try:
            where = log_run(result, args.rerun)
        except (OSError, RuntimeError, ConnectionError) as exc:
            raise CliError(f"--rerun {args.rerun}: {_one_line(exc)}", EXIT_FAILURE) from exc
        print(f"logged the run to {where}")
    return EXIT_OK


def _secs(value: float | None) -> str:
    return "never" if value is None else f"{value:.4g} s"


def _verdict(holds: bool | None) -> str:
    return {True: "holds", False: "does NOT hold", None: "undecided"}[holds]


def _claims_text(doc: Mapping[str, Any]) -> str:
    """One line per checked claim of a ``results.json`` document."""
    lines = []
    for t in doc["tables"]:
        fails = t["claim_ours"]["failing_axes"]
        extra = f" (fails on {', '.join(fails)})" if fails else ""
        lines.append(
            f"Table {t['table']} ({t['scenario']}): {t['claim']}: "
            f"{_verdict(t['claim_ours']['holds'])}{extra}"
        )
    for t in doc.get("robustness", {}).get("tables", []):
        failing = [r["label"] for r in t["variants"] if not r["holds"]]
        extra = f" (fails: {'; '.join(failing)})" if failing else ""
        lines.append(
            f"Table {t['table']} under variations: holds in {t['holds_in']} of {t['of']}{extra}"
        )
    for scen, c in doc["estimate_claims"].items():
        lines.append(
            f"Fig. 5 ({scen}): proposed estimate settles first: "
            f"{_verdict(c['holds'])} (settling: proposed {_secs(c['proposed'])}, "
            f"baseline {_secs(c['baseline'])})"
        )
    lines.append('The baseline "[23]" is our reconstruction (SPEC §5b).')
    return "\n".join(lines)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from uamkit.sweep import parse_vary, sweep

    scenario = scenario_from_args(args)
    if not args.vary:
        raise CliError("sweep needs at least one --vary KEY=LOW:HIGH (or KEY=A,B,C)")
    try:
        vary = dict(parse_vary(item) for item in args.vary)
    except ValueError as exc:
        raise CliError(str(exc)) from exc
    out = prepare_result_dir(args.out, "sweep") if args.out is not None else None
    try:
        result = sweep(
            scenario,
            vary,
            args.samples,
            seed=args.seed,
            workers=args.workers,
            progress=_progress_enabled(args.progress),
        )
    except uamkit.ScenarioError as exc:
        raise CliError(f"--vary: {_one_line(exc)}") from exc
    stats = result.stats()
    print(
        f"sweep of {scenario.name}, controller {result.controller}: {len(result)} samples "
        f"(seed {args.seed}), {result.failed} failed; varied: {', '.join(vary)}"
    )
    print(f"{'metric':<26}{'mean':>14}{'p95':>14}{'max':>14}")
    for name, st in stats.items():
        print(f"{name:<26}{st['mean']:>14.6g}{st['p95']:>14.6g}{st['max']:>14.6g}")
    if out is not None:
        doc = {
            "scenario": scenario.name,
            "controller": result.controller,
            "samples": len(result),
            "seed": args.seed,
            "vary": {k: list(v) for k, v in vary.items()},
            "failed": result.failed,
            "stats": stats,
            "settings": list(args.set),
        }
        info = {"scenario": scenario.name, "samples": len(result), "failed": result.failed}
        with _writing(out), staged_folder(out, kind="sweep", info=info) as stage:
            result.to_csv(stage / "sweep.csv")
            write_atomic(stage / "sweep.json", json.dumps(jsonable(doc), indent=2) + "\n")
            write_atomic(stage / "scenario.toml", scenario.to_toml())
        print(f"wrote sweep.csv, sweep.json, scenario.toml into {out}")
    return EXIT_OK


def _study_error(exc: BaseException) -> CliError:
    """A campaign error as a CLI error: bad input (the campaign, the folder, the
    scheduler address) exits 2, a failure while running exits 1."""
    from uamkit.output import OutputFolderError
    from uamkit.study import CampaignError, StudyRunError

    if isinstance(exc, StudyRunError):
        return CliError(_one_line(exc), EXIT_USAGE if exc.usage else EXIT_FAILURE)
    if isinstance(exc, CampaignError | OutputFolderError | uamkit.ScenarioError):
        return CliError(_one_line(exc))
    if isinstance(exc, OSError):
        return CliError(
            f"writing the campaign failed: {exc.strerror or exc}; the finished chunks are "
            "kept (continue with --resume)",
            EXIT_FAILURE,
        )
    return CliError(_one_line(exc), EXIT_FAILURE)


def _check_counts(args: argparse.Namespace, flags: Sequence[str]) -> None:
    """Every count option given (``--workers``, ``--samples``, …) inside its bound of
    :mod:`uamkit.limits`, before anything is created or started (exit 2)."""
    from uamkit import limits

    bounds = {
        "workers": limits.WORKERS, "threads": limits.THREADS, "chunk_size": limits.CHUNK_SIZE,
        "samples": limits.SAMPLES, "validate": limits.SAMPLES, "trials": limits.TRIALS,
        "parallel": limits.PARALLEL, "tuned_trials": limits.TRIALS,
        "tuned_samples": limits.SAMPLES,
    }  # fmt: skip
    for flag in flags:
        value = getattr(args, flag)
        expected = None if value is None else bounds[flag].expected(value)
        if expected is not None:
            raise CliError(f"--{flag.replace('_', '-')} must be {expected}, got {value}")


def _check_scheduler(args: argparse.Namespace) -> None:
    """``--scheduler`` only with ``--backend dask`` (``study run``, ``tune``)."""
    if args.scheduler is not None and args.backend != "dask":
        raise CliError("--scheduler needs --backend dask")


def _cmd_study_run(args: argparse.Namespace) -> int:
    from uamkit import study
    from uamkit.output import OutputFolderError

    _check_scheduler(args)
    if not args.connect_timeout > 0:
        raise CliError(f"--connect-timeout must be > 0 s, got {args.connect_timeout:g}")
    _check_counts(args, ("workers", "threads", "chunk_size", "samples"))
    try:
        summary = study.run(
            args.campaign,
            args.out,
            backend=args.backend,
            scheduler=args.scheduler,
            workers=args.workers,
            threads=args.threads,
            chunk_size=args.chunk_size,
            samples=args.samples,
            resume=args.resume,
            timeout=args.connect_timeout,
            progress=_progress_enabled(args.progress),
        )
    except (study.CampaignError, study.StudyRunError, OutputFolderError, OSError) as exc:
        raise _study_error(exc) from exc
    except uamkit.ScenarioError as exc:
        raise _study_error(exc) from exc
    skipped = f", {summary.chunks_skipped} finished before" if summary.chunks_skipped else ""
    print(
        f"campaign {args.campaign}: {summary.chunks_run} chunks run{skipped}; {summary.rows} "
        f"rows, {summary.failed} runs failed in this call; status {summary.status}; "
        f"dataset in {args.out}"
    )
    return EXIT_OK


def _cmd_study_report(args: argparse.Namespace) -> int:
    from uamkit import study
    from uamkit.output import OutputFolderError

    if not Path(args.folder).is_dir():
        raise CliError(f"campaign folder '{args.folder}' not found")
    try:
        path = study.write_report(args.folder, animate_worst=args.animate_worst)
    except (study.CampaignError, OutputFolderError) as exc:
        raise _study_error(exc) from exc
    except OSError as exc:  # the campaign is only read: its chunks are never at stake
        raise CliError(
            f"writing the report into '{args.folder}' failed: {exc.strerror or exc}; the "
            "campaign and any previous report are intact",
            EXIT_USAGE if exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS) else EXIT_FAILURE,
        ) from exc
    doc = json.loads(path.with_name("report.json").read_text(encoding="utf-8"))
    for label, c in doc["controllers"].items():
        lo, hi = c["success_ci"]
        rate = "—" if c["success_rate"] is None else f"{c['success_rate']:.3f}"
        ci = "—" if lo is None else f"[{lo:.3f}, {hi:.3f}]"
        print(f"{label}: success {c['successes']}/{c['runs']} = {rate}, 95 % CI {ci}")
    print(f"wrote {path} and its figures")
    return EXIT_OK


def _cmd_study_list(args: argparse.Namespace) -> int:
    from uamkit import study

    for name in study.builtin_campaigns():
        print(f"{name}  {study.load(name).description}".rstrip())
    return EXIT_OK


def _describe(name: str) -> str:
    try:
        return str(getattr(uamkit.load_scenario(name), "description", "") or "")
    except uamkit.UamkitError:
        return ""


def _cmd_scenarios(args: argparse.Namespace) -> int:
    names = _known_scenarios()
    width = max((len(n) for n in names), default=0)
    for name in names:
        desc = _describe(name)
        print(f"{name:<{width}}  {desc}".rstrip())
    return EXIT_OK


def _cmd_schema(args: argparse.Namespace) -> int:
    if args.markdown:
        sys.stdout.write(render_scenario_docs())
    else:
        print(uamkit._core.scenario_schema())
    return EXIT_OK


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    try:
        fmu = importlib.import_module("uamkit.fmu")  # imported only when asked for
    except ImportError as exc:
        raise CliError(f"FMU support is not available: {_one_line(exc)}", EXIT_FAILURE) from exc
    out = prepare_out_dir(args.out)
    try:
        built = fmu.build_fmu(args.fmi, args.model, out)
    except (uamkit.UamkitError, OSError, RuntimeError, ValueError) as exc:
        raise CliError(f"FMU build failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    print(f"wrote {built}" if built is not None else f"wrote the FMU into {out}")
    return EXIT_OK


# --- parser -----------------------------------------------------------------------


def _at_least(low: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer >= ``low`` (else one ``uamkit: error:`` line,
    exit 2, naming the option and the value)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {low}, got '{text}'"
            ) from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected an integer >= {low}, got {value}")
        return value

    parse.__name__ = f"integer >= {low}"
    return parse


def _count(bound_name: str) -> Callable[[str], int]:
    """An argparse ``type``: an integer inside the bound ``bound_name`` of
    :mod:`uamkit.limits` (else one ``uamkit: error:`` line, exit 2)."""
    from uamkit import limits

    bound: limits.Bound = getattr(limits, bound_name)
    at_least = _at_least(bound.lo)

    def parse(text: str) -> int:
        value = at_least(text)
        expected = bound.expected(value)
        if expected is not None:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    parse.__name__ = f"integer in [{bound.lo}, {bound.hi}]"
    return parse


def _progress_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show progress bars on stderr (default: only when stderr is a "  # pragma: no mutate
        "terminal)",  # pragma: no mutate
    )


def _add_run(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="simulate one scenario and print its summary",  # pragma: no mutate
        description="Simulate one scenario and print its summary (RMSE in m "  # pragma: no mutate
        "and rad, settling times in s, efforts in N and N·m).",  # pragma: no mutate
    )
    p.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="a shipped scenario name (see 'uamkit scenarios') or a .toml "  # pragma: no mutate
        "path",  # pragma: no mutate
    )
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="controller type (e.g. proposed, baseline); default: the "  # pragma: no mutate
        "scenario's",  # pragma: no mutate
    )
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override a scenario field by dotted key with a TOML value, "  # pragma: no mutate
        "e.g. --set plant.body_mass=2.0 (repeatable)",  # pragma: no mutate
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        help="write log.csv, summary.json, scenario.toml and figures into DIR",  # pragma: no mutate
    )
    _progress_option(p)
    p.set_defaults(handler=_cmd_run)


def _tune_controller(text: str) -> str | type:
    """A native controller's name, or ``module:Class`` (a Python class with ``tunable``)."""
    if ":" not in text:
        return text
    import importlib

    module, _, name = text.partition(":")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise CliError(f"cannot load controller class '{text}': {_one_line(exc)}") from exc
    if not isinstance(cls, type):
        raise CliError(f"'{text}' is not a class")
    return cls


def _cmd_tune(args: argparse.Namespace) -> int:
    from uamkit import tune
    from uamkit.output import OutputFolderError

    _check_scheduler(args)
    _check_counts(args, ("trials", "samples", "validate", "parallel", "workers"))
    try:
        ranges = tune.parse_ranges(args.range)
        gains = None if args.gains is None else [g for g in args.gains.split(",") if g]
        result = tune.tune(
            _tune_controller(args.controller),
            out=args.out,
            campaign=args.campaign,
            scenario=args.scenario,
            trials=args.trials,
            samples=args.samples,
            validate=args.validate,
            seed=args.seed,
            sampler=args.sampler,
            gains=gains,
            ranges=ranges,
            parallel=args.parallel,
            resume=args.resume,
            backend=args.backend,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=_progress_enabled(args.progress),
        )
    except (tune.TuneError, OutputFolderError, uamkit.ScenarioError) as exc:
        raise CliError(_one_line(exc)) from exc
    except OSError as exc:  # a full disk, a file-size limit: the journal keeps its trials
        where = f" '{exc.filename}'" if exc.filename else ""
        raise CliError(
            f"writing the tuning study{where} failed: {exc.strerror or _one_line(exc)}; the "
            f"finished trials are kept in '{args.out}' (continue with --resume)",
            EXIT_FAILURE,
        ) from exc
    except Exception as exc:
        from uamkit.study import StudyRunError

        if isinstance(exc, StudyRunError):
            raise _study_error(exc) from exc
        raise
    print(
        f"tune {args.controller}: {result.trials} trials ({result.ran} now); objective on the "
        f"tuning samples: best {result.best.value:.6g}, defaults {result.defaults.value:.6g}; "
        f"on the validation samples: best {result.validation_best.value:.6g}, defaults "
        f"{result.validation_defaults.value:.6g}; report in {result.report}"
    )
    return EXIT_OK


def _add_tune(sub: Any) -> None:
    p = sub.add_parser(
        "tune",
        help="tune a controller's gains (optuna)",  # pragma: no mutate
        description="Tune a controller's gains with optuna on a fixed set of "  # pragma: no mutate
        "campaign samples (docs/tuning.md): trial 0 runs the defaults; the "  # pragma: no mutate
        "best gains are validated on fresh samples.",  # pragma: no mutate
    )
    p.add_argument(
        "controller",
        metavar="CONTROLLER",
        help="proposed, baseline, se3, pid, or module:Class (a Python class "  # pragma: no mutate
        "with `tunable`)",  # pragma: no mutate
    )
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument(
        "--campaign",
        metavar="FILE|NAME",
        help="a campaign file or shipped name",  # pragma: no mutate
    )
    src.add_argument(
        "--scenario",
        metavar="SCENARIO",
        help="one scenario (a single sample)",  # pragma: no mutate
    )
    p.add_argument(
        "--trials",
        metavar="N",
        type=int,
        required=True,
        help="finished trials",  # pragma: no mutate
    )
    p.add_argument(
        "--samples",
        metavar="K",
        type=int,
        default=None,
        help="tuning samples (16)",  # pragma: no mutate
    )
    p.add_argument(
        "--validate",
        metavar="K2",
        type=int,
        default=None,
        help="fresh validation samples (K)",  # pragma: no mutate
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        required=True,
        help="output folder",  # pragma: no mutate
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the study in DIR",  # pragma: no mutate
    )
    p.add_argument(
        "--sampler",
        choices=("tpe", "cmaes"),
        default="tpe",
        help="default: tpe",  # pragma: no mutate
    )
    p.add_argument(
        "--seed",
        metavar="S",
        type=int,
        default=0,
        help="sampling and sampler seed",  # pragma: no mutate
    )
    p.add_argument(
        "--gains",
        metavar="A,B",
        default=None,
        help="gains to tune (default: all)",  # pragma: no mutate
    )
    p.add_argument(
        "--range",
        metavar="NAME=LOW:HIGH[:SCALE]",
        action="append",
        default=[],
        help="a gain's search range (scale log or linear); repeatable",  # pragma: no mutate
    )
    p.add_argument(
        "--parallel",
        metavar="N",
        type=int,
        default=1,
        help="trials per batch",  # pragma: no mutate
    )
    p.add_argument("--backend", choices=("local", "dask"), default="local")
    p.add_argument(
        "--scheduler",
        metavar="ADDR",
        default=None,
        help="Dask scheduler address",  # pragma: no mutate
    )
    p.add_argument(
        "--workers",
        metavar="N",
        type=int,
        default=None,
        help="rayon threads",  # pragma: no mutate
    )
    _progress_option(p)
    p.set_defaults(handler=_cmd_tune)


def _add_reproduce(sub: Any) -> None:
    p = sub.add_parser(
        "reproduce",
        help="run the paper's experiments and write the report",  # pragma: no mutate
        description="Run the paper's experiments (Tables 2-4, Figs. 2-5: "  # pragma: no mutate
        "three scenarios x proposed and baseline) and write figures, "  # pragma: no mutate
        "results.json and report.md. The baseline is our reconstruction "  # pragma: no mutate
        "(SPEC §5b).",  # pragma: no mutate
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("out"),
        help="output folder (default: out/)",  # pragma: no mutate
    )
    p.add_argument(
        "--workers",
        metavar="N",
        type=_count("WORKERS"),
        default=None,
        help="parallel simulations (default: all cores)",  # pragma: no mutate
    )
    p.add_argument(
        "--tuned",
        action="store_true",
        help="also tune both controllers with the same budget and re-run the "  # pragma: no mutate
        "experiments",  # pragma: no mutate
    )
    p.add_argument(
        "--tuned-trials",
        metavar="N",
        type=int,
        default=50,
        help="default: 50",  # pragma: no mutate
    )
    p.add_argument(
        "--tuned-samples",
        metavar="K",
        type=int,
        default=16,
        help="default: 16",  # pragma: no mutate
    )
    _progress_option(p)
    p.set_defaults(handler=_cmd_reproduce)


def _add_scenarios(sub: Any) -> None:
    p = sub.add_parser(
        "scenarios",
        help="list the shipped scenarios",  # pragma: no mutate
        description="List the shipped scenarios with their descriptions.",  # pragma: no mutate
    )
    p.set_defaults(handler=_cmd_scenarios)


def _add_schema(sub: Any) -> None:
    p = sub.add_parser(
        "schema",
        help="print the JSON Schema of a scenario",  # pragma: no mutate
        description="Print the JSON Schema (draft 2020-12) of a scenario, "  # pragma: no mutate
        "generated from the Rust configuration types; with --markdown, the "  # pragma: no mutate
        "field reference docs/scenarios.md rendered from it.",  # pragma: no mutate
    )
    p.add_argument(
        "--markdown",
        action="store_true",
        help="print the field reference (Markdown) instead of the schema",  # pragma: no mutate
    )
    p.set_defaults(handler=_cmd_schema)


def _relative(x: float, y: float) -> float:
    """``|x − y| / |y|`` (0 when equal; relative to ``|x|`` when ``y`` is 0: no 0/0)."""
    if x == y:
        return 0.0
    return float(abs(x - y) / (abs(y) or abs(x)))


def _cmd_fmu_system(args: argparse.Namespace) -> int:
    try:
        ssp = importlib.import_module("uamkit.ssp")  # imported only when asked for
    except ImportError as exc:
        raise CliError(f"SSP support is not available: {_one_line(exc)}", EXIT_FAILURE) from exc
    out = prepare_out_dir(args.out)
    try:
        path = ssp.write_system(
            args.scenario,
            out,
            controller=args.controller,
            fmi_version=args.fmi,
            enumerations=args.enumerations,
        )
    except uamkit.ScenarioError as exc:  # an unknown or malformed scenario: bad input
        raise CliError(_one_line(exc)) from exc
    except (uamkit.UamkitError, OSError, RuntimeError, ValueError) as exc:
        raise CliError(f"SSP system failed: {_one_line(exc)}", EXIT_FAILURE) from exc
    print(f"wrote {path}")
    if args.run:
        try:
            cosim = ssp.simulate_system(path).rmse()
        except Exception as exc:  # fmpy reports FMU errors as plain Exception
            raise CliError(f"co-simulation failed: {_one_line(exc)}", EXIT_FAILURE) from exc
        native = uamkit.simulate(args.scenario, args.controller).rmse()
        worst = 0.0
        for key, unit in (("position", "m"), ("attitude", "rad")):
            a, b = cosim[key], native[key]
            worst = max(worst, max(_relative(x, y) for x, y in zip(a, b, strict=True)))
            print(f"{key} RMSE, co-simulation: {' '.join(f'{x:.6e}' for x in a)} {unit}")
            print(f"{key} RMSE, native:        {' '.join(f'{y:.6e}' for y in b)} {unit}")
        print(f"largest relative difference: {worst:.3e}")
    return EXIT_OK


def _add_fmu(sub: Any) -> None:
    p = sub.add_parser(
        "fmu",
        help="FMU tools",  # pragma: no mutate
        description="FMU tools (SPEC §7).",  # pragma: no mutate
    )
    fsub = p.add_subparsers(dest="fmu_command", metavar="COMMAND", required=True)
    b = fsub.add_parser(
        "build",
        help="build an FMI Co-Simulation FMU",  # pragma: no mutate
        description="Build the plant, the controllers, the reference "  # pragma: no mutate
        "trajectories or the trivial first-order model (the benchmark's "  # pragma: no mutate
        "per-step reference) as an FMI 2.0 or 3.0 Co-Simulation FMU.",  # pragma: no mutate
    )
    b.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version (default: 2)",  # pragma: no mutate
    )
    b.add_argument(
        "--model",
        choices=("plant", "controller", "trivial", "reference"),
        default="plant",
        help="which model (default: plant)",  # pragma: no mutate
    )
    b.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("."),
        help="output folder (default: the current folder)",  # pragma: no mutate
    )
    b.set_defaults(handler=_cmd_fmu_build)
    y = fsub.add_parser(
        "system",
        help="write a scenario as an SSP system of FMUs",  # pragma: no mutate
        description="Write SCENARIO as an SSP 1.0 system, OUT/SCENARIO.ssp: "  # pragma: no mutate
        "the reference, controller and plant FMUs wired together, the "  # pragma: no mutate
        "scenario's parameters as one SSV parameter set per component, its "  # pragma: no mutate
        "stop time and step sizes. With --run, co-simulate it "  # pragma: no mutate
        "(uamkit.ssp.simulate_system: fmpy FMUs, Gauss-Seidel master) "  # pragma: no mutate
        "and print its RMSE next to the native run's.",  # pragma: no mutate
    )
    y.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="built-in scenario name or TOML path",  # pragma: no mutate
    )
    y.add_argument(
        "--controller",
        choices=("proposed", "baseline", "se3", "pid"),
        default=None,
        help="controller (default: the scenario's)",  # pragma: no mutate
    )
    y.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version (default: 2)",  # pragma: no mutate
    )
    y.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        default=Path("."),
        help="output folder (default: the current folder)",  # pragma: no mutate
    )
    y.add_argument(
        "--enumerations",
        choices=("integer", "enumeration"),
        default="integer",
        help="write enumeration parameters as ssv:Integer item values, item "  # pragma: no mutate
        "name in a comment (default), or as ssv:Enumeration item names",  # pragma: no mutate
    )
    y.add_argument(
        "--run",
        action="store_true",
        help="co-simulate the system and compare with native",  # pragma: no mutate
    )
    y.set_defaults(handler=_cmd_fmu_system)


def _add_sweep(sub: Any) -> None:
    p = sub.add_parser(
        "sweep",
        help="Monte Carlo sweep over scenario fields, run in parallel",  # pragma: no mutate
        description="Sample scenario fields (uniform ranges or value lists, "  # pragma: no mutate
        "seeded), run every sample in parallel in Rust and print mean / 95th "  # pragma: no mutate
        "percentile / max of each metric. Diverged samples are counted, not "  # pragma: no mutate
        "fatal.",  # pragma: no mutate
    )
    p.add_argument(
        "scenario",
        metavar="SCENARIO",
        help="a shipped scenario name or a .toml path",  # pragma: no mutate
    )
    p.add_argument(
        "--vary",
        metavar="KEY=LOW:HIGH",
        action="append",
        default=[],
        help="a field to sample: a uniform range LOW:HIGH or a list A,B,C "  # pragma: no mutate
        "(repeatable), e.g. --vary payload.mass=0:1.5",  # pragma: no mutate
    )
    p.add_argument(
        "--samples",
        metavar="N",
        type=_count("SAMPLES"),
        default=100,
        help="samples (default 100)",  # pragma: no mutate
    )
    p.add_argument(
        "--seed",
        metavar="S",
        type=int,
        default=0,
        help="random seed (default 0)",  # pragma: no mutate
    )
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="controller type; default: the scenario's",  # pragma: no mutate
    )
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="fixed override applied before sampling (repeatable)",  # pragma: no mutate
    )
    p.add_argument(
        "--workers",
        metavar="N",
        type=_count("WORKERS"),
        default=None,
        help="threads (default: all cores)",  # pragma: no mutate
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        help="write sweep.csv, sweep.json and scenario.toml",  # pragma: no mutate
    )
    _progress_option(p)
    p.set_defaults(handler=_cmd_sweep)


def _add_study(sub: Any) -> None:
    p = sub.add_parser(
        "study",
        help="campaigns: controllers compared on the same sampled scenarios",  # pragma: no mutate
        description="Campaigns (docs/study.md): several controllers on the "  # pragma: no mutate
        "same sampled scenarios, run in chunks into a resumable Parquet "  # pragma: no mutate
        "dataset, locally or on Dask, and a report with confidence intervals.",  # pragma: no mutate
    )
    ssub = p.add_subparsers(dest="study_command", metavar="COMMAND", required=True)
    r = ssub.add_parser(
        "run",
        help="run a campaign into a folder",  # pragma: no mutate
        description="Run a campaign (a shipped name, see 'uamkit study "  # pragma: no mutate
        "list', or a TOML file) into DIR: every finished chunk is appended "  # pragma: no mutate
        "to DIR/data/ and recorded in DIR/manifest.json; --resume continues "  # pragma: no mutate
        "a killed campaign without redoing or duplicating a finished chunk. "  # pragma: no mutate
        "Runs that diverge are rows with their error.",  # pragma: no mutate
    )
    r.add_argument(
        "campaign",
        metavar="CAMPAIGN",
        help="a shipped campaign name or a .toml path",  # pragma: no mutate
    )
    r.add_argument(
        "--out",
        metavar="DIR",
        type=Path,
        required=True,
        help="campaign folder",  # pragma: no mutate
    )
    r.add_argument(
        "--backend",
        choices=("local", "dask"),
        default="local",
        help="local: this process, rayon threads (default); dask: a "  # pragma: no mutate
        "dask.distributed cluster",  # pragma: no mutate
    )
    r.add_argument(
        "--scheduler",
        metavar="ADDR",
        help="Dask scheduler address (tcp://host:8786); default: start a "  # pragma: no mutate
        "LocalCluster",  # pragma: no mutate
    )
    r.add_argument(
        "--connect-timeout",
        metavar="S",
        type=float,
        default=10.0,
        help="how long to wait for the Dask scheduler, s (default 10)",  # pragma: no mutate
    )
    r.add_argument(
        "--workers",
        metavar="N",
        type=int,
        help="local: threads per chunk (default all cores); dask "  # pragma: no mutate
        "LocalCluster: worker processes (default 2)",  # pragma: no mutate
    )
    r.add_argument(
        "--threads",
        metavar="N",
        type=int,
        help="dask: rayon threads per chunk on a worker (default 1: one "  # pragma: no mutate
        "chunk per worker thread)",  # pragma: no mutate
    )
    r.add_argument(
        "--chunk-size",
        metavar="N",
        type=int,
        help="samples per chunk (default: the campaign's)",  # pragma: no mutate
    )
    r.add_argument(
        "--samples",
        metavar="N",
        type=int,
        help="number of samples (default: the campaign's)",  # pragma: no mutate
    )
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue the campaign already in DIR",  # pragma: no mutate
    )
    _progress_option(r)
    r.set_defaults(handler=_cmd_study_run)
    rep = ssub.add_parser(
        "report",
        help="write the report of a campaign folder",  # pragma: no mutate
        description="Write DIR/report/ (report.md, report.json, box and ECDF "  # pragma: no mutate
        "figures) from the finished chunks of a campaign folder: success "  # pragma: no mutate
        "rates with Wilson intervals, paired differences with bootstrap "  # pragma: no mutate
        "intervals, the worst samples with the command that re-runs each, a "  # pragma: no mutate
        "sensitivity table.",  # pragma: no mutate
    )
    rep.add_argument(
        "folder",
        metavar="DIR",
        help="a campaign folder ('uamkit study run --out')",  # pragma: no mutate
    )
    rep.add_argument(
        "--animate-worst",
        action="store_true",
        help="also re-simulate the worst sample and render it as "  # pragma: no mutate
        "report/worst.gif",  # pragma: no mutate
    )
    rep.set_defaults(handler=_cmd_study_report)
    ls = ssub.add_parser(
        "list",
        help="list the shipped campaigns",  # pragma: no mutate
        description="List the shipped campaigns with their descriptions.",  # pragma: no mutate
    )
    ls.set_defaults(handler=_cmd_study_list)


def _add_animate(sub: Any) -> None:
    p = sub.add_parser(
        "animate",
        help="render a run as a 3-D animation (gif/mp4) or log it to rerun",  # pragma: no mutate
        description="Render the body, rotors, arm, payload, reference path, "  # pragma: no mutate
        "flown trail, disturbance arrows and error panels of one run as a "  # pragma: no mutate
        "GIF or MP4, drawn from the logged data only (a run folder from "  # pragma: no mutate
        "'uamkit run --out DIR', or a scenario run now); and/or log it to a "  # pragma: no mutate
        "rerun .rrd file or a running rerun viewer.",  # pragma: no mutate
    )
    p.add_argument(
        "target",
        metavar="RUN_DIR|SCENARIO",
        help="a run folder (log.csv + scenario.toml) or a scenario name / "  # pragma: no mutate
        ".toml path",  # pragma: no mutate
    )
    p.add_argument(
        "--controller",
        metavar="NAME",
        help="controller type (SCENARIO only)",  # pragma: no mutate
    )
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override a scenario field (SCENARIO only, repeatable)",  # pragma: no mutate
    )
    p.add_argument(
        "--out",
        metavar="FILE",
        type=Path,
        help="output animation, .gif or .mp4",  # pragma: no mutate
    )
    p.add_argument(
        "--fps",
        metavar="N",
        type=int,
        default=10,
        help="frames per second (default 10)",  # pragma: no mutate
    )
    p.add_argument(
        "--speed",
        metavar="X",
        type=float,
        default=1.0,
        help="simulated seconds per video second (default 1 = real time)",  # pragma: no mutate
    )
    p.add_argument(
        "--size",
        metavar="WxH",
        default="800x450",
        help="frame size in pixels (default 800x450)",  # pragma: no mutate
    )
    p.add_argument(
        "--camera",
        choices=("follow", "fixed"),
        default="fixed",
        help="show the whole flight (default) or follow the body (a cube of "  # pragma: no mutate
        "half-width --span around it, in body-centred coordinates)",  # pragma: no mutate
    )
    p.add_argument(
        "--span",
        metavar="M",
        type=float,
        default=0.75,
        help="half-width of the followed view, m (default 0.75)",  # pragma: no mutate
    )
    p.add_argument(
        "--rerun",
        metavar="FILE.rrd|viewer|URL",
        help="also log the run with rerun-sdk: to a .rrd file, to a running "  # pragma: no mutate
        "viewer ('viewer' = the default local address) or to a rerun+http:// "  # pragma: no mutate
        "URL",  # pragma: no mutate
    )
    _progress_option(p)
    p.set_defaults(handler=_cmd_animate)


def build_parser() -> argparse.ArgumentParser:
    """The ``uamkit`` argument parser with all subcommands."""
    parser = _Parser(
        prog="uamkit",
        description="Simulation and control of an unmanned aerial "  # pragma: no mutate
        "manipulator (quadrotor + 3-joint arm + payload).",  # pragma: no mutate
    )
    parser.add_argument("--version", action="version", version=f"uamkit {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_run(sub)
    _add_reproduce(sub)
    _add_scenarios(sub)
    _add_schema(sub)
    _add_fmu(sub)
    _add_sweep(sub)
    _add_study(sub)
    _add_tune(sub)
    _add_animate(sub)
    return parser


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM raises :class:`Terminated` (a ``KeyboardInterrupt``) for the duration:
    native runs stop within milliseconds and staged output is removed, as for Ctrl-C.
    Only the main thread can install handlers; elsewhere this does nothing."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit status:
    0, 1 (the run or the writing failed), 2 (bad input), 130 (Ctrl-C), 143 (SIGTERM)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    handler: Callable[[argparse.Namespace], int] = args.handler
    try:
        with _sigterm_as_interrupt():
            return handler(args)
    except CliError as exc:
        print(f"uamkit: error: {_one_line(exc)}", file=sys.stderr)
        return exc.status
    except Terminated:
        print("uamkit: terminated", file=sys.stderr)
        return EXIT_TERMINATED
    except KeyboardInterrupt:
        print("uamkit: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
