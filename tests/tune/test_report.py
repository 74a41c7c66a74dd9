"""The convergence plot of a tuning report warns nothing for any set of values (one
trial, equal values, zero, negative, non-finite).

``uamkit.tune`` in detail: every input message (space, ranges, objective, tune's own
arguments, folders, sample sets), the objective recomputed by hand, the trial loop on an
in-memory study, the report files, and :func:`uamkit.tune.tune`'s plumbing with a
stand-in for the trial evaluation whose scores are known in closed form (so the best
trial, the header line, ``result.json``, ``trials.csv`` and the options reaching the
evaluation are checked against numbers computed here). ``test_tune`` runs real studies.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from tests.tune.helpers import _study
from uamkit.tune import report as treport
from uamkit.tune.objective import Objective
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


def _doc(**over: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "controller": "se3", "campaign": "tiny", "sampler": "tpe", "seed": 3, "trials": 4,
        "objective": Objective(effort=0.5).to_doc(), "best_trial": 2,
        "best_toml": "# h\n[controller]\ntype = \"se3\"\nk_x = 2.0\n",
        "tuning": {"samples": 2, "seed": 3, "defaults": {"value": 0.25, "failed": 0},
                   "best": {"value": 0.125, "failed": 1}},
        "validation": {"samples": 5, "seed": 4, "defaults": {"value": None, "failed": 5},
                       "best": {"value": 1.23456789, "failed": 0}},
        "importance": {"k_x": 0.75, "k_v": 0.25},
    }  # fmt: skip
    doc.update(over)
    return doc


def test_render_markdown_states_the_results() -> None:
    text = treport.render_markdown(_doc())
    assert text.endswith("\n\n![convergence](convergence.png)\n")
    lines = text.splitlines()
    assert lines[0] == "# Tuning se3"
    blank = [i for i, line in enumerate(lines) if not line]
    assert blank == [1, 3, 8, 10, 17, 19, 24]
    assert lines[2] == (
        "4 trials (tpe, seed 3) on 2 samples of `tiny`; objective: mean of `position_rmse` "
        "(failed run scores 1.0; effort 0.5·torque_rms + 0.0·thrust_rms; saturation "
        "0.0·max(0, torque_rms − 1.0))."
    )
    assert lines[4] == (
        "| gains | tuning objective (2 samples, seed 3) | failed | validation objective "
        "(5 fresh samples, seed 4) | failed |"
    )
    assert lines[6:8] == ["| defaults | 0.25 | 0 | — | 5 |", "| best | 0.125 | 1 | 1.23457 | 0 |"]
    assert lines[9] == "Best trial: #2. Gains (`best.toml`):"
    i = lines.index("```toml")
    assert lines[i + 1 : i + 6] == ["# h", "[controller]", 'type = "se3"', "k_x = 2.0", "```"]
    j = lines.index("## Parameter importance (fANOVA)")
    assert lines[j + 2 : j + 6] == [
        "| parameter | importance |", "|---|---|", "| `k_x` | 0.750 |", "| `k_v` | 0.250 |",
    ]  # fmt: skip
    assert lines[-1] == "![convergence](convergence.png)"
    text = treport.render_markdown(_doc(importance="needs at least 2 finished trials"))
    assert "\nNot available: needs at least 2 finished trials.\n" in text
    assert treport._fmt(None) == "—" and treport._fmt(math.inf) == "—"
    assert treport._fmt(math.nan) == "—" and treport._fmt(1.0 / 3.0) == "0.333333"


def test_write_report_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    figures: list[Any] = []
    close = plt.close

    def record(fig: Any) -> None:
        figures.append(fig)
        close(fig)

    monkeypatch.setattr(plt, "close", record)
    rows = [
        {"trial": 0, "value": repr(0.5), "failed": 0, "k_x": repr(10.0)},
        {"trial": 1, "value": repr(math.inf), "failed": 2, "k_x": repr(90.0)},
        {"trial": 2, "value": repr(0.25), "failed": 0, "k_x": repr(12.0)},
        {"trial": 3, "value": repr(0.375), "failed": 0, "k_x": repr(11.0)},
    ]
    out = treport.write_report(tmp_path, _doc(), rows)
    assert out == tmp_path / "report"
    names = {"best.toml", "convergence.png", "importance.csv", "report.md", "result.json",
             "trials.csv"}  # fmt: skip
    assert {p.name for p in out.iterdir()} >= names
    assert (out / "best.toml").read_text() == _doc()["best_toml"]
    assert json.loads((out / "result.json").read_text()) == _doc()
    assert (out / "report.md").read_text() == treport.render_markdown(_doc())
    assert (out / "importance.csv").read_text() == "parameter,importance\nk_x,0.75\nk_v,0.25\n"
    assert (out / "trials.csv").read_text() == (
        "trial,value,failed,k_x\n0,0.5,0,10.0\n1,inf,2,90.0\n2,0.25,0,12.0\n3,0.375,0,11.0\n"
    )
    with Image_open(out / "convergence.png") as im:
        assert im.size == (640, 360)
    (fig,) = figures
    (ax,) = fig.axes
    trial_line, best_line, default_line = ax.get_lines()
    np.testing.assert_array_equal(trial_line.get_xdata(), [0, 1, 2, 3])
    np.testing.assert_array_equal(trial_line.get_ydata(), [0.5, np.nan, 0.25, 0.375])
    np.testing.assert_array_equal(best_line.get_ydata(), [0.5, 0.5, 0.25, 0.25])
    assert best_line.get_drawstyle() == "steps-post"  # the best so far holds until beaten
    assert list(default_line.get_ydata()) == [0.25, 0.25]
    assert ax.get_xlabel() == "trial" and ax.get_ylabel() == "objective"
    assert ax.get_yscale() == "log"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == [
        "trial", "best so far", "defaults (trial 0)",
    ]  # fmt: skip
    # a non-positive objective: linear axis; no defaults value: no line; no importance
    figures.clear()
    rows2 = [{"trial": 0, "value": repr(0.0), "failed": 0}]
    doc = _doc(importance="needs at least 2 finished trials")
    doc["tuning"]["defaults"]["value"] = None
    treport.write_report(tmp_path, doc, rows2)
    (fig,) = figures
    assert fig.axes[0].get_yscale() == "linear" and len(fig.axes[0].get_lines()) == 2
    assert (out / "importance.csv").read_text() == "parameter,importance\n"
    assert (out / "trials.csv").read_text() == "trial,value,failed\n0,0.0,0\n"
    figures.clear()
    treport.write_report(tmp_path, doc, [])
    assert (out / "trials.csv").read_text() == "trial\n"


def Image_open(path: Path) -> Any:  # noqa: N802 - PIL's name
    from PIL import Image

    return Image.open(path)


def test_importances() -> None:
    study = _study()
    assert treport.importances(study, 0) == "needs at least 2 finished trials"
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=1)
    study.enqueue_trial({"a": 0.5})
    study.optimize(lambda t: math.inf if t.suggest_float("a", 0.0, 1.0) else 0.0, n_trials=1)
    assert treport.importances(study, 0) == "needs at least 2 finished trials"
    study = _study()
    study.optimize(
        lambda t: t.suggest_float("a", 0.0, 1.0) + 0.01 * t.suggest_float("b", 0.0, 1.0),
        n_trials=8,
    )
    imp = treport.importances(study, 0)
    assert isinstance(imp, dict) and set(imp) == {"a", "b"}
    assert sum(imp.values()) == pytest.approx(1.0) and imp["a"] > imp["b"]
    assert all(type(v) is float for v in imp.values())
    assert treport.importances(study, 0) == imp  # seeded
    # an objective of exactly 0 is a finished, finite trial (it was once taken for none)
    zero = _study()
    for a in (0.0, 1.0):
        zero.enqueue_trial({"a": a})
    zero.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    assert [t.value for t in zero.trials] == [0.0, 1.0]
    assert treport.importances(zero, 0) == {"a": 1.0}


def test_importances_failure_is_a_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    import optuna.importance

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("no   forest\n here")

    monkeypatch.setattr(optuna.importance, "get_param_importances", boom)
    study = _study()
    study.optimize(lambda t: t.suggest_float("a", 0.0, 1.0), n_trials=2)
    assert treport.importances(study, 0) == "no forest here"
