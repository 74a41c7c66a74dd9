"""The PEP 517 build backend of uamkit: maturin's, plus the FMU library.

maturin builds the Python extension (``rust/uamkit-py``); the FMU library is a second
cdylib (``fmu/``, crate ``uamkit-fmu``) that maturin does not build. This backend runs
``cargo build --release --locked -p uamkit-fmu`` and copies the library into
``python/uamkit/_fmu/`` before handing over to maturin, whose ``[tool.maturin] include``
puts that folder into the wheel. So ``pip install .``, ``pip wheel .``,
``python -m build`` (wheel, or sdist then wheel) and an editable install all ship the
library, and ``uamkit fmu build`` works outside the source tree.

``maturin build`` / ``maturin develop`` called directly do not go through this backend:
run ``python scripts/uamkit_build_backend.py`` first (it builds and copies the library),
then the wheel maturin builds includes it.

Every other hook is maturin's own.
"""

from __future__ import annotations

import os
import platform
import re
import shutil
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def _library_name() -> str:
    """cargo's file name of the ``uamkit-fmu`` cdylib on this platform."""
    system = platform.system()
    if system == "Windows":
        return "uamkit_fmu.dll"
    if system == "Darwin":
        return "libuamkit_fmu.dylib"
    return "libuamkit_fmu.so"


def _ensure_fmu_member() -> bool:
    """In an unpacked sdist, put ``fmu`` back into the workspace members (True when it
    did): maturin's sdist keeps only the crates the extension depends on (and trims
    ``Cargo.lock`` to them), and the FMU crate inherits its version and lints from the
    workspace."""
    manifest = ROOT / "Cargo.toml"
    text = manifest.read_text(encoding="utf-8")
    m = re.search(r"^members\s*=\s*\[(.*?)\]", text, flags=re.S | re.M)
    if m is None or re.search(r"[\"']fmu[\"']", m.group(1)) or not (ROOT / "fmu").is_dir():
        return False
    members = m.group(1).rstrip().rstrip(",")
    fixed = text[: m.start(1)] + members + ', "fmu"' + text[m.end(1) :]
    manifest.write_text(fixed, encoding="utf-8")
    return True


def build_fmu_library() -> Path:
    """Builds the FMU library (release) and copies it to ``python/uamkit/_fmu/``;
    returns the copy. Raises RuntimeError when cargo is missing or fails."""
    cargo = os.environ.get("CARGO") or shutil.which("cargo")
    if cargo is None:
        raise RuntimeError(
            "building uamkit needs cargo (Rust) on PATH: it compiles the extension and the "
            "FMU library (crate uamkit-fmu)"
        )
    # A checkout builds exactly what Cargo.lock pins; an sdist's trimmed lock file gains
    # the FMU crate's entry (its dependencies are the extension's).
    locked = [] if _ensure_fmu_member() else ["--locked"]
    cmd = [cargo, "build", "--release", *locked, "-p", "uamkit-fmu"]
    done = subprocess.run(cmd, cwd=ROOT, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd[1:])}` failed in {ROOT} (exit {done.returncode})")
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    if not target.is_absolute():
        target = ROOT / target
    built = target / "release" / _library_name()
    if not built.is_file():
        raise RuntimeError(f"cargo reported success but {built} does not exist")
    dest = ROOT / "python" / "uamkit" / "_fmu" / _library_name()
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copy2(built, dest)
    return dest


def _maturin() -> Any:
    import maturin

    return maturin


def build_wheel(
    wheel_directory: str,
    config_settings: Mapping[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """PEP 517 ``build_wheel``: the FMU library, then maturin's wheel."""
    build_fmu_library()
    name: str = _maturin().build_wheel(wheel_directory, config_settings, metadata_directory)
    return name


def build_editable(
    wheel_directory: str,
    config_settings: Mapping[str, Any] | None = None,
    metadata_directory: str | None = None,
) -> str:
    """PEP 660 ``build_editable``: the FMU library, then maturin's editable wheel."""
    build_fmu_library()
    name: str = _maturin().build_editable(wheel_directory, config_settings, metadata_directory)
    return name


def build_sdist(sdist_directory: str, config_settings: Mapping[str, Any] | None = None) -> str:
    """PEP 517 ``build_sdist``: maturin's (the FMU crate is included by
    ``[tool.maturin] include``)."""
    name: str = _maturin().build_sdist(sdist_directory, config_settings)
    return name


def get_requires_for_build_wheel(config_settings: Mapping[str, Any] | None = None) -> list[str]:
    req: list[str] = _maturin().get_requires_for_build_wheel(config_settings)
    return req


def get_requires_for_build_editable(
    config_settings: Mapping[str, Any] | None = None,
) -> list[str]:
    maturin = _maturin()
    hook = getattr(maturin, "get_requires_for_build_editable", None)
    req: list[str] = (hook or maturin.get_requires_for_build_wheel)(config_settings)
    return req


def get_requires_for_build_sdist(config_settings: Mapping[str, Any] | None = None) -> list[str]:
    req: list[str] = _maturin().get_requires_for_build_sdist(config_settings)
    return req


def prepare_metadata_for_build_wheel(
    metadata_directory: str, config_settings: Mapping[str, Any] | None = None
) -> str:
    name: str = _maturin().prepare_metadata_for_build_wheel(metadata_directory, config_settings)
    return name


if __name__ == "__main__":
    try:
        print(f"wrote {build_fmu_library()}")
    except RuntimeError as exc:
        print(f"uamkit_build_backend: error: {exc}", file=sys.stderr)
        sys.exit(1)
