"""The FMU packaging helpers (SPEC §7) one by one: platform tuples, binaries folders and
library names for every platform the module knows, the argument checks and their exact
messages, where the library is looked up (environment, shipped copy, source checkout,
cargo) and what each step says when it fails, and what an FMU archive holds (found by
mutation testing: the FMU tests only build host FMUs from the shipped library)."""

from __future__ import annotations

import ctypes
import os
import platform
import re
import shutil
import stat
import zipfile
from pathlib import Path

import pytest

from uamkit import fmu
from uamkit.fmu import (
    FMI_VERSIONS,
    MODELS,
    PLATFORMS,
    binary_path,
    build_fmu,
    fmu_library,
    host_platform,
    library_name,
    model_description,
    model_identifier,
)

KNOWN = (
    "x86_64-linux, x86-linux, aarch64-linux, x86_64-windows, x86-windows, "
    "aarch64-windows, x86_64-darwin, aarch64-darwin"
)


@pytest.fixture(scope="module")
def library() -> Path:
    return fmu_library()


def test_the_constants() -> None:
    assert FMI_VERSIONS == (2, 3)
    assert MODELS == ("plant", "controller", "trivial", "reference")
    assert ", ".join(PLATFORMS) == KNOWN
    assert fmu.LIBRARY_NAME == "libuamkit_fmu.so"  # this machine: Linux


def test_host_platform_of_every_spelling() -> None:
    cases = {
        ("Linux", "x86_64"): "x86_64-linux",
        ("linux", "AMD64"): "x86_64-linux",
        ("Windows", "amd64"): "x86_64-windows",
        ("Windows", "i386"): "x86-windows",
        ("Linux", "i686"): "x86-linux",
        ("Windows", "x86"): "x86-windows",
        ("Linux", "aarch64"): "aarch64-linux",
        ("Darwin", "arm64"): "aarch64-darwin",
        ("DARWIN", "X86_64"): "x86_64-darwin",
        ("Windows", "ARM64"): "aarch64-windows",
    }
    for (system, machine), want in cases.items():
        assert host_platform(system, machine) == want, (system, machine)
    for system, machine in [("SunOS", "x86_64"), ("Linux", "sparc"), ("FreeBSD", "riscv64")]:
        msg = f"no FMI platform for {system} {machine} (known: {KNOWN})"
        with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
            host_platform(system, machine)


def test_host_platform_defaults_to_this_machine(monkeypatch: pytest.MonkeyPatch) -> None:
    assert host_platform() == "x86_64-linux"
    monkeypatch.setattr(platform, "system", lambda: "Darwin")
    monkeypatch.setattr(platform, "machine", lambda: "arm64")
    assert host_platform() == "aarch64-darwin"
    assert host_platform(machine="x86_64") == "x86_64-darwin"
    assert host_platform(system="Windows") == "aarch64-windows"
    monkeypatch.setattr(platform, "system", lambda: "Plan9")
    msg = f"no FMI platform for Plan9 arm64 (known: {KNOWN})"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        host_platform()
    msg = f"no FMI platform for Plan9 mips (known: {KNOWN})"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        host_platform(machine="mips")
    # Without a known host, the module's library name falls back to the Linux one.
    assert fmu._host_library_name() == "libuamkit_fmu.so"
    monkeypatch.setattr(platform, "system", lambda: "Windows")
    assert fmu._host_library_name() == "uamkit_fmu.dll"
    monkeypatch.setattr(platform, "system", lambda: "Darwin")
    assert fmu._host_library_name() == "libuamkit_fmu.dylib"


def test_binary_paths_of_every_platform_and_version() -> None:
    folders2 = {
        "x86_64-linux": "linux64",
        "x86-linux": "linux32",
        "x86_64-windows": "win64",
        "x86-windows": "win32",
        "x86_64-darwin": "darwin64",
        "aarch64-darwin": "darwin64",
    }
    suffix = {"linux": ".so", "windows": ".dll", "darwin": ".dylib"}
    for plat in PLATFORMS:
        ext = suffix[plat.split("-")[1]]
        for model in MODELS:
            name = f"uamkit_{model}{ext}"
            assert binary_path(3, model, plat) == f"binaries/{plat}/{name}"
            if plat in folders2:
                assert binary_path(2, model, plat) == f"binaries/{folders2[plat]}/{name}"
            else:
                msg = f"FMI 2.0 defines no binaries folder for {plat}: build an FMI 3 FMU"
                with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
                    binary_path(2, model, plat)
    assert binary_path(2, "plant") == "binaries/linux64/uamkit_plant.so"
    assert binary_path(3, "trivial") == "binaries/x86_64-linux/uamkit_trivial.so"
    msg = f"platform must be one of {KNOWN}, got 'riscv-linux'"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        binary_path(3, "plant", "riscv-linux")
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 1$"):
        binary_path(1, "plant", "x86_64-linux")
    with pytest.raises(ValueError, match="^model must be one of"):
        binary_path(2, "arm", "x86_64-linux")


def test_library_names_of_every_platform() -> None:
    for plat in PLATFORMS:
        os_name = plat.split("-")[1]
        want = {
            "linux": "libuamkit_fmu.so",
            "windows": "uamkit_fmu.dll",
            "darwin": "libuamkit_fmu.dylib",
        }[os_name]
        assert library_name(plat) == want, plat
    assert library_name("riscv-plan9") == "libuamkit_fmu.so"
    assert library_name() == "libuamkit_fmu.so"


def test_model_identifiers_and_argument_checks() -> None:
    assert [model_identifier(m) for m in MODELS] == [
        "uamkit_plant",
        "uamkit_controller",
        "uamkit_trivial",
        "uamkit_reference",
    ]
    for bad in ("arm", "Plant", "", None, 2):
        msg = f"model must be one of plant, controller, trivial, reference, got {bad!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            model_identifier(bad)  # type: ignore[arg-type]
    assert fmu._check_model("plant") == "plant"
    assert fmu._check_fmi(2) == 2 and fmu._check_fmi(3) == 3
    for bad_fmi in (True, False, 1, 4, 2.0, "2", None):
        msg = f"fmi_version must be one of 2, 3, got {bad_fmi!r}"
        with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
            fmu._check_fmi(bad_fmi)


# ------------------------------------------------------------------ the library


def _checkout(root: Path, name: str = "uamkit-fmu") -> Path:
    (root / "fmu").mkdir(parents=True)
    (root / "fmu" / "Cargo.toml").write_text(f'[package]\nname = "{name}"\n', encoding="utf-8")
    return root


def test_the_source_root_is_found_beside_the_package_or_above_the_cwd(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    repo = _checkout(tmp_path / "repo")
    monkeypatch.setattr(fmu, "__file__", str(repo / "python" / "uamkit" / "fmu.py"))
    elsewhere = tmp_path / "elsewhere" / "deep"
    elsewhere.mkdir(parents=True)
    monkeypatch.chdir(elsewhere)
    assert fmu._source_root() == repo.resolve()
    # Another crate's manifest, or a folder named Cargo.toml, is not the checkout.
    other = _checkout(tmp_path / "other", name="uamkit-core")
    monkeypatch.setattr(fmu, "__file__", str(other / "python" / "uamkit" / "fmu.py"))
    assert fmu._source_root() is None
    odd = tmp_path / "odd"
    (odd / "fmu" / "Cargo.toml").mkdir(parents=True)
    monkeypatch.setattr(fmu, "__file__", str(odd / "python" / "uamkit" / "fmu.py"))
    assert fmu._source_root() is None
    # Above the working directory, or the working directory itself.
    work = _checkout(tmp_path / "work")
    (work / "a" / "b").mkdir(parents=True)
    monkeypatch.chdir(work / "a" / "b")
    assert fmu._source_root() == work.resolve()
    monkeypatch.chdir(work)
    assert fmu._source_root() == work.resolve()


@pytest.fixture
def no_shipped_library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The module as if installed without its library, in a source checkout at the
    returned path; no $UAMKIT_FMU_LIBRARY."""
    repo = _checkout(tmp_path / "repo")
    monkeypatch.setattr(fmu, "__file__", str(repo / "python" / "uamkit" / "fmu.py"))
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("UAMKIT_FMU_LIBRARY", raising=False)
    return repo


def _fake_cargo(tmp: Path, code: int, built: Path | None) -> Path:
    log = tmp / "cargo.log"
    script = tmp / "bin" / "cargo"
    script.parent.mkdir(exist_ok=True)
    make = f"mkdir -p {built.parent} && touch {built}\n" if built is not None else ""
    script.write_text(f'#!/bin/sh\necho "$PWD $*" >> {log}\n{make}exit {code}\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)
    return script


def test_the_library_from_the_environment(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, library: Path
) -> None:
    fake = tmp_path / "lib.so"
    fake.write_bytes(b"x")
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", str(fake))
    assert fmu_library() == fake and fmu_library(build=False) == fake
    missing = tmp_path / "missing.so"
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", str(missing))
    with pytest.raises(
        FileNotFoundError, match=f"^UAMKIT_FMU_LIBRARY={re.escape(str(missing))} does not exist$"
    ):
        fmu_library()
    monkeypatch.setenv("UAMKIT_FMU_LIBRARY", "")
    assert fmu_library() == library
    monkeypatch.delenv("UAMKIT_FMU_LIBRARY")
    shipped = Path(fmu.__file__).resolve().parent / "_fmu" / "libuamkit_fmu.so"
    assert fmu_library() == shipped == library


def test_without_the_shipped_library_outside_a_checkout(
    no_shipped_library: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(fmu, "_source_root", lambda: None)
    shipped = no_shipped_library.resolve() / "python" / "uamkit" / "_fmu" / "libuamkit_fmu.so"
    msg = (
        f"the FMU library is not installed ({shipped} is missing) and this is not a "
        "source checkout; reinstall uamkit with scripts/install.sh, which builds it"
    )
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library()


def test_in_a_checkout_cargo_builds_the_library(
    no_shipped_library: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root = no_shipped_library.resolve()
    built = root / "target" / "release" / "libuamkit_fmu.so"
    shipped = root / "python" / "uamkit" / "_fmu" / "libuamkit_fmu.so"
    # build=False: only the built file counts.
    msg = f"{built} is missing: run `cargo build --release -p uamkit-fmu`"
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library(build=False)
    # No cargo on PATH.
    monkeypatch.setattr(shutil, "which", lambda name: None)
    msg = f"{shipped} is missing and cargo is not on PATH to build it"
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(msg)}$"):
        fmu_library()
    # cargo fails.
    cargo = _fake_cargo(tmp_path, 3, None)
    asked: list[str] = []

    def which(name: str) -> str:
        asked.append(name)
        return str(cargo)

    monkeypatch.setattr(shutil, "which", which)
    msg = f"`cargo build --release -p uamkit-fmu` failed in {root} (exit 3)"
    with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
        fmu_library(build=True)
    assert asked == ["cargo"]
    # cargo succeeds without producing the library: said so.
    (tmp_path / "cargo.log").unlink()
    _fake_cargo(tmp_path, 0, None)
    with pytest.raises(FileNotFoundError, match=re.escape(f"{built} is missing")):
        fmu_library()
    # cargo builds it (the default is to build), in the checkout, with these arguments.
    (tmp_path / "cargo.log").unlink()
    _fake_cargo(tmp_path, 0, built)
    assert fmu_library() == built
    log = (tmp_path / "cargo.log").read_text().splitlines()
    assert log == [f"{root} build --release -p uamkit-fmu"]
    assert fmu_library(build=False) == built
    assert len((tmp_path / "cargo.log").read_text().splitlines()) == 1


# ------------------------------------------------------------------ descriptions


def test_model_descriptions_come_from_the_library(library: Path) -> None:
    lib = ctypes.CDLL(str(library))
    for fmi in FMI_VERSIONS:
        for model in MODELS:
            xml = model_description(fmi, model, library=library)
            assert xml.startswith('<?xml version="1.0" encoding="UTF-8"?>'), (fmi, model)
            assert f'fmiVersion="{fmi}.0"' in xml and f'modelName="uamkit_{model}"' in xml
            assert xml.rstrip().endswith("</fmiModelDescription>")
            assert xml == fmu._describe(lib, 0, fmi, model)
            html = fmu._describe(lib, 1, fmi, model)
            assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
            assert f"<h1>uamkit_{model} (FMI {fmi}.0 Co-Simulation)</h1>" in html
    assert model_description() == model_description(2, "plant", library=str(library))
    for what, fmi, model in [(0, 2, "arm"), (0, 4, "plant"), (1, 3, "arm")]:
        msg = f"the FMU library cannot describe {model!r} for FMI {fmi}"
        with pytest.raises(RuntimeError, match=f"^{re.escape(msg)}$"):
            fmu._describe(lib, what, fmi, model)
    # The arguments are checked before the library is loaded.
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 1$"):
        model_description(1, "plant", library="/nonexistent.so")
    with pytest.raises(ValueError, match="^model must be one of"):
        model_description(2, "arm", library="/nonexistent.so")
    with pytest.raises(OSError):
        model_description(2, "plant", library="/nonexistent.so")


@pytest.mark.parametrize("fmi", FMI_VERSIONS)
def test_an_fmu_holds_its_description_library_and_documentation(
    tmp_path: Path, library: Path, fmi: int
) -> None:
    lib = ctypes.CDLL(str(library))
    out = tmp_path / "a" / "b"
    for model in MODELS:
        path = build_fmu(fmi, model, out, library=library)
        assert path == out / f"uamkit_{model}_fmi{fmi}.fmu"
        folder = "linux64" if fmi == 2 else "x86_64-linux"
        with zipfile.ZipFile(path) as zf:
            assert sorted(zf.namelist()) == sorted(
                [
                    "modelDescription.xml",
                    f"binaries/{folder}/uamkit_{model}.so",
                    "documentation/index.html",
                ]
            )
            assert zf.read("modelDescription.xml").decode() == fmu._describe(lib, 0, fmi, model)
            assert zf.read("documentation/index.html").decode() == fmu._describe(lib, 1, fmi, model)
            assert zf.read(f"binaries/{folder}/uamkit_{model}.so") == library.read_bytes()
            assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zf.infolist())
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"uamkit_{m}_fmi{fmi}.fmu" for m in MODELS
    )


def test_build_fmu_defaults_and_the_host_platform_by_name(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, library: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    path = build_fmu()
    assert path == Path("uamkit_plant_fmi2.fmu")
    with zipfile.ZipFile(path) as zf:
        assert "binaries/linux64/uamkit_plant.so" in zf.namelist()
        assert zf.read("modelDescription.xml").decode() == model_description(2, "plant")
    named = build_fmu(3, "trivial", "x", platform_tuple="x86_64-linux")
    with zipfile.ZipFile(named) as zf:
        assert zf.read("binaries/x86_64-linux/uamkit_trivial.so") == library.read_bytes()
    with pytest.raises(ValueError, match="^fmi_version must be one of 2, 3, got 4$"):
        build_fmu(4, "plant", tmp_path)
    with pytest.raises(ValueError, match="^model must be one of"):
        build_fmu(2, "arm", tmp_path)
    msg = "platform_tuple='x86_64-windows' is not this machine's (x86_64-linux): pass library="
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        build_fmu(3, "plant", tmp_path, platform_tuple="x86_64-windows")
    with pytest.raises(ValueError, match="FMI 2.0 defines no binaries folder for aarch64-linux"):
        build_fmu(2, "plant", tmp_path, library=library, platform_tuple="aarch64-linux")
    # A library for this machine is loaded to describe the FMU: a fake one fails ...
    fake = tmp_path / "fake.so"
    fake.write_bytes(b"not a library")
    with pytest.raises(OSError):
        build_fmu(2, "plant", tmp_path / "f", library=fake)
    # ... one for another platform is only copied; the description is this machine's.
    cross = build_fmu(2, "controller", tmp_path / "c", library=fake, platform_tuple="x86-windows")
    with zipfile.ZipFile(cross) as zf:
        assert zf.read("binaries/win32/uamkit_controller.dll") == b"not a library"
        assert zf.read("modelDescription.xml").decode() == model_description(2, "controller")
    assert not list(tmp_path.rglob("*.part"))
    assert os.path.isfile(cross)
