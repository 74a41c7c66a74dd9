"""The convergence plot of a tuning report warns nothing for any set of values (one
trial, equal values, zero, negative, non-finite)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from PIL import Image

from uamkit.tune.report import _convergence_png


@pytest.mark.parametrize(
    "values",
    [[0.894931], [0.19696589956477623], [0.0], [-1.0], [2.0, 2.0], [float("inf")], [1.0, 3.0]],
)
def test_convergence_plot_without_warnings(tmp_path: Path, values: list[float]) -> None:
    path = tmp_path / "c.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _convergence_png(path, values, values[0])
    with Image.open(path) as img:
        assert img.size == (640, 360)
