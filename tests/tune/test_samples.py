"""uamkit.tune: gain metadata, search space and objective errors, determinism, divergence
scored, the TOML fragment, a Python controller class, interruption and resume."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import tomllib

import uamkit
from tests.tune.helpers import CAMPAIGN, _tiny
from uamkit import _core
from uamkit.tune.samples import base_campaign, sample_set


def test_best_toml_is_a_scenario_controller_table_that_reproduces_the_best(
    tmp_path: Path,
) -> None:
    r = _tiny(tmp_path / "t", seed=1)
    fragment = tomllib.loads((r.report / "best.toml").read_text())["controller"]
    assert fragment == {"type": "se3", **r.best_gains}
    # the fragment applied by the override rule gives the best trial's tuning objective
    base = base_campaign(CAMPAIGN, None)
    samples = sample_set(base, 2, 1, "se3")
    items = [(f"controller.{k}", _core.to_toml_literal(v)) for k, v in fragment.items()]
    scenarios = [
        uamkit.load_scenario("hover").with_overrides(
            "se3",
            [("duration", "0.4"), *items,
             ("payload.mass", _core.to_toml_literal(float(m)))],
        )
        for m in samples.params["payload.mass"]
    ]  # fmt: skip
    rmse = [max(res.summary()["position_rmse"]) for res in uamkit.run_batch(scenarios)]
    assert float(np.mean(rmse)) == r.best.value
