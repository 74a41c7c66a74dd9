"""The tuning folder (python/uamkit/tune/folder.py): one writer at a time, and a folder of
another kind is never taken over (issue 28, findings 1 and 13)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from uamkit import tune
from uamkit.output import OutputFolderError, writer_lock


def test_a_second_writer_of_a_tuning_folder_is_refused_and_nothing_is_written(
    tmp_path: Path,
) -> None:
    out = tmp_path / "t"
    with writer_lock(out), pytest.raises(OutputFolderError) as info:
        tune.tune("se3", scenario="hover", out=out, trials=1, samples=1)
    assert "is being written by another uamkit process" in str(info.value)
    assert not out.exists() or not any(out.iterdir())


def test_a_campaign_folder_is_not_taken_over_by_tune(tmp_path: Path) -> None:
    out = tmp_path / "c"
    out.mkdir()
    manifest = {"kind": "study", "format": 1}
    (out / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(OutputFolderError) as info:
        tune.tune("se3", scenario="hover", out=out, trials=1, samples=1)
    assert "folder of kind 'study' is never replaced by one of kind 'tune'" in str(info.value)
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json"]
