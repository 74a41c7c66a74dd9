"""The override encoder: overrides and sampled values to the one override rule.

The rule itself lives in the Rust core (``Scenario::with_overrides``): the controller
type first (a native controller brings its gains), then every override, then one
validation, so the order of the overrides never matters. :func:`with_overrides` hands
Python values straight to it (``__`` for ``.`` in keyword names, no TOML text);
:func:`sample_items` writes sampled values as TOML literals, the form of a
``--set KEY=VALUE`` that re-runs a row bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from uamkit import _core
from uamkit._core import NativeController, Scenario

__all__ = ["ARM_GAIN_PREFIX", "gain_key", "plain", "sample_items", "with_overrides"]

#: The prefix of an arm controller's gain (SPEC §11) among a controller's gains: the gain
#: ``arm.controller.k_p`` is its own scenario key; every other gain ``NAME`` is
#: ``controller.NAME``.
ARM_GAIN_PREFIX = "arm.controller."


def with_overrides(
    scenario: Scenario,
    overrides: Mapping[str, Any],
    controller: str | NativeController | None = None,
) -> Scenario:
    """``scenario`` with ``overrides`` applied by the one override rule: the controller
    type first (``controller`` or a ``controller__type`` override; a native controller
    brings its gains), then every override (``__`` for ``.``, Python values converted
    straight to scenario values, no TOML text), then one validation — so the order of
    ``overrides`` never matters. Raises :class:`uamkit.ScenarioError` naming the field."""
    items = [(key.replace("__", "."), v) for key, v in overrides.items()]
    return scenario.with_override_values(controller, items)


def gain_key(name: str) -> str:
    """The scenario key of a gain: ``controller.NAME`` for a flight controller's gain
    (``k_x``, ``lambda[0]``), the name itself for an arm controller's
    (``arm.controller.k_p``).

    >>> gain_key("lambda[0]"), gain_key("arm.controller.k_p")
    ('controller.lambda[0]', 'arm.controller.k_p')
    """
    return name if name.startswith(ARM_GAIN_PREFIX) else f"controller.{name}"


def plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (anything else unchanged)."""
    return value.item() if isinstance(value, np.generic) else value


def sample_items(keys: Sequence[str], values: Sequence[Any]) -> list[tuple[str, str]]:
    """One sample's values as overrides (dotted key, TOML literal; floats in their
    shortest round-trip form), for ``Scenario.with_overrides`` (campaigns and sweeps)."""
    return [(k, _core.to_toml_literal(plain(v))) for k, v in zip(keys, values, strict=True)]
