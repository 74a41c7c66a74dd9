"""The output folder of a tuning run and its resume rule.

```
DIR/tune.json      kind "tune": the controller, the campaign's identity, the objective,
                   the search space, the seeds, sample counts and sampler (atomic write)
                   and, after every batch, how many trials have finished
DIR/journal.log    the optuna study (:mod:`uamkit.tune.journal`, append-only: an
                   interruption or a full disk keeps every finished trial; verified on
                   resume)
DIR/report/        best.toml, convergence.png, importance.csv, trials.csv,
                   report.md, result.json (one staged folder, written at the end)
```

``--resume`` continues the study in ``DIR`` when ``tune.json`` matches (everything but
the number of trials); without it a folder that holds a study is refused, and so is a
folder of another kind (:func:`uamkit.output.check_kind`) or with files uamkit did not
write. The run holds the folder's writer lock (:func:`uamkit.output.writer_lock`).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamkit.output import check_kind, folder_kind, write_atomic
from uamkit.tune.errors import TuneError

__all__ = [
    "CONFIG",
    "FINISHED",
    "JOURNAL",
    "REPORT",
    "open_folder",
    "record_finished",
    "recorded_finished",
]

CONFIG = "tune.json"
JOURNAL = "journal.log"
REPORT = "report"
#: The key of ``tune.json`` that records the finished trials (not part of the identity).
FINISHED = "finished"
_OURS = {CONFIG, JOURNAL, f"{JOURNAL}.lock", REPORT}


def open_folder(out: str | os.PathLike[str], config: Mapping[str, Any], resume: bool) -> Path:
    """Prepares ``out`` for the study described by ``config`` (see the module docs) and
    returns it; raises :class:`TuneError` for a folder that cannot be used."""
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise TuneError(f"output folder '{folder}' is a file (expected a folder)")
    try:  # an unusable folder is bad input, as for `uamkit run --out`
        folder.mkdir(parents=True, exist_ok=True)
        names = {p.name for p in folder.iterdir() if not p.name.startswith(".")}
    except OSError as exc:
        raise TuneError(f"cannot create output folder '{folder}': {exc.strerror or exc}") from exc
    if folder_kind(folder) not in (None, "tune"):  # a campaign, a run, ...: never replaced
        check_kind(folder, "tune")
    foreign = sorted(names - _OURS)
    if foreign:
        raise TuneError(
            f"output folder '{folder}' holds files uamkit did not write: {', '.join(foreign)} "
            "(expected an empty folder or a tuning folder)"
        )
    path = folder / CONFIG
    if path.exists():
        old = _read_config(path)
        if not resume:
            raise TuneError(
                f"output folder '{folder}' already holds a tuning study "
                "(continue it with --resume, or choose another folder)"
            )
        for key, value in config.items():
            if old.get(key) != value:
                raise TuneError(
                    f"cannot resume the study in '{folder}': its `{key}` differs "
                    f"(stored {json.dumps(old.get(key))}, now {json.dumps(value)})"
                )
        return folder
    if JOURNAL in names:
        raise TuneError(f"output folder '{folder}' holds a journal without {CONFIG}")
    try:
        write_atomic(path, json.dumps(dict(config), indent=2, sort_keys=True) + "\n")
    except OSError as exc:
        raise TuneError(f"output folder '{folder}' is not writable: {exc.strerror or exc}") from exc
    return folder


def _read_config(path: Path) -> dict[str, Any]:
    """``tune.json``, verified to be a JSON object (else one line, bad input)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else " ".join(str(exc).split())
        raise TuneError(
            f"cannot read '{path}': {reason} (expected the study's identity, as written by "
            "uamkit tune)"
        ) from None
    if not isinstance(doc, dict) or doc.get("kind") != "tune":
        raise TuneError(
            f"cannot read '{path}': not a tuning study's identity (expected a JSON object "
            'with "kind": "tune")'
        )
    return doc


def recorded_finished(folder: Path) -> int:
    """The finished trials ``tune.json`` records (0 before the first batch)."""
    if not (folder / CONFIG).exists():
        return 0
    value = _read_config(folder / CONFIG).get(FINISHED, 0)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise TuneError(
            f"cannot read '{folder / CONFIG}': `{FINISHED}` is {json.dumps(value)} (expected an "
            "integer >= 0)"
        )
    return value


def record_finished(folder: Path, finished: int) -> None:
    """Records in ``tune.json`` that ``finished`` trials are in the journal (atomic): a
    journal found holding fewer on resume is refused."""
    path = folder / CONFIG
    doc = _read_config(path)
    if doc.get(FINISHED) != finished:
        doc[FINISHED] = finished
        write_atomic(path, json.dumps(doc, indent=2, sort_keys=True) + "\n")
