"""A campaign as data: parse and validate a campaign TOML file or dict.

A campaign names a base scenario, the controllers to compare, the scenario fields to
vary with their distributions, how many samples to draw (and how: plain Monte Carlo,
Latin hypercube or Sobol), the seed, and the success criteria. Every controller runs on
the same samples (a paired comparison). The field reference is ``docs/study.md``.

Every error is one :class:`CampaignError` naming the field (dotted, ``vary.payload.mass.low``),
the value and the accepted range, in the form of :class:`uamkit.ScenarioError`:

>>> doc = {"name": "c", "scenario": "hover", "controllers": ["proposed"], "samples": 4,
...        "vary": {"payload.mass": {"distribution": "uniform", "low": 1.0, "high": 0.5}}}
>>> try:
...     parse(doc)
... except CampaignError as e:
...     print(e)
...     print(e.field, e.value, e.expected, sep=" | ")
invalid value for `vary.payload.mass.low`: 1.0 (expected <= high = 0.5)
vary.payload.mass.low | 1.0 | <= high = 0.5
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import unicodedata
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import uamkit
from uamkit import _core, limits
from uamkit._toml import tomllib
from uamkit.runs.metrics import known_metrics
from uamkit.runs.sampling import Distribution
from uamkit.study.ranking import WHY, default_primary, own_reference

__all__ = [
    "METHODS",
    "CampaignError",
    "Campaign",
    "ControllerSpec",
    "Criterion",
    "builtin_campaigns",
    "campaign_file",
    "difference",
    "load",
    "parse",
]

#: Sampling methods: plain Monte Carlo, Latin hypercube, scrambled Sobol.
METHODS = ("random", "lhs", "sobol")
DISTRIBUTIONS = ("uniform", "normal", "log-uniform", "choice")
_CAMPAIGNS = Path(__file__).with_name("campaigns")
_TOP = (
    "name",
    "description",
    "scenario",
    "set",
    "controllers",
    "samples",
    "seed",
    "method",
    "chunk_size",
    "vary",
    "success",
    "report",
    "tune",
    "ablation",
)
_DIST_FIELDS = {
    "uniform": ("distribution", "low", "high"),
    "normal": ("distribution", "mean", "std"),
    "log-uniform": ("distribution", "low", "high"),
    "choice": ("distribution", "values"),
}
_REPORT = ("metrics", "primary", "reference", "bootstrap", "worst")


class CampaignError(uamkit.ScenarioError):
    """An invalid campaign: ``field`` (dotted path, ``vary.payload.mass.low``), ``value``
    (as text) and ``expected`` (the accepted range in words), the attributes of
    :class:`uamkit.ScenarioError` (a campaign is a scenario's input, too)."""


def _text(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Mapping):
        return "a table"
    return repr(value) if isinstance(value, float) else str(value)


def _bad(name: str, value: Any, expected: str) -> CampaignError:
    shown = _text(value)
    return CampaignError(
        f"invalid value for `{name}`: {shown} (expected {expected})",
        field=name,
        value=shown,
        expected=expected,
    )


def _unknown(where: str, keys: Sequence[str], known: Sequence[str]) -> None:
    extra = [k for k in keys if k not in known]
    if extra:
        name = f"{where}.{extra[0]}" if where else extra[0]
        raise CampaignError(
            f"unknown field `{name}` (known: {', '.join(known)})",
            field=name,
            value=extra[0],
            expected=", ".join(known),
        )


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise _bad(name, value, "a finite number")
    return float(value)


def _integer(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise _bad(name, value, f"an integer >= {low}")
    return int(value)


def _count(name: str, value: Any, bound: limits.Bound) -> int:
    """An integer inside ``bound`` (:mod:`uamkit.limits`: the one table of counts)."""
    try:
        return limits.check(name, _integer(name, value, bound.lo), bound)
    except limits.LimitError as exc:
        raise CampaignError(
            str(exc), field=exc.field, value=exc.value, expected=exc.expected
        ) from None


def _string(name: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise _bad(name, value, "a non-empty string")
    return value


def _one_line(name: str, value: Any) -> str:
    """A non-empty string without line breaks or other control characters (it is a
    heading and a table cell of the report)."""
    text = _string(name, value)
    if any(unicodedata.category(ch) == "Cc" for ch in text):
        raise _bad(name, text, "one line of text without control characters")
    return text


def _table(name: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _bad(name, value, "a table")
    return value


@dataclass(frozen=True)
class ControllerSpec:
    """One compared controller: its ``label`` (unique in the campaign, the name in the
    tables), its ``type`` (a native controller) and its ``gains`` (``controller.*`` fields)."""

    label: str
    type: str
    gains: tuple[tuple[str, Any], ...] = ()

    def to_doc(self) -> dict[str, Any]:
        return {"label": self.label, "type": self.type, "gains": dict(self.gains)}


@dataclass(frozen=True)
class Criterion:
    """A success criterion: the value of ``metric`` (a column, or a vector metric's
    largest axis) is at most ``max`` (a NaN — never settled — fails)."""

    metric: str
    max: float


@dataclass(frozen=True)
class Campaign:
    """A validated campaign (see ``docs/study.md``). ``scenario`` is a shipped scenario
    name or an absolute path; ``settings`` the fixed overrides (dotted key, TOML literal)."""

    name: str
    scenario: str
    controllers: tuple[ControllerSpec, ...]
    vary: tuple[Distribution, ...]
    samples: int
    description: str = ""
    settings: tuple[tuple[str, str], ...] = ()
    seed: int = 0
    method: str = "lhs"
    chunk_size: int = 25
    success: tuple[Criterion, ...] = ()
    metrics: tuple[str, ...] = ()
    #: The metric the report ranks the controllers by (never an own-reference attitude
    #: metric, :mod:`uamkit.study.ranking`); it orders the worst samples and is the
    #: sensitivity table's metric, too.
    primary: str = "position_rmse"
    reference: str = ""
    bootstrap: int = 2000
    worst: int = 5

    @property
    def keys(self) -> list[str]:
        """The varied fields, in campaign order."""
        return [d.key for d in self.vary]

    @property
    def labels(self) -> list[str]:
        """The controllers' labels, in campaign order."""
        return [c.label for c in self.controllers]

    def base_scenario(self) -> uamkit.Scenario:
        """The base scenario with the fixed overrides (no controller type applied)."""
        return uamkit.load_scenario(self.scenario).with_overrides(None, list(self.settings))

    def scenario_source(self) -> tuple[str, str]:
        """``("builtin", name)`` or ``("toml", text)``: what a worker needs to load the
        base scenario exactly, on any machine."""
        if self.scenario in uamkit.scenarios():
            return ("builtin", self.scenario)
        return ("toml", Path(self.scenario).read_text(encoding="utf-8"))

    def to_doc(self) -> dict[str, Any]:
        """The campaign as a plain dict (JSON-able), what the manifest records."""
        return {
            "name": self.name,
            "description": self.description,
            "scenario": self.scenario,
            "set": {k: tomllib.loads(f"v = {v}")["v"] for k, v in self.settings},
            "controllers": [c.to_doc() for c in self.controllers],
            "samples": self.samples,
            "seed": self.seed,
            "method": self.method,
            "chunk_size": self.chunk_size,
            "vary": {d.key: d.to_doc() for d in self.vary},
            "success": [{"metric": c.metric, "max": c.max} for c in self.success],
            "report": {
                "metrics": list(self.metrics),
                "primary": self.primary,
                "reference": self.reference,
                "bootstrap": self.bootstrap,
                "worst": self.worst,
            },
        }

    def identity(self) -> str:
        """SHA-256 of what determines the rows (scenario, settings, controllers, vary,
        samples, seed, method, chunk size): a resumed campaign must match it."""
        doc = self.to_doc()
        for k in ("name", "description", "success", "report"):
            doc.pop(k)
        if self.scenario not in uamkit.scenarios():
            doc["scenario"] = self.scenario_source()[1]
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


#: The fields of :meth:`Campaign.to_doc` that determine the rows (what
#: :meth:`Campaign.identity` hashes), in the order :func:`difference` reports them.
IDENTITY_FIELDS = (
    "scenario",
    "set",
    "controllers",
    "vary",
    "samples",
    "seed",
    "method",
    "chunk_size",
)
#: A key one table has and the other lacks (shown as ``none``).
_ABSENT = object()


def _shown(value: Any) -> str:
    text = "none" if value is _ABSENT else json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


def _first_difference(a: Any, b: Any, path: str) -> tuple[str, Any, Any] | None:
    """The first place where ``a`` and ``b`` differ in meaning: tables key by key
    (in any order), lists item by item, numbers by value (``50 == 50.0``; a boolean is
    not a number), anything else by equality and type."""
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        for key in [*a, *(k for k in b if k not in a)]:
            sub = f"{path}.{key}" if path else str(key)
            found = _first_difference(a.get(key, _ABSENT), b.get(key, _ABSENT), sub)
            if found is not None:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return (path, a, b)
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found = _first_difference(x, y, f"{path}[{i}]")
            if found is not None:
                return found
        return None
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (a, b))
    if numbers and a == b:
        return None
    if not numbers and type(a) is type(b) and a == b:
        return None
    return (path, a, b)


def difference(stored: Campaign, now: Campaign) -> str | None:
    """``None`` when the two campaigns give the same rows by meaning (every field of
    :data:`IDENTITY_FIELDS` equal, numbers by value: ``duration = 50`` is
    ``duration = 50.0``); else the first field that differs, with both values, e.g.
    ``"`set.duration` (stored 50, now 60)"``. A scenario file's content is not compared
    (:meth:`Campaign.identity` is)."""
    a, b = stored.to_doc(), now.to_doc()
    for field in IDENTITY_FIELDS:
        found = _first_difference(a[field], b[field], field)
        if found is not None:
            where, x, y = found
            return f"`{where}` (stored {_shown(x)}, now {_shown(y)})"
    return None


def _distribution(key: str, raw: Any) -> Distribution:
    where = f"vary.{key}"
    spec = _table(where, raw)
    kind = spec.get("distribution")
    if kind not in DISTRIBUTIONS:
        raise _bad(f"{where}.distribution", kind, f"one of {', '.join(DISTRIBUTIONS)}")
    _unknown(where, list(spec), _DIST_FIELDS[kind])
    for f in _DIST_FIELDS[kind][1:]:
        if f not in spec:
            raise CampaignError(
                f"missing field `{where}.{f}` (a {kind} distribution needs "
                f"{', '.join(_DIST_FIELDS[kind][1:])})",
                field=f"{where}.{f}",
                expected=", ".join(_DIST_FIELDS[kind][1:]),
            )
    if kind == "choice":
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise _bad(f"{where}.values", values, "a non-empty list")
        kinds = {_value_kind(v) for v in values}
        if None in kinds or len(kinds) != 1:
            raise _bad(
                f"{where}.values",
                values,
                "numbers, booleans or strings, all of one kind",
            )
        return Distribution(key, kind, values=tuple(values))
    if kind == "normal":
        mean = _number(f"{where}.mean", spec["mean"])
        std = _number(f"{where}.std", spec["std"])
        if std < 0.0:
            raise _bad(f"{where}.std", spec["std"], "a standard deviation >= 0")
        return Distribution(key, kind, mean=mean, std=std)
    low = _number(f"{where}.low", spec["low"])
    high = _number(f"{where}.high", spec["high"])
    if low > high:
        raise _bad(f"{where}.low", spec["low"], f"<= high = {_text(spec['high'])}")
    if kind == "log-uniform" and low <= 0.0:
        raise _bad(f"{where}.low", spec["low"], "> 0 for a log-uniform distribution")
    return Distribution(key, kind, low=low, high=high)


def _value_kind(v: Any) -> str | None:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, int | float):
        return "number" if math.isfinite(v) else None
    if isinstance(v, str):
        return "string"
    return None


def _controller(i: int, raw: Any, known: Sequence[str]) -> ControllerSpec:
    where = f"controllers[{i}]"
    if isinstance(raw, str):
        raw = {"type": raw}
    spec = _table(where, raw)
    _unknown(where, list(spec), ("type", "label", "gains"))
    kind = spec.get("type")
    if kind not in known:
        raise _bad(f"{where}.type", kind, f"one of {', '.join(known)}")
    label = _one_line(f"{where}.label", spec.get("label", kind))
    gains = _table(f"{where}.gains", spec.get("gains", {}))
    items = tuple((str(k), v) for k, v in gains.items())
    for k, v in items:
        if _value_kind(v) is None and not isinstance(v, list):
            raise _bad(f"{where}.gains.{k}", v, "a number, a boolean, a string or a list")
    return ControllerSpec(label, str(kind), items)


def _criterion(i: int, raw: Any) -> Criterion:
    where = f"success[{i}]"
    spec = _table(where, raw)
    _unknown(where, list(spec), ("metric", "max"))
    metric = spec.get("metric")
    known = known_metrics()
    if metric not in known:
        raise _bad(f"{where}.metric", metric, f"one of {', '.join(known)}")
    if "max" not in spec:
        raise CampaignError(f"missing field `{where}.max`", field=f"{where}.max")
    return Criterion(str(metric), _number(f"{where}.max", spec["max"]))


def _primary(rep: Mapping[str, Any], candidates: Sequence[str]) -> str:
    """``report.primary``: a known metric that is not an own-reference attitude metric
    (:mod:`uamkit.study.ranking`); by default the first such of ``candidates``."""
    if "primary" not in rep:
        return default_primary(candidates)
    primary = rep["primary"]
    if primary not in known_metrics():
        raise _bad("report.primary", primary, f"one of {', '.join(known_metrics())}")
    if own_reference(primary):
        raise _bad("report.primary", primary, WHY)
    return str(primary)


def parse(doc: Mapping[str, Any], *, base: str | os.PathLike[str] | None = None) -> Campaign:
    """Validates a campaign dict (the TOML file's tables and keys) into a
    :class:`Campaign`. ``base``: the folder a relative ``scenario`` path is resolved
    against (the campaign file's folder). Raises :class:`CampaignError`."""
    doc = _table("campaign", doc)
    _unknown("", list(doc), _TOP)
    for req in ("name", "scenario", "controllers", "samples", "vary"):
        if req not in doc:
            raise CampaignError(f"missing field `{req}`", field=req)
    _table("tune", doc.get("tune", {}))  # the objective of `uamkit tune` (docs/tuning.md)
    _table("ablation", doc.get("ablation", {}))  # `uamkit study ablation` (study.ablation)
    name = _one_line("name", doc["name"])
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise _bad("description", description, "a string")
    scenario = _string("scenario", doc["scenario"])
    if scenario not in uamkit.scenarios():
        path = Path(scenario)
        if not path.is_absolute() and base is not None:
            path = Path(base) / path
        if not path.is_file():
            known = ", ".join(uamkit.scenarios())
            raise _bad("scenario", scenario, f"a shipped scenario ({known}) or a .toml file")
        scenario = str(path.resolve())
    settings_raw = _table("set", doc.get("set", {}))
    settings = tuple(
        (str(k), _core.to_toml_literal(v)) for k, v in _flatten(settings_raw, "").items()
    )
    raw_controllers = doc["controllers"]
    if not isinstance(raw_controllers, list) or not raw_controllers:
        raise _bad("controllers", raw_controllers, "a non-empty list of names or tables")
    known_types = uamkit.controllers()
    controllers = tuple(_controller(i, c, known_types) for i, c in enumerate(raw_controllers))
    labels = [c.label for c in controllers]
    for i, label in enumerate(labels):
        if labels.index(label) != i:
            raise _bad(f"controllers[{i}].label", label, "a label no other controller has")
    samples = _count("samples", doc["samples"], limits.SAMPLES)
    seed = _integer("seed", doc.get("seed", 0), 0)
    method = doc.get("method", "lhs")
    if method not in METHODS:
        raise _bad("method", method, f"one of {', '.join(METHODS)}")
    chunk_size = _count("chunk_size", doc.get("chunk_size", 25), limits.CHUNK_SIZE)
    vary_raw = _table("vary", doc["vary"])
    if not vary_raw:
        raise _bad("vary", vary_raw, "at least one varied field")
    vary = tuple(_distribution(str(k), v) for k, v in vary_raw.items())
    fixed = {k for k, _ in settings}
    for d in vary:
        if d.key in fixed:
            raise CampaignError(
                f"field `{d.key}` is both in `vary` and in `set`; a field is varied or fixed",
                field=f"vary.{d.key}",
                expected="a field not also fixed in `set`",
            )
    raw_success = doc.get("success", [])
    if not isinstance(raw_success, list):
        raise _bad("success", raw_success, "a list of {metric, max} tables")
    success = tuple(_criterion(i, c) for i, c in enumerate(raw_success))
    rep = _table("report", doc.get("report", {}))
    _unknown("report", list(rep), _REPORT)
    metrics_raw = rep.get("metrics", [c.metric for c in success] or ["position_max"])
    if not isinstance(metrics_raw, list) or not metrics_raw:
        raise _bad("report.metrics", metrics_raw, "a non-empty list of metric names")
    for j, m in enumerate(metrics_raw):
        if m not in known_metrics():
            raise _bad(f"report.metrics[{j}]", m, f"one of {', '.join(known_metrics())}")
    primary = _primary(rep, [*(c.metric for c in success), *(str(m) for m in metrics_raw)])
    reference = rep.get("reference", labels[0])
    if reference not in labels:
        raise _bad("report.reference", reference, f"one of {', '.join(labels)}")
    bootstrap = _count("report.bootstrap", rep.get("bootstrap", 2000), limits.BOOTSTRAP)
    worst = _count("report.worst", rep.get("worst", 5), limits.WORST)
    return Campaign(
        name=name,
        description=description,
        scenario=scenario,
        settings=settings,
        controllers=controllers,
        vary=vary,
        samples=samples,
        seed=seed,
        method=str(method),
        chunk_size=chunk_size,
        success=success,
        metrics=tuple(str(m) for m in metrics_raw),
        primary=primary,
        reference=str(reference),
        bootstrap=bootstrap,
        worst=worst,
    )


def _flatten(table: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    """Nested tables of ``set`` → dotted keys (``{plant = {body_mass = 2}}`` →
    ``plant.body_mass``); a key may already be dotted."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def builtin_campaigns() -> list[str]:
    """Names of the shipped campaigns (``uamkit study run NAME``)."""
    return sorted(p.stem for p in _CAMPAIGNS.glob("*.toml"))


def campaign_file(source: str | os.PathLike[str]) -> Path:
    """The file of a campaign given by name or path: a shipped campaign's file for its
    name (unless a file of that name is here), else the path itself (which may not
    exist)."""
    text = os.fspath(source)
    path = Path(text)
    if text in builtin_campaigns() and not path.is_file():
        return _CAMPAIGNS / f"{text}.toml"
    return path


def load(source: str | os.PathLike[str] | Mapping[str, Any] | Campaign) -> Campaign:
    """A campaign: a shipped name, a TOML path, a dict or a :class:`Campaign`."""
    if isinstance(source, Campaign):
        return source
    if isinstance(source, Mapping):
        return parse(source)
    text = os.fspath(source)
    path = campaign_file(text)
    if not path.is_file():
        known = ", ".join(builtin_campaigns())
        raise CampaignError(
            f"unknown campaign '{text}' (shipped: {known}; or a .toml path)",
            field="campaign",
            value=text,
            expected=known,
        )
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"campaign file '{path}': {exc}", value=str(path)) from exc
    except (OSError, UnicodeDecodeError) as exc:  # unreadable, or not UTF-8 text
        raise CampaignError(f"cannot read campaign file '{path}': {exc}", value=str(path)) from exc
    return parse(doc, base=path.parent)
