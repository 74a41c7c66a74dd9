"""uamkit.progress: the one style of the front ends' progress bars."""

from __future__ import annotations

import io
import sys

import pytest

from uamkit import progress
from uamkit.progress import progress_bar


def test_a_bar_is_drawn_on_stderr_only_when_enabled(monkeypatch: pytest.MonkeyPatch) -> None:
    err = io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    with progress_bar(3, "sweep", "run", False) as bar:
        bar.update(3)
    assert err.getvalue() == ""
    with progress_bar(3, "sweep", "run", True, initial=1) as bar:
        assert bar.n == 1
        bar.update(2)
    text = err.getvalue()
    assert text.startswith("\rsweep:") and "1/3" in text and "run/s" in text
    assert text.rsplit("\r", 2)[-2].strip() == ""  # cleared when done (leave=False)


def test_the_bar_arguments(monkeypatch: pytest.MonkeyPatch) -> None:
    made: list[dict[str, object]] = []
    monkeypatch.setattr(progress, "tqdm", lambda **kw: made.append(kw))
    progress_bar(5, "reproduce", "step", True, leave=True)
    assert made == [
        {
            "total": 5,
            "initial": 0,
            "desc": "reproduce",
            "unit": "step",
            "file": sys.stderr,
            "disable": False,
            "leave": True,
        }
    ]
