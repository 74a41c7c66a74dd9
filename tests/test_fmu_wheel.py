"""Every install ships the FMU library (issue 13, item 8): a wheel built through the
package's PEP 517 backend (``pip wheel .``) contains ``uamkit/_fmu/``, and installed into
a fresh venv it builds and simulates an FMU from a folder outside the checkout, with no
``UAMKIT_FMU_LIBRARY`` and no cargo on PATH.

Slow (a release build of the extension plus a venv with the dependencies, 1–3 min on 2
busy cores): it runs only with ``UAMKIT_WHEEL_TEST=1``."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    os.environ.get("UAMKIT_WHEEL_TEST") != "1",
    reason="slow wheel build and fresh venv: set UAMKIT_WHEEL_TEST=1",
)

SCRIPT = """
import shutil, sys
from pathlib import Path
import uamkit.fmu
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
assert shutil.which("cargo") is None, "cargo must not be reachable"
lib = uamkit.fmu.fmu_library(build=False)
assert "site-packages" in str(lib), lib
for fmi in (2, 3):
    path = uamkit.fmu.build_fmu(fmi, "plant", "fmus")
    assert validate_fmu(str(path)) == [], path
    res = simulate_fmu(str(path), stop_time=2.0, output=["X[3]"])
    print(fmi, float(res["time"][-1]), abs(float(res["X[3]"][-1])))
"""


def test_a_wheel_ships_the_fmu_library_and_works_outside_the_checkout(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "UAMKIT_FMU_LIBRARY"}
    wheels = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(wheels)],
        check=True,
        env=env,
        timeout=1200,
    )
    (wheel,) = wheels.glob("uamkit-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert any(n.startswith("uamkit/_fmu/") and "uamkit_fmu" in n for n in names), names
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "-q", str(wheel), "fmpy>=0.3.20"],
        check=True,
        env=env,
        timeout=900,
    )
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    no_cargo = {**env, "PATH": str(venv / "bin") + os.pathsep + "/usr/bin:/bin"}
    p = subprocess.run(
        [str(py), "-c", SCRIPT],
        cwd=outside,
        env=no_cargo,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    rows = [line.split() for line in p.stdout.strip().splitlines()]
    assert [r[0] for r in rows] == ["2", "3"]
    for _, t_end, z in rows:
        assert float(t_end) == pytest.approx(2.0)
        assert float(z) < 0.1  # hover trim: only the arm's reaction moves it (Eq. 48)
    cli = subprocess.run(
        [str(venv / "bin" / "uamkit"), "fmu", "build", "--model", "reference", "--out", "f"],
        cwd=outside,
        env=no_cargo,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert cli.returncode == 0, cli.stderr
    assert (outside / "f" / "uamkit_reference_fmi2.fmu").is_file()
