"""The upper (and lower) bounds of every count and size a user gives, checked before
anything is allocated or started.

One table, one check: the command line (``--workers``, ``--samples``, …), campaign
files (``samples``, ``chunk_size``) and the Python API (``sweep(samples=, workers=)``,
``study.run(workers=)``, ``tune(trials=, samples=)``, ``run_variants(workers=)``,
animation frames) all call :func:`check` with a :class:`Bound` of this module, so a
value is accepted or refused the same way wherever it is given.

>>> check("workers", 8, WORKERS)
8
>>> try:
...     check("workers", 20000, WORKERS)
... except LimitError as e:
...     print(e)
...     print(e.field, e.value, e.expected, sep=" | ")
invalid value for `workers`: 20000 (expected an integer <= 1024, the most threads uamkit starts)
workers | 20000 | an integer <= 1024, the most threads uamkit starts

The bounds are far above any sensible use and well below what exhausts a machine:
10 million samples are 80 MB per varied field; 100 000 animation frames are about
an hour of video at 25 frames per second.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from uamkit.errors import ScenarioError

__all__ = [
    "CHUNK_SIZE",
    "COUNTS",
    "FRAMES",
    "PARALLEL",
    "SAMPLES",
    "THREADS",
    "TRIALS",
    "WORKERS",
    "Bound",
    "LimitError",
    "check",
    "outside",
]


class LimitError(ScenarioError):
    """A count or size outside its :class:`Bound`: ``field`` the name given (the option,
    ``--workers``, or the argument, ``workers``), ``value`` the value as text,
    ``expected`` the accepted range in words (the attributes of
    :class:`uamkit.ScenarioError`: bad input, the CLI exits 2)."""


@dataclass(frozen=True)
class Bound:
    """An accepted integer range ``[lo, hi]`` of a count; ``meaning`` says what ``hi``
    stands for (shown when a value exceeds it)."""

    name: str
    lo: int
    hi: int
    meaning: str

    def expected(self, value: Any) -> str | None:
        """What is expected of ``value`` in words, or ``None`` if it lies inside."""
        integer = isinstance(value, int) and not isinstance(value, bool)
        if not integer or value < self.lo:
            return f"an integer >= {self.lo}"
        if value > self.hi:
            return f"an integer <= {self.hi}, {self.meaning}"
        return None


#: Threads (rayon) or worker processes started for one command.
WORKERS = Bound("workers", 1, 1024, "the most threads uamkit starts")
#: Rayon threads per chunk on a Dask worker.
THREADS = Bound("threads", 1, 1024, "the most threads uamkit starts")
#: Samples of a sweep, a campaign or a tuning run (tuning and validation sets).
SAMPLES = Bound("samples", 1, 10_000_000, "the most samples of one run")
#: Samples per chunk of a campaign.
CHUNK_SIZE = Bound("chunk_size", 1, 10_000_000, "the most samples of one run")
#: Finished trials of a tuning study.
TRIALS = Bound("trials", 1, 100_000, "the most trials of one study")
#: Trials per batch of a tuning study (each one controller of the batch's campaign).
PARALLEL = Bound("parallel", 1, 1024, "the most trials of one batch")
#: Bootstrap resamples of a campaign report's intervals (``report.bootstrap``).
BOOTSTRAP = Bound("bootstrap", 100, 1_000_000, "the most resamples of one report")
#: Worst samples a campaign report lists (``report.worst``).
WORST = Bound("worst", 0, 1000, "the most samples one report lists")
#: Frames of one animation (duration × fps / speed + 1).
FRAMES = Bound("frames", 1, 100_000, "the most frames of one animation")


#: The bound of each count by the name the Python functions give the argument and the
#: command line its option (``chunk_size``, ``--chunk-size``).
COUNTS: Mapping[str, Bound] = {
    "workers": WORKERS, "threads": THREADS, "chunk_size": CHUNK_SIZE,
    "samples": SAMPLES, "validate": SAMPLES, "campaign_samples": SAMPLES,
    "tuned_samples": SAMPLES, "trials": TRIALS, "tuned_trials": TRIALS,
    "parallel": PARALLEL,
}  # fmt: skip


def outside(counts: Mapping[str, Any]) -> tuple[str, Any, str] | None:
    """The first of ``counts`` (values by their name in :data:`COUNTS`, ``None`` where
    not given) outside its bound, as ``(name, value, what is expected in words)``;
    ``None`` when every one lies inside. Each caller words the refusal its own way.

    >>> outside({"samples": None, "workers": 8, "trials": 0, "parallel": 0})
    ('trials', 0, 'an integer >= 1')
    >>> outside({"workers": 8}) is None
    True
    """
    for name, value in counts.items():
        expected = None if value is None else COUNTS[name].expected(value)
        if expected is not None:
            return name, value, expected
    return None


def check(field: str, value: Any, bound: Bound) -> int:
    """``value`` if it is an integer inside ``bound``; else raises :class:`LimitError`
    naming ``field``, the value and the accepted range."""
    expected = bound.expected(value)
    if expected is not None:
        shown = repr(value) if isinstance(value, float | str) else str(value)
        if isinstance(value, bool):
            shown = "true" if value else "false"
        raise LimitError(
            f"invalid value for `{field}`: {shown} (expected {expected})",
            field=field,
            value=shown,
            expected=expected,
        )
    return int(value)
