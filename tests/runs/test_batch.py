"""uamkit.runs.batch: a batch of scenarios run natively, failures as rows."""

from __future__ import annotations

import os

import numpy as np
import pytest

import uamkit
from uamkit.runs import batch
from uamkit.runs.batch import Row, chunk_size, logs, summaries
from uamkit.runs.overrides import with_overrides

DIVERGED = "simulation diverged at t = 0.0100 s: V[2] = 1.0800149999999996e3 (bound 1e3)"


def scenarios() -> list[uamkit.Scenario]:
    """Four short hover runs; #1 diverges (a tiny epsilon), the others differ by payload."""
    sc = uamkit.load_scenario("hover")
    out = [
        with_overrides(sc, {"duration": 0.5, "payload__mass": m}, "proposed")
        for m in (0.0, 0.4, 0.8)
    ]
    bad = with_overrides(sc, {"duration": 0.5, "controller__epsilon": 1e-5}, "proposed")
    return [out[0], bad, out[1], out[2]]


def test_a_failed_run_is_a_row_with_its_error_type_and_message() -> None:
    scs = scenarios()
    with pytest.raises(uamkit.DivergenceError) as e:
        uamkit.simulate(scs[1])
    assert str(e.value) == DIVERGED
    rows = summaries(scs, 1)
    assert rows[1] == Row(None, "DivergenceError", DIVERGED)  # no "scenario #1:" prefix
    assert rows[1].failed and not rows[0].failed
    assert [r.error_type for r in rows] == [None, "DivergenceError", None, None]


def test_rows_come_in_input_order_and_equal_sequential_runs() -> None:
    scs = scenarios()
    rows = summaries(scs, 2)
    assert len(rows) == len(scs)
    for sc, row in zip(scs, rows, strict=True):
        if row.failed:
            continue
        np.testing.assert_equal(row.summary, uamkit.simulate(sc).summary())
    # the payloads differ, so a reordering would show
    thrust = [r.summary["thrust_rms"] for r in rows if r.summary is not None]
    assert thrust == sorted(thrust) and len(set(thrust)) == 3


def test_chunks_tick_and_give_the_same_rows() -> None:
    scs = scenarios() + scenarios()[:1]
    ticks: list[int] = []
    rows = summaries(scs, 1, chunk=2, tick=ticks.append)
    assert ticks == [2, 2, 1]
    assert rows == summaries(scs, 3)
    assert summaries([], 1, tick=ticks.append) == [] and ticks == [2, 2, 1]


@pytest.mark.parametrize("workers", [0, 1025, -1])
def test_the_workers_bound_is_the_cores(workers: int) -> None:
    with pytest.raises(ValueError) as e:
        summaries(scenarios(), workers)
    assert str(e.value) == (
        f"workers must be an integer from 1 to 1024 (or None for all cores), got {workers}"
    )


def test_logs_raise_the_first_failure_numbered_by_the_callers_index() -> None:
    scs = scenarios()
    with pytest.raises(uamkit.DivergenceError) as e:
        logs(scs[:2], 1, [5, 7])
    assert str(e.value) == f"scenario #7: {DIVERGED}"
    out = logs([scs[0], scs[2]], 2)
    assert [len(d["t"]) for d in out] == [51, 51]
    assert out[1]["summary"] == summaries([scs[2]], 1)[0].summary


def test_chunk_size_is_four_runs_per_thread() -> None:
    assert chunk_size(3) == 12 and chunk_size(1) == 4
    assert chunk_size(None) == 4 * (os.cpu_count() or 1)


def test_error_text_drops_only_the_batch_numbering() -> None:
    assert batch._error_text(ValueError("scenario #12: a:  b\n c")) == "a: b c"
    assert batch._error_text(ValueError("not numbered: x")) == "not numbered: x"


def test_a_torque_actuated_batch_carries_the_joint_columns_and_metrics() -> None:
    # hover-reach leaves [arm.drive] and [arm.controller] out: a drive field and an arm
    # gain override the defaults in force; every run equals its own simulate() bit for bit.
    reach = uamkit.load_scenario("hover-reach")
    overrides = [
        {"duration": 1.2, "arm__drive__torque_max": 1.5},
        {"duration": 1.2, "arm__controller__k_p": 30.0},
        {"duration": 1.2},
    ]
    scs = [with_overrides(reach, o) for o in overrides]
    assert scs[1].to_dict()["arm"]["controller"]["k_p"] == 30.0
    rows = summaries(scs, workers=2)
    results = uamkit.run_batch([(reach, None, o) for o in overrides], workers=2)
    for sc, row, res in zip(scs, rows, results, strict=True):
        alone = uamkit.simulate(sc)
        assert res.joints == 3
        for column in ("theta", "tau_joint", "tau_joint_cmd", "joint_saturated"):
            np.testing.assert_array_equal(getattr(res, column), getattr(alone, column))
        assert row.summary is not None
        for name in ("joint_rmse", "joint_torque_peak", "joint_saturation_fraction"):
            assert row.summary[name] == alone.summary()[name] == res.summary()[name]
    weak, stiff, default = (r.summary for r in rows)
    assert weak is not None and stiff is not None and default is not None
    assert weak["joint_torque_peak"] <= 1.5 < default["joint_torque_peak"]
    assert weak["joint_saturation_fraction"] > default["joint_saturation_fraction"]
    assert stiff["joint_rmse"] != default["joint_rmse"]
