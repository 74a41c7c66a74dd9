"""The scenario a command names (``SCENARIO``, ``--controller``, ``--set KEY=VALUE``) and
its simulation, with their errors as CLI errors (``run``, ``animate``)."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path

import uamkit
from uamkit.cli.common import EXIT_FAILURE, CliError, _one_line
from uamkit.cli.options import Arg, arg


def scenario_arguments(target: str = "scenario", metavar: str = "SCENARIO") -> tuple[Arg, ...]:
    """The arguments that name a scenario: the positional ``target``, ``--controller NAME``
    and the repeatable ``--set KEY=VALUE`` (their help: each command's texts)."""
    return (
        arg(target, metavar=metavar),
        arg("--controller", metavar="NAME"),
        arg("--set", metavar="KEY=VALUE", action="append", default=[]),
    )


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


def scenario_from_args(args: argparse.Namespace) -> uamkit.Scenario:
    """SCENARIO, then ``--controller`` and every ``--set`` by the one override rule: the
    scenario file's own controller type keeps its gains (errors exit 2)."""
    controller = args.controller
    if controller is not None and not controller.strip():
        known = ", ".join(uamkit.controllers())
        raise CliError(f"--controller: the name is empty (known: {known})")
    return apply_settings(load_scenario_arg(args.scenario), args.set, controller)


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
