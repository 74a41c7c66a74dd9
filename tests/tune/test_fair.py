"""``uamkit.tune.fair``: the gains shipped for ``sensed-fair`` say how they were made,
and that is true: their validation objective, re-run here, is the one their header states.
(The section itself is checked on the session's reproduction, ``tests/test_reproduce.py``.)"""

from __future__ import annotations

import re

import pytest
import tomllib

from uamkit import study, tune
from uamkit.tune import compare
from uamkit.tune.evaluate import evaluate
from uamkit.tune.fair import FAIR_CAMPAIGN, GAINS, provenance
from uamkit.tune.samples import sample_set

CONTROLLERS = ("proposed", "baseline", "se3", "pid")


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_shipped_gains_state_the_command_seed_and_budget(controller: str) -> None:
    path = GAINS / FAIR_CAMPAIGN / controller / "best.toml"
    lines = provenance(path)
    made = re.fullmatch(
        r"made by: uamkit study compare-tuned sensed-fair --trials (\d+) --samples (\d+) "
        r"--validate (\d+) --seed (\d+)( --campaign-samples \d+)? --out DIR",
        lines[0],
    )
    assert made, lines[0]
    trials, k, k2, seed = (int(g) for g in made.groups()[:4])
    assert lines[1].startswith(
        f"budget: {trials} tpe trials on {k} samples (seed {seed}), validated on {k2} fresh "
        f"samples (seed {seed + 1}); objective "
    )
    assert f"uamkit tune {controller}: trial #" in lines[2]
    table = tomllib.loads(path.read_text(encoding="utf-8"))["controller"]
    assert table["type"] == controller
    known = {p.gain for p in tune.search_space(controller, None, None)}
    assert set(compare.shipped_gains(path)) == known


def test_the_shipped_proposed_gains_validate_as_their_header_says() -> None:
    path = GAINS / FAIR_CAMPAIGN / "proposed" / "best.toml"
    lines = provenance(path)
    stated = re.search(r"validation on (\d+) fresh samples: ([0-9.e-]+) \(defaults", lines[2])
    seed = int(re.search(r"--seed (\d+)", lines[0]).group(1))  # type: ignore[union-attr]
    assert stated
    base = study.load(FAIR_CAMPAIGN)
    objective = compare._objective(FAIR_CAMPAIGN)
    samples = sample_set(base, int(stated.group(1)), seed + 1, "proposed")
    (cols,) = evaluate(samples, "proposed", [compare.shipped_gains(path)])
    assert f"{objective.evaluate(cols).value:.6g}" == stated.group(2)
