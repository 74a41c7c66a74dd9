"""The search space: which gains are tuned, over which range and scale.

A native controller's gains come with tuning metadata (``uamkit._core.gain_metadata``,
defined beside the gains structs in ``rust/uamkit-control/src/tuning.rs``): unit, kind
(float, per-axis vector, switch), a documented default range and scale, and whether it
is tuned by default. A per-axis vector is searched per axis: ``lambda[0]``,
``lambda[1]``, ``lambda[2]`` (each a scenario key ``controller.lambda[0]``). A Python
controller class declares ``tunable = {"kp": (0.1, 10.0, "log"), ...}`` (floats only;
its constructor takes them as keyword arguments).

With a torque-actuated arm (SPEC §11, ``arm.actuation = "torque"``) the arm controller's
gains are tunable too, named by their scenario key: ``arm.controller.k_p``,
``arm.controller.k_d`` (``joint-pd``), ``arm.controller.omega_n``,
``arm.controller.zeta`` (``computed-torque``). Their metadata is the arm controller's
entry of the same catalogue; they are searched only when named (``gains`` or
``ranges``), beside the flight controller's gains or alone.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import uamkit
from uamkit import _core
from uamkit.runs.overrides import ARM_GAIN_PREFIX, gain_key
from uamkit.tune.errors import TuneError

__all__ = [
    "ARM_CONTROLLERS",
    "DEFAULT_ARM_CONTROLLER",
    "GainInfo",
    "Param",
    "arm_controller",
    "arm_gains",
    "gain_info",
    "parse_range",
    "parse_ranges",
    "ranges_markdown",
    "search_space",
]

SCALES = ("log", "linear")
#: The arm controller of a torque-actuated arm whose scenario names none (the core's
#: default ``[arm.controller]``; a test checks it against the core).
DEFAULT_ARM_CONTROLLER = "joint-pd"
#: The arm controllers of the catalogue (``[arm.controller] type``), whose gains are
#: tunable with a torque-actuated arm.
ARM_CONTROLLERS = ("joint-pd", "computed-torque")
#: A built-in scenario with a torque-actuated arm: the carrier on which an arm gain's
#: range is checked against the arm controller's gain rules.
_ARM_CARRIER = "hover-reach"


@dataclass(frozen=True)
class GainInfo:
    """One gain's metadata: ``kind`` is ``"float"``, ``"vector3"``, ``"switch"`` or
    ``"choice"``; ``low``/``high`` the default range (per axis), ``scale`` ``"log"`` or
    ``"linear"``; ``choices`` the options of a choice; ``default`` the gains struct's
    default (``None`` for a Python class's parameter)."""

    name: str
    unit: str
    kind: str
    low: float
    high: float
    scale: str
    tuned: bool
    choices: tuple[str, ...] = ()
    default: Any = None


@dataclass(frozen=True)
class Param:
    """One searched parameter: ``name`` is the gain, with ``[i]`` for a vector's axis
    (the optuna parameter name and the ``controller.`` override key); a switch is a
    categorical ``False``/``True``, a choice a categorical over ``choices``."""

    name: str
    gain: str
    low: float
    high: float
    scale: str
    switch: bool = False
    choices: tuple[str, ...] = ()

    def to_doc(self) -> dict[str, Any]:
        if self.choices:
            return {"name": self.name, "choices": list(self.choices)}
        return {
            "name": self.name,
            "low": self.low,
            "high": self.high,
            "scale": "switch" if self.switch else self.scale,
        }


def gain_info(controller: str | type) -> list[GainInfo]:
    """The tuning metadata of a native controller (by name) or a Python controller class
    (its ``tunable`` attribute)."""
    if isinstance(controller, str):
        if controller not in _core.controller_names():
            raise TuneError(
                f"unknown controller '{controller}' "
                f"(known: {', '.join(_core.controller_names())}, or a Python class with "
                "`tunable`)"
            )
        return _native_info(controller)
    tunable = getattr(controller, "tunable", None)
    if not isinstance(tunable, Mapping) or not tunable:
        raise TuneError(
            f"controller class {controller.__name__} declares no `tunable` parameters "
            '(expected a class attribute such as tunable = {"kp": (0.1, 10.0, "log")})'
        )
    out = []
    for name, spec in tunable.items():
        low, high, scale = _range_tuple(f"{controller.__name__}.tunable", name, spec)
        out.append(GainInfo(str(name), "", "float", low, high, scale, True))
    return out


def _native_info(controller: str, prefix: str = "") -> list[GainInfo]:
    return [
        GainInfo(**{**d, "name": prefix + d["name"], "choices": tuple(d["choices"])})
        for d in _core.gain_metadata(controller)
    ]


def arm_controller(scenario: uamkit.Scenario) -> str | None:
    """The arm controller type of ``scenario``'s torque-actuated arm (``joint-pd``,
    ``computed-torque``), ``None`` for a prescribed arm (no arm gains)."""
    arm = scenario.to_dict()["arm"]
    if arm.get("actuation", "prescribed") != "torque":
        return None
    return str(arm.get("controller", {}).get("type", DEFAULT_ARM_CONTROLLER))


def arm_gains(scenario: uamkit.Scenario) -> dict[str, Any]:
    """The arm controller gains in force in ``scenario``, by scenario key
    (``{"arm.controller.k_p": 12.8, ...}``; the defaults where the scenario names none);
    empty for a prescribed arm."""
    kind = arm_controller(scenario)
    if kind is None:
        return {}
    table = scenario.to_dict()["arm"].get("controller", {})
    return {i.name: table.get(i.name[len(ARM_GAIN_PREFIX) :], i.default) for i in arm_info(kind)}


def arm_info(kind: str) -> list[GainInfo]:
    """The tuning metadata of arm controller ``kind``, named by scenario key
    (``arm.controller.k_p``)."""
    return _native_info(kind, ARM_GAIN_PREFIX)


def _range_tuple(where: str, name: str, spec: Any) -> tuple[float, float, str]:
    ok = isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) in (2, 3)
    if not ok:
        raise TuneError(
            f"invalid range for gain `{name}` in {where}: {spec!r} "
            "(expected (low, high) or (low, high, 'log'|'linear'))"
        )
    low, high = spec[0], spec[1]
    scale = spec[2] if len(spec) == 3 else None
    return _check_range(name, low, high, scale, default_scale="linear")


def _check_range(
    name: str, low: Any, high: Any, scale: Any, default_scale: str
) -> tuple[float, float, str]:
    scale = default_scale if scale is None else scale
    text = f"{low}:{high}:{scale}"
    if scale not in SCALES:
        raise TuneError(f"invalid range for gain `{name}`: {text} (expected scale log or linear)")
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (low, high))
    if not numbers or not (math.isfinite(low) and math.isfinite(high)) or not low < high:
        raise TuneError(
            f"invalid range for gain `{name}`: {text} (expected finite numbers, low < high)"
        )
    if scale == "log" and low <= 0:
        raise TuneError(
            f"invalid range for gain `{name}`: {text} (expected 0 < low < high for a log scale)"
        )
    return float(low), float(high), str(scale)


def _known(infos: Sequence[GainInfo]) -> str:
    return ", ".join(i.name for i in infos)


def search_space(
    controller: str | type,
    gains: Iterable[str] | None = None,
    ranges: Mapping[str, Any] | None = None,
    arm: str | None = None,
) -> list[Param]:
    """The parameters searched for ``controller``: ``gains`` (names; default: every gain
    tuned by default; a switch only when named) with the default ranges, replaced by
    ``ranges`` (``{"k_x": (1.0, 50.0)}`` keeps the default scale, ``(1.0, 50.0, "log")``
    sets it; a gain in ``ranges`` is tuned). ``arm``: the scenario's arm controller
    (:func:`arm_controller`), whose gains ``arm.controller.NAME`` may be named too (after
    the flight gains; never by default). Unknown names and bad ranges raise
    :class:`TuneError`."""
    infos = gain_info(controller)
    names = [] if gains is None else list(gains)
    ranges = dict(ranges or {})
    arm_named = [n for n in [*names, *ranges] if n.startswith(ARM_GAIN_PREFIX)]
    arm_infos: list[GainInfo] = []
    if arm_named:
        if arm is None:
            raise TuneError(
                f"gain `{arm_named[0]}` is an arm controller's gain (expected a scenario "
                'with a torque-actuated arm, arm.actuation = "torque")'
            )
        arm_infos = arm_info(arm)
    by_name = {i.name: i for i in [*infos, *arm_infos]}
    if gains is None:
        chosen = [i.name for i in infos if i.tuned]
    else:
        chosen = names
    for name in [*chosen, *ranges]:
        if name not in by_name:
            if name.startswith(ARM_GAIN_PREFIX):
                raise TuneError(
                    f"unknown gain `{name}` of arm controller {arm} (known: {_known(arm_infos)})"
                )
            label = controller if isinstance(controller, str) else controller.__name__
            raise TuneError(f"unknown gain `{name}` of controller {label} (known: {_known(infos)})")
    chosen += [n for n in ranges if n not in chosen]
    if not chosen:
        raise TuneError("no gain to tune (expected at least one gain name)")
    params: list[Param] = []
    for info in [*infos, *arm_infos]:  # the structs' order, whatever the order given
        if info.name not in chosen:
            continue
        if info.kind in ("switch", "choice"):
            over = "false/true" if info.kind == "switch" else "/".join(info.choices)
            if info.name in ranges:
                raise TuneError(
                    f"invalid range for gain `{info.name}`: {ranges[info.name]!r} "
                    f"(a {info.kind} is searched over {over}; give no range)"
                )
            switch = info.kind == "switch"
            params.append(
                Param(
                    info.name, info.name, 0.0, 1.0, "linear", switch, () if switch else info.choices
                )
            )
            continue
        low, high, scale = info.low, info.high, info.scale
        if info.name in ranges:
            spec = ranges[info.name]
            if isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) == 2:
                low, high, scale = _check_range(info.name, spec[0], spec[1], None, info.scale)
            else:
                low, high, scale = _range_tuple("ranges", info.name, spec)
            if info.name.startswith(ARM_GAIN_PREFIX) and arm is not None:
                _check_accepted(arm, info, low, high, scale, arm=True)
            elif isinstance(controller, str):
                _check_accepted(controller, info, low, high, scale)
        names_ = [f"{info.name}[{k}]" for k in range(3)] if info.kind == "vector3" else [info.name]
        params += [Param(n, info.name, low, high, scale) for n in names_]
    return params


def parse_range(text: str) -> tuple[str, tuple[Any, ...]]:
    """``NAME=LOW:HIGH[:SCALE]`` (the CLI's ``--range``) → ``(name, (low, high[, scale]))``."""
    name, sep, rest = text.partition("=")
    parts = rest.split(":")
    if not sep or not name or len(parts) not in (2, 3):
        raise TuneError(f"invalid --range {text!r} (expected NAME=LOW:HIGH or NAME=LOW:HIGH:log)")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise TuneError(
            f"invalid range for gain `{name}`: {rest} (expected finite numbers, low < high)"
        ) from None
    return name, (low, high, parts[2]) if len(parts) == 3 else (low, high)


def parse_ranges(texts: Iterable[str]) -> dict[str, tuple[Any, ...]]:
    """Every ``--range`` (:func:`parse_range`), by gain; a gain given twice is refused
    (one range per gain: which one was meant?)."""
    out: dict[str, tuple[Any, ...]] = {}
    given: dict[str, str] = {}
    for text in texts:
        name, spec = parse_range(text)
        if name in out:
            raise TuneError(
                f"--range given twice for gain `{name}`: {given[name]!r} and {text!r} "
                "(expected one range per gain)"
            )
        out[name], given[name] = spec, text
    return out


def _check_accepted(
    controller: str, info: GainInfo, low: float, high: float, scale: str, arm: bool = False
) -> None:
    """Both ends of a native gain's range pass the controller's own gain rules (the
    validation of a scenario's ``[controller]`` table, as ``--set controller.K=V``; of
    its ``[arm.controller]`` table for an arm gain, ``controller`` then the arm
    controller): a trial never stops at a gain the controller refuses."""
    keys = [f"{info.name}[{k}]" for k in range(3)] if info.kind == "vector3" else [info.name]
    carrier = uamkit.load_scenario(_ARM_CARRIER if arm else "hover")
    kind: list[tuple[str, str]] = []
    if arm:
        kind = [("arm.controller.type", _core.to_toml_literal(controller))]
    for value in (low, high):
        try:
            carrier.with_overrides(
                None if arm else controller,
                kind + [(gain_key(k), _core.to_toml_literal(value)) for k in keys],
            )
        except uamkit.ScenarioError as exc:
            raise TuneError(
                f"invalid range for gain `{info.name}`: {low!r}:{high!r}:{scale} (expected "
                f"values the controller accepts: {exc.expected or _one_line(exc)})"
            ) from None


def _one_line(message: object) -> str:
    return " ".join(str(message).split())


def ranges_markdown() -> str:
    """The default ranges of every native controller, then of every arm controller (its
    gains by scenario key), as Markdown tables (the ranges section of ``docs/tuning.md``
    is this text; a test keeps them in sync)."""
    lines: list[str] = []
    tables = [(f"**{c}**", gain_info(c)) for c in _core.controller_names()]
    tables += [(f"**arm: {c}**", arm_info(c)) for c in ARM_CONTROLLERS]
    for heading, infos in tables:
        lines += [
            heading,
            "",
            "| gain | unit | kind | default range | scale | tuned by default |",
            "|---|---|---|---|---|---|",
        ]
        for i in infos:
            rng = f"{i.low:g} – {i.high:g}"
            if i.kind == "switch":
                rng = "false / true"
            elif i.kind == "choice":
                rng = " / ".join(f"`{c}`" for c in i.choices)
            scale = i.scale if i.kind in ("float", "vector3") else "—"
            unit = i.unit if i.unit else "—"
            # An arm gain is searched only when named (search_space).
            arm = i.name.startswith(ARM_GAIN_PREFIX)
            tuned = "yes" if i.tuned and not arm else "no"
            lines.append(f"| `{i.name}` | {unit} | {i.kind} | {rng} | {scale} | {tuned} |")
        lines.append("")
    return "\n".join(lines)
