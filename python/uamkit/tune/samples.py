"""The fixed sample sets of a tuning run, drawn once (common random numbers).

The campaign (a file, a shipped name or a dict, see ``docs/study.md``) gives the base
scenario, the fixed ``set`` overrides, the varied fields and the sampling method; its
controllers and sample count are not used. Tuning draws ``samples`` rows with the
tuning seed and validation ``validate`` fresh rows with the seed ``seed + 1``: every
trial runs the same rows. A bare scenario is one sample (nothing varied).
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import uamkit
from uamkit.runs.sampling import draw
from uamkit.study import Campaign, ControllerSpec, load, validate_samples
from uamkit.tune.errors import TuneError

__all__ = ["SampleSet", "base_campaign", "sample_set"]


@dataclass(frozen=True)
class SampleSet:
    """``samples`` rows of ``campaign``'s varied fields (``params``: one array per key)."""

    campaign: Campaign
    samples: int
    seed: int
    params: dict[str, NDArray[Any]]


def base_campaign(
    campaign: Campaign | Mapping[str, Any] | str | os.PathLike[str] | None,
    scenario: str | os.PathLike[str] | None,
) -> Campaign:
    """The campaign to tune on: ``campaign`` (loaded as by ``uamkit study``) or a bare
    ``scenario`` (a shipped name or a ``.toml`` file); exactly one of the two."""
    if (campaign is None) == (scenario is None):
        raise TuneError("give exactly one of a campaign and a scenario to tune on")
    if campaign is not None:
        return load(campaign)
    name = str(scenario)
    if name not in uamkit.scenarios():
        path = Path(name)
        if not path.is_file():
            raise TuneError(
                f"unknown scenario '{name}' (expected a shipped scenario: "
                f"{', '.join(uamkit.scenarios())}, or a .toml file)"
            )
        name = str(path.resolve())
    uamkit.load_scenario(name)  # a bad scenario fails here
    return Campaign(name=Path(name).stem, scenario=name, controllers=(), vary=(), samples=1)


def sample_set(campaign: Campaign, samples: int, seed: int, controller: str) -> SampleSet:
    """``samples`` rows drawn with ``seed`` (every row checked against the scenario with
    ``controller`` before anything runs)."""
    if not campaign.vary and samples != 1:
        raise TuneError(
            f"invalid value for `samples`: {samples} (a scenario without varied fields is "
            "one sample; give a campaign to tune on several)"
        )
    if campaign.vary:
        params = draw(campaign.vary, samples, seed=seed, method=campaign.method)
    else:
        params = {}
    check = dataclasses.replace(
        campaign, samples=samples, controllers=(ControllerSpec(controller, controller),)
    )
    validate_samples(check, params)
    return SampleSet(campaign, samples, seed, params)


def rows_equal(a: SampleSet, b: SampleSet) -> bool:
    """Whether two sample sets hold the same rows."""
    return a.params.keys() == b.params.keys() and all(
        np.array_equal(a.params[k], b.params[k]) for k in a.params
    )
