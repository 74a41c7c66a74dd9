"""Prints SHA-256 hashes of what uamkit computes, to show that a refactor changed nothing.

Hashes the CSV log and the summary of every shipped scenario x native controller (at full
length), the outputs of the plant and controller FMUs (FMI 2 and 3, run by fmpy with
their default parameters), an SSP co-simulation, and the rows of a small paired campaign.
Run it before and after a change and ``diff`` the two outputs::

    .venv/bin/python scripts/behaviour_hashes.py > before.txt
    ...
    .venv/bin/python scripts/behaviour_hashes.py > after.txt && diff before.txt after.txt
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

import uamkit


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _arrays(values: dict[str, np.ndarray]) -> bytes:
    parts = []
    for name in sorted(values):
        a = np.ascontiguousarray(np.asarray(values[name], dtype=np.float64))
        parts.append(name.encode() + a.tobytes())
    return b"".join(parts)


def runs() -> None:
    for scenario in uamkit.scenarios():
        for controller in uamkit.controllers():
            try:
                r = uamkit.simulate(scenario, controller)
            except uamkit.UamkitError as e:
                print(f"run {scenario} {controller} error {_digest(str(e).encode())}")
                continue
            with tempfile.TemporaryDirectory() as d:
                path = Path(d) / "log.csv"
                r.to_csv(path)
                csv = path.read_bytes()
            # one hash per summary key: a change that adds metrics keeps the old lines
            for key, value in sorted(r.summary().items()):
                text = json.dumps(value, sort_keys=True).encode()
                print(f"run {scenario} {controller} summary.{key} {_digest(text)}")
            print(f"run {scenario} {controller} csv {_digest(csv)}")


def fmus() -> None:
    from fmpy import simulate_fmu

    from uamkit.fmu import build_fmu

    with tempfile.TemporaryDirectory() as d:
        for fmi in (2, 3):
            for model in ("plant", "controller", "reference"):
                path = build_fmu(fmi_version=fmi, model=model, out_dir=d)
                res = simulate_fmu(str(path), stop_time=2.0, output_interval=0.01)
                # one hash per output: a change that adds outputs keeps the old lines
                for n in sorted(res.dtype.names):
                    print(f"fmu {model} fmi{fmi} output {n} {_digest(_arrays({n: res[n]}))}")


def ssp() -> None:
    from uamkit.ssp import simulate_system, write_system

    with tempfile.TemporaryDirectory() as d:
        path = write_system("hover", Path(d) / "hover.ssp")
        res = simulate_system(path, stop_time=2.0)
        values = {k: v for k, v in vars(res).items() if isinstance(v, np.ndarray)}
        if not values:
            values = {k: np.asarray(v) for k, v in res.__dict__.items()}
        print(f"ssp hover {_digest(_arrays(values))}")


def campaign() -> None:
    import pyarrow.parquet as pq

    from uamkit import study

    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "c"
        study.run("paper-s1-payload", out, samples=6, chunk_size=3)
        tables = sorted((out / "data").rglob("*.parquet"))
        data = [pq.read_table(t).to_pydict() for t in tables]
        for column in sorted(data[0]):  # one hash per column: new columns add lines
            text = json.dumps([d[column] for d in data]).encode()
            print(f"campaign paper-s1-payload {column} {_digest(text)}")


def main() -> int:
    for part in (runs, fmus, ssp, campaign):
        try:
            part()
        except Exception as e:  # a part that cannot run says so in the output
            print(f"{part.__name__} failed: {type(e).__name__}: {e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
