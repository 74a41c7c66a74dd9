"""The ``uamkit`` command line (``uamkit.cli.main``), in-process plus one console-script run.

Every CLI subcommand in-process (mutation testing, TESTING.md): that each option
reaches the function doing the work (the fakes record what they are called with), the
exact result lines, the files written and every refusal with its exit status.
"""

from __future__ import annotations

import sys
import types
from pathlib import Path
from typing import Any

import pytest

import uamkit
from tests.cli.helpers import Recorder, assert_one_line_error, raiser, run_cli
from tests.helpers import run_cli_cli_commands
from uamkit.cli import main

pytestmark = pytest.mark.fmu


# --- fmu build -------------------------------------------------------------------
@pytest.mark.parametrize(("fmi", "model"), [(3, "controller"), (2, "trivial")])
def test_fmu_build_calls_build_fmu(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    fmi: int,
    model: str,
) -> None:
    calls: list[tuple[Any, ...]] = []

    def build_fmu(fmi_version: int, model: str, out_dir: Path) -> Path:
        calls.append((fmi_version, model, out_dir))
        return Path(out_dir) / f"uamkit_{model}.fmu"

    fake = types.ModuleType("uamkit.fmu")
    fake.build_fmu = build_fmu  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "uamkit.fmu", fake)
    monkeypatch.setattr(uamkit, "fmu", fake, raising=False)
    code, out, err = run_cli(
        capsys,
        "fmu",
        "build",
        "--fmi",
        str(fmi),
        "--model",
        model,
        "--out",
        str(tmp_path / "fmus"),
    )
    assert code == 0, err
    assert calls == [(fmi, model, tmp_path / "fmus")]
    assert f"uamkit_{model}.fmu" in out


def test_fmu_build_without_the_fmu_module(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setitem(sys.modules, "uamkit.fmu", None)  # makes the import fail
    monkeypatch.delattr(uamkit, "fmu", raising=False)
    code, out, err = run_cli(capsys, "fmu", "build", "--out", str(tmp_path))
    assert code == 1 and out == ""
    assert_one_line_error(err, "FMU support is not available")


# --- issue 28: `fmu system` bad input exits 2; no 0/0 in the comparison ------------------
def test_fmu_system_bad_scenario_is_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "f"
    assert main(["fmu", "system", "nope", "--out", str(out)]) == 2
    known = ", ".join(uamkit.scenarios())
    assert capsys.readouterr().err == (f"uamkit: error: unknown scenario `nope` (known: {known})\n")
    bad = tmp_path / "bad.toml"
    bad.write_text("x = [", encoding="utf-8")
    assert main(["fmu", "system", str(bad), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "uamkit: error: cannot parse scenario: line 1, column 6 (`x = [`): unclosed array, "
        "expected `]`\n"
    )
    text = uamkit.load_scenario("hover").to_toml()
    start = text.index("body_inertia = [")
    end = text.index("]", start) + 1
    four = tmp_path / "four.toml"
    four.write_text(text[:start] + "body_inertia = [0.02, 0.02, 0.04, 1.0]" + text[end:])
    assert main(["fmu", "system", str(four), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "uamkit: error: invalid value for `plant.body_inertia`: [0.02, 0.02, 0.04, 1.0] "
        "(expected an array of exactly 3 entries (got 4))\n"
    )
    assert not list(out.iterdir())


def test_fmu_system_relative_difference_has_no_zero_division() -> None:
    import warnings

    import numpy as np

    from uamkit.cli.fmu import _relative

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _relative(np.float64(0.0), np.float64(0.0)) == 0.0
        assert _relative(np.float64(1e-9), np.float64(0.0)) == 1.0
        assert _relative(np.float64(1.5), np.float64(1.0)) == 0.5
        assert _relative(0.25, 0.5) == 0.5


# --- fmu build, fmu system ------------------------------------------------------------------
def fake_module(monkeypatch: pytest.MonkeyPatch, name: str, **attrs: Any) -> None:
    mod = types.ModuleType(f"uamkit.{name}")
    for key, value in attrs.items():
        setattr(mod, key, value)
    monkeypatch.setitem(sys.modules, f"uamkit.{name}", mod)
    monkeypatch.setattr(uamkit, name, mod, raising=False)


def test_fmu_build_defaults_and_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    rec = Recorder(None)
    fake_module(monkeypatch, "fmu", build_fmu=rec)
    assert run_cli_cli_commands(capsys, "fmu", "build") == (0, "wrote the FMU into .\n", "")
    assert rec.calls == [((2, "plant", Path(".")), {})]
    rec.value = Path("here/uamkit_reference.fmu")
    code, out, _ = run_cli_cli_commands(
        capsys, "fmu", "build", "--model", "reference", "--out", "sub/d"
    )
    assert (code, out) == (0, "wrote here/uamkit_reference.fmu\n")
    assert rec.calls[-1] == ((2, "reference", Path("sub/d")), {})
    assert (tmp_path / "sub" / "d").is_dir()  # created before the build


@pytest.mark.parametrize(
    "exc", [uamkit.UamkitError("x\n y"), OSError("x y"), RuntimeError("x y"), ValueError("x y")]
)
def test_fmu_build_failures(
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    tmp_path: Path,
    exc: Exception,
) -> None:
    fake_module(monkeypatch, "fmu", build_fmu=raiser(exc))
    code, out, err = run_cli_cli_commands(capsys, "fmu", "build", "--out", str(tmp_path))
    assert (code, out, err) == (1, "", "uamkit: error: FMU build failed: x y\n")


def test_fmu_build_refusals(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    rec = Recorder(None)
    fake_module(monkeypatch, "fmu", build_fmu=rec)
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, out, err = run_cli_cli_commands(capsys, "fmu", "build", "--out", str(blocker))
    assert (code, out) == (2, "")
    assert err == f"uamkit: error: output folder '{blocker}' exists and is not a folder\n"
    assert rec.calls == []
    monkeypatch.setitem(sys.modules, "uamkit.fmu", None)
    monkeypatch.delattr(uamkit, "fmu", raising=False)
    code, out, err = run_cli_cli_commands(capsys, "fmu", "build", "--out", str(tmp_path))
    assert (code, out) == (1, "")
    assert err == (
        "uamkit: error: FMU support is not available: import of uamkit.fmu halted; "
        "None in sys.modules\n"
    )


class FakeRmse:
    def __init__(self, position: list[float], attitude: list[float]) -> None:
        self.values = {"position": position, "attitude": attitude}

    def rmse(self) -> dict[str, list[float]]:
        return self.values


def test_fmu_system_writes_and_compares(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    ssp_path = tmp_path / "paper-attitude-s1.ssp"
    write = Recorder(ssp_path)
    cosim = Recorder(FakeRmse([1.0, 2.0, 2.2], [0.1, 0.3, 0.3]))
    fake_module(monkeypatch, "ssp", write_system=write, simulate_system=cosim)
    native = Recorder(FakeRmse([1.0, 2.0, 2.0], [0.1, 0.2, 0.3]))
    monkeypatch.setattr(uamkit, "simulate", native)
    argv = ["fmu", "system", "paper-attitude-s1", "--controller", "pid", "--fmi", "3"]
    argv += ["--enumerations", "enumeration"]
    code, out, err = run_cli_cli_commands(capsys, *argv, "--out", str(tmp_path), "--run")
    assert (code, err) == (0, "")
    assert write.calls == [
        (
            ("paper-attitude-s1", tmp_path),
            {"controller": "pid", "fmi_version": 3, "enumerations": "enumeration"},
        )
    ]
    assert cosim.calls == [((ssp_path,), {})]
    assert native.calls == [(("paper-attitude-s1", "pid"), {})]
    assert out.splitlines() == [
        f"wrote {ssp_path}",
        "position RMSE, co-simulation: 1.000000e+00 2.000000e+00 2.200000e+00 m",
        "position RMSE, native:        1.000000e+00 2.000000e+00 2.000000e+00 m",
        "attitude RMSE, co-simulation: 1.000000e-01 3.000000e-01 3.000000e-01 rad",
        "attitude RMSE, native:        1.000000e-01 2.000000e-01 3.000000e-01 rad",
        "largest relative difference: 5.000e-01",
    ]
    # the largest difference in the position, the attitude equal
    cosim.value = FakeRmse([2.0, 1.0, 1.0], [-0.1, 0.2, 0.3])
    native.value = FakeRmse([1.0, 1.0, 1.0], [-0.1, 0.2, 0.3])
    code, out, _ = run_cli_cli_commands(capsys, *argv, "--out", str(tmp_path), "--run")
    assert out.splitlines()[-1] == "largest relative difference: 1.000e+00"
    native.value = FakeRmse([1.0, 1.0, 1.0], [-0.2, 0.2, 0.3])
    code, out, _ = run_cli_cli_commands(capsys, *argv, "--out", str(tmp_path), "--run")
    assert out.splitlines()[-1] == "largest relative difference: 1.000e+00"


def test_fmu_system_defaults_without_run(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.chdir(tmp_path)
    write = Recorder(Path("hover.ssp"))
    cosim = Recorder(raiser(AssertionError("no co-simulation without --run")))
    fake_module(monkeypatch, "ssp", write_system=write, simulate_system=cosim)
    assert run_cli_cli_commands(capsys, "fmu", "system", "hover") == (0, "wrote hover.ssp\n", "")
    assert write.calls == [
        (("hover", Path(".")), {"controller": None, "fmi_version": 2, "enumerations": "integer"})
    ]


def test_fmu_system_failures(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    for exc in (uamkit.UamkitError("a\nb"), OSError("a b"), RuntimeError("a b"), ValueError("a b")):
        fake_module(monkeypatch, "ssp", write_system=raiser(exc))
        code, out, err = run_cli_cli_commands(
            capsys, "fmu", "system", "hover", "--out", str(tmp_path)
        )
        assert (code, out, err) == (1, "", "uamkit: error: SSP system failed: a b\n")
    fake_module(
        monkeypatch,
        "ssp",
        write_system=Recorder(tmp_path / "h.ssp"),
        simulate_system=raiser(Exception("fmpy\n said no")),
    )
    code, out, err = run_cli_cli_commands(
        capsys, "fmu", "system", "hover", "--out", str(tmp_path), "--run"
    )
    assert code == 1 and out == f"wrote {tmp_path / 'h.ssp'}\n"
    assert err == "uamkit: error: co-simulation failed: fmpy said no\n"
    blocker = tmp_path / "f"
    blocker.write_text("x")
    code, _, err = run_cli_cli_commands(capsys, "fmu", "system", "hover", "--out", str(blocker))
    assert (code, err) == (
        2,
        f"uamkit: error: output folder '{blocker}' exists and is not a folder\n",
    )
    monkeypatch.setitem(sys.modules, "uamkit.ssp", None)
    monkeypatch.delattr(uamkit, "ssp", raising=False)
    code, out, err = run_cli_cli_commands(capsys, "fmu", "system", "hover", "--out", str(tmp_path))
    assert (code, out) == (1, "")
    assert err == (
        "uamkit: error: SSP support is not available: import of uamkit.ssp halted; "
        "None in sys.modules\n"
    )


def test_fmu_system_of_the_actuated_hover_reach_runs_as_the_native_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # The real archive (joints wired, SPEC §11) co-simulated over the whole 6 s: the
    # reach saturates the servos, and the RMSE equals the native run's exactly.
    code, out, err = run_cli_cli_commands(
        capsys, "fmu", "system", "hover-reach", "--out", str(tmp_path), "--run"
    )
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0] == f"wrote {tmp_path / 'hover-reach.ssp'}"
    assert lines[-1] == "largest relative difference: 0.000e+00"
