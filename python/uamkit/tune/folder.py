"""The output folder of a tuning run and its resume rule.

```
DIR/tune.json      kind "tune": the controller, the campaign's identity, the objective,
                   the search space, the seeds, sample counts and sampler (atomic write)
DIR/journal.log    the optuna study (JournalStorage, append-only: an interruption
                   keeps every finished trial)
DIR/report/        best.toml, convergence.png, importance.csv, trials.csv,
                   report.md, result.json (one staged folder, written at the end)
```

``--resume`` continues the study in ``DIR`` when ``tune.json`` matches (everything but
the number of trials); without it a folder that holds a study is refused, and so is a
folder with files uamkit did not write.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamkit.output import write_atomic
from uamkit.tune.errors import TuneError

__all__ = ["CONFIG", "JOURNAL", "REPORT", "open_folder"]

CONFIG = "tune.json"
JOURNAL = "journal.log"
REPORT = "report"
_OURS = {CONFIG, JOURNAL, f"{JOURNAL}.lock", REPORT}


def open_folder(out: str | os.PathLike[str], config: Mapping[str, Any], resume: bool) -> Path:
    """Prepares ``out`` for the study described by ``config`` (see the module docs) and
    returns it; raises :class:`TuneError` for a folder that cannot be used."""
    folder = Path(out)
    if folder.exists() and not folder.is_dir():
        raise TuneError(f"output folder '{folder}' is a file (expected a folder)")
    folder.mkdir(parents=True, exist_ok=True)
    names = {p.name for p in folder.iterdir() if not p.name.startswith(".")}
    foreign = sorted(names - _OURS)
    if foreign:
        raise TuneError(
            f"output folder '{folder}' holds files uamkit did not write: {', '.join(foreign)} "
            "(expected an empty folder or a tuning folder)"
        )
    path = folder / CONFIG
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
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
    write_atomic(path, json.dumps(dict(config), indent=2, sort_keys=True) + "\n")
    return folder
