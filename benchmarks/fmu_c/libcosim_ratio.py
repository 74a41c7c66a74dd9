"""Per-step cost of the plant FMU against the trivial FMU in libcosim, the independent
C++ master of the SSP checks (issue 27 item 5 measured there): each FMU alone in an
execution at a 1 ms step, ``step(n)`` timed, plant and trivial rounds alternating; the
median over rounds of the mean per step. Run by hand (not in CI), see BENCHMARKS.md::

    PYTHONPATH=python .venv/bin/python benchmarks/fmu_c/libcosim_ratio.py [rounds] [steps]
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from libcosimpy.CosimExecution import CosimExecution  # type: ignore[import-untyped]
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # type: ignore[import-untyped]
from libcosimpy.CosimSlave import CosimLocalSlave  # type: ignore[import-untyped]

from uamkit.fmu import build_fmu


def _execution(path: Path, name: str) -> CosimExecution:
    ex = CosimExecution.from_step_size(step_size=1_000_000)  # ns
    ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=name))
    return ex


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 15
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    log_output_level(CosimLogLevel.ERROR)
    out = Path(tempfile.mkdtemp())
    runs = {m: _execution(build_fmu(2, m, out), m) for m in ("plant", "trivial")}
    per: dict[str, list[float]] = {m: [] for m in runs}
    for _ in range(rounds):
        for m, ex in runs.items():
            t0 = time.perf_counter_ns()
            ex.step(steps)
            per[m].append((time.perf_counter_ns() - t0) / steps)
    p, q = (statistics.median(per[m]) for m in ("plant", "trivial"))
    print(
        f"libcosim, FMI 2, doStep of 1 ms: plant {p:.0f} ns, trivial {q:.0f} ns, "
        f"ratio {p / q:.2f} (median of {rounds} rounds of {steps} steps)"
    )


if __name__ == "__main__":
    main()
