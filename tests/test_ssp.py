"""SSP systems that independent masters run as intended (issue 27): the parameter set
bound at each component under the FMU's own names, enumerations as ``ssv:Integer``
(``ssv:Enumeration`` selectable), the step in the Open Simulation Platform annotation.
libcosim (libcosimpy, an independent C++ master) applies the scenario's parameters and
its fixed-step run equals our Jacobi master's to rounding; our master reads only what
such masters read (per-component bindings) and refuses the rest; fmpy's SSP reader
reads the archive. The libcosim tests skip where libcosimpy is not installed (its
wheels are x86-64 Linux only)."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.ssd import read_ssd

import uamkit
from uamkit import ssp
from uamkit.cli import main as cli_main
from uamkit.fmu import fmu_library


def _libcosim_missing() -> str:
    """Why libcosim cannot run here ("" when it can): not installed, or its library
    does not load on this platform."""
    try:
        from libcosimpy._internal import libcosimc

        libcosimc()
    except (ImportError, OSError) as e:
        return f"libcosimpy is not usable here: {e}"
    return ""


LIBCOSIM_MISSING = _libcosim_missing()
needs_libcosim = pytest.mark.skipif(bool(LIBCOSIM_MISSING), reason=LIBCOSIM_MISSING)
SSV = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
#: The FMU start values of the enumeration parameters (item names).
ENUM_DEFAULTS = {
    ("reference", "trajectory"): "paper",
    ("controller", "controller"): "proposed",
    ("controller", "derivative_form"): "output_first",
    ("plant", "thrust_line"): "through_cog",
    ("plant", "actuators"): "ideal",
    ("plant", "joint_trajectory"): "paper",
}


@pytest.fixture(scope="module")
def library() -> Path:
    try:
        return fmu_library(build=True)
    except (FileNotFoundError, RuntimeError) as e:
        pytest.fail(f"the FMU library is missing and could not be built: {e}")


@pytest.fixture(scope="module")
def s1(library: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ssp.write_system("paper-attitude-s1", tmp_path_factory.mktemp("s1"))


def _edit(path: Path, tmp: Path, edit: Callable[[str], str], entry: str) -> Path:
    """A copy of the archive with ``entry`` edited."""
    out = tmp / f"edited-{len(list(tmp.glob('edited-*')))}.ssp"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == entry:
                data = edit(data.decode("utf-8")).encode("utf-8")
            dst.writestr(info.filename, data)
    return out


def _edit_ssd(path: Path, tmp: Path, edit: Callable[[str], str]) -> Path:
    return _edit(path, tmp, edit, "SystemStructure.ssd")


# ------------------------------------------------------------------ libcosim


class _Libcosim:
    """An execution of the archive in libcosim, with a last-value observer."""

    def __init__(self, path: Path) -> None:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver

        log_output_level(CosimLogLevel.ERROR)
        self.ex = CosimExecution.from_ssp_file(str(path))
        self.index = {s.name.decode(): s.index for s in self.ex.slave_infos()}
        self.vars = {
            name: {v.name.decode(): v for v in self.ex.slave_variables(i)}
            for name, i in self.index.items()
        }
        self.obs = CosimObserver.create_last_value()
        self.ex.add_observer(self.obs)

    def values(self, comp: str, names: list[str]) -> list[Any]:
        from libcosimpy.CosimEnums import CosimVariableType

        read = {
            CosimVariableType.REAL.value: self.obs.last_real_values,
            CosimVariableType.INTEGER.value: self.obs.last_integer_values,
            CosimVariableType.BOOLEAN.value: self.obs.last_boolean_values,
        }
        out = []
        for n in names:
            v = self.vars[comp][n]
            (x,) = read[v.type](self.index[comp], [v.reference])
            out.append(x)
        return out


@needs_libcosim
def test_libcosim_applies_the_parameters_of_the_scenario(s1: Path) -> None:
    lc = _Libcosim(s1)
    assert sorted(lc.index) == ["controller", "plant", "reference"]
    lc.ex.step(1)
    params = ssp.system_parameters("paper-attitude-s1")
    checked = 0
    for comp, values in params.items():
        plain = {k: v for k, v in values.items() if not isinstance(v, str)}
        got = dict(zip(plain, lc.values(comp, list(plain)), strict=True))
        for name, want in plain.items():
            assert got[name] == want, (comp, name, got[name], want)
            checked += 1
        # libcosim ignores FMI 2 enumeration variables ("not supported"): they keep the
        # FMU's start value, which for this scenario is the scenario's choice.
        for name in (k for k, v in values.items() if isinstance(v, str)):
            assert name not in lc.vars[comp]
            assert ENUM_DEFAULTS[comp, name] == values[name], (comp, name)
    assert checked > 70
    # The symptom of the system-level binding: the disturbance torque stayed 0.
    assert lc.values("plant", ["torque_constant[1]", "body_mass"]) == [0.25, 1.68]


@needs_libcosim
def test_libcosim_runs_the_archive_as_our_jacobi_master(s1: Path) -> None:
    lc = _Libcosim(s1)
    plant = [f"X[{i}]" for i in (1, 2, 3)] + [f"q[{i}]" for i in (1, 2, 3, 4)]
    plant += [f"omega[{i}]" for i in (1, 2, 3)] + [f"euler[{i}]" for i in (1, 2, 3)]
    ctrl = ["f", "tau[1]", "tau[2]", "tau[3]"] + [f"att_ref[{i}]" for i in (1, 2, 3)]
    rows = []
    for _ in range(5000):  # 50 s, a row per log interval (10 steps of 1 ms)
        lc.ex.step(10)
        rows.append(lc.values("plant", plant) + lc.values("controller", ctrl))
    got = np.asarray(rows)
    names = [f"plant.{n}" for n in plant] + [f"controller.{n}" for n in ctrl]
    jacobi = ssp.simulate_system(s1, algorithm="jacobi")
    want = np.stack([jacobi[n][1:] for n in names], axis=1)
    assert got.shape == want.shape == (5000, len(names))
    # The states to 1e-12 (measured: 4e-14); the controller's outputs amplify the
    # states' rounding by its gains (measured: 2.4e-12 on tau, 7e-13 on f).
    n = len(plant)
    np.testing.assert_allclose(got[:, :n], want[:, :n], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got[:, n:], want[:, n:], rtol=1e-10, atol=1e-10)
    # The Gauss-Seidel run (the native one) differs by the controller's one-step delay.
    gs = ssp.simulate_system(s1)
    native = np.stack([gs[n][1:] for n in names], axis=1)
    euler = [names.index(f"plant.euler[{i}]") for i in (1, 2, 3)]
    delay = np.max(np.abs(native[:, euler] - got[:, euler]))
    assert 1e-3 < delay < 1e-2, delay


@needs_libcosim
def test_libcosim_refuses_enumeration_values(s1: Path, tmp_path: Path) -> None:
    # ssv:Enumeration aborts libcosim's SSV parser, so it runs in a child process.
    path = ssp.write_system("paper-attitude-s1", tmp_path, enumerations="enumeration")
    code = (
        "import sys; from libcosimpy.CosimExecution import CosimExecution; "
        "from libcosimpy.CosimLogging import CosimLogLevel, log_output_level; "
        "log_output_level(CosimLogLevel.ERROR); "
        "CosimExecution.from_ssp_file(sys.argv[1]); print('loaded', flush=True)"
    )
    bad = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert bad.returncode != 0 and "loaded" not in bad.stdout.splitlines()
    assert "ssp_parser.cpp" in bad.stdout + bad.stderr
    good = subprocess.run(
        [sys.executable, "-c", code, str(s1)], capture_output=True, text=True, timeout=120
    )
    assert good.returncode == 0 and good.stdout.splitlines()[-1] == "loaded"


# ------------------------------------------------------------------ our master


def test_the_master_applies_only_the_bindings_of_the_components(s1: Path, tmp_path: Path) -> None:
    system = '<ssd:System name="paper-attitude-s1"'
    binding = '<ssd:ParameterBinding source="resources/plant.ssv"/>'
    at_system = _edit_ssd(
        s1,
        tmp_path,
        lambda s: s.replace(
            "    <ssd:Elements>",
            f"    <ssd:ParameterBindings>{binding}</ssd:ParameterBindings>\n    <ssd:Elements>",
            1,
        ),
    )
    assert system in zipfile.ZipFile(at_system).read("SystemStructure.ssd").decode()
    msg = (
        f"{at_system}: the system paper-attitude-s1 binds parameters at the system level "
        "(ssd:System/ssd:ParameterBindings), which libcosim ignores; bind one parameter "
        "set at each component (ssd:Component/ssd:ParameterBindings)"
    )
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ssp.simulate_system(at_system, stop_time=0.01)
    twice = _edit_ssd(s1, tmp_path, lambda s: s.replace(binding, binding + binding))
    msg = f"{twice}: component plant has 2 parameter bindings; expected one (libcosim "
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}"):
        ssp.simulate_system(twice, stop_time=0.01)
    with_prefix = binding.replace("source=", 'prefix="p." source=')
    prefixed = _edit_ssd(s1, tmp_path, lambda s: s.replace(binding, with_prefix))
    msg = f"{prefixed}: component plant: ParameterBinding prefix = 'p.': expected none"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}"):
        ssp.simulate_system(prefixed, stop_time=0.01)
    with zipfile.ZipFile(s1) as zf:
        inline = zf.read("resources/plant.ssv").decode().split("\n", 1)[1]  # no XML decl.
    values = f"<ssd:ParameterValues>{inline}</ssd:ParameterValues>"
    both = _edit_ssd(
        s1,
        tmp_path,
        lambda s: s.replace(binding, binding[:-2] + f">{values}</ssd:ParameterBinding>"),
    )
    msg = f"{both}: component plant: the ParameterBinding has 2 parameter sets; expected one"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}"):
        ssp.simulate_system(both, stop_time=0.01)
    # Inline values (which libcosim also reads) run as the file does; no binding at all
    # runs the FMU's defaults.
    inlined = _edit_ssd(
        s1,
        tmp_path,
        lambda s: s.replace(binding, f"<ssd:ParameterBinding>{values}</ssd:ParameterBinding>"),
    )
    unbound = _edit_ssd(
        s1,
        tmp_path,
        lambda s: re.sub(
            rf"\s*<ssd:ParameterBindings>\s*{re.escape(binding)}\s*</ssd:ParameterBindings>",
            "",
            s,
        ),
    )
    assert "plant.ssv" not in zipfile.ZipFile(unbound).read("SystemStructure.ssd").decode()
    file = ssp.simulate_system(s1, stop_time=0.2)
    same = ssp.simulate_system(inlined, stop_time=0.2)
    default = ssp.simulate_system(unbound, stop_time=0.2)
    native = uamkit.simulate("paper-attitude-s1")
    for key, col in file.columns.items():
        assert np.array_equal(col, same[key]), key
    assert np.array_equal(file["plant.X[3]"], native.x[:21, 2])
    assert not np.array_equal(default["plant.X[3]"], file["plant.X[3]"])


def test_an_enumeration_is_applied_in_either_form_and_checked(
    library: Path, tmp_path: Path
) -> None:
    native = uamkit.simulate("paper-attitude-s1", "baseline")
    for form in ssp.ENUMERATIONS:
        path = ssp.write_system(
            "paper-attitude-s1", tmp_path / form, controller="baseline", enumerations=form
        )
        with zipfile.ZipFile(path) as zf:
            root = ET.fromstring(zf.read("resources/controller.ssv"))
        (p,) = [p for p in root.iter(f"{SSV}Parameter") if p.attrib["name"] == "controller"]
        want = ("Integer", "2") if form == "integer" else ("Enumeration", "baseline")
        assert [(e.tag, e.attrib) for e in p] == [(SSV + want[0], {"value": want[1]})]
        res = ssp.simulate_system(path, stop_time=0.3)
        # The baseline controller (not the FMU's default, proposed) flew.
        assert np.array_equal(res["controller.att_ref[1]"], native.euler_ref[:31, 0])
        assert np.array_equal(res["plant.q[2]"], native.q[:31, 1])
    proposed = uamkit.simulate("paper-attitude-s1", "proposed")
    assert not np.array_equal(proposed.q[:31, 1], native.q[:31, 1])
    msg = "enumerations = 'names': expected one of integer, enumeration"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ssp.write_system("paper-attitude-s1", tmp_path, enumerations="names")


def test_the_osp_step_drives_the_run(
    s1: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    half = _edit_ssd(
        s1, tmp_path, lambda s: s.replace('baseStepSize="0.001"', 'baseStepSize="0.0005"')
    )
    steps: list[tuple[str, float, float]] = []
    do_step = FMU2Slave.doStep

    def spy(self: Any, currentCommunicationPoint: float, communicationStepSize: float) -> Any:  # noqa: N803
        steps.append((self.instanceName, currentCommunicationPoint, communicationStepSize))
        return do_step(self, currentCommunicationPoint, communicationStepSize)

    monkeypatch.setattr(FMU2Slave, "doStep", spy)
    ssp.simulate_system(half, stop_time=0.002)
    assert [s[0] for s in steps] == ["reference", "controller", "plant"] * 4
    assert [s[2] for s in steps] == pytest.approx([0.0005] * 12, abs=1e-15)
    assert [s[1] for s in steps[::3]] == pytest.approx([0.0, 0.0005, 0.001, 0.0015], abs=1e-15)
    msg = f"{half}: macroStepSize and logInterval must be multiples of baseStepSize"
    odd = _edit_ssd(half, tmp_path, lambda s: s.replace('"0.0005"', '"0.003"'))
    with pytest.raises(ValueError, match=re.escape(msg.replace(str(half), str(odd)))):
        ssp.simulate_system(odd)


def test_unknown_algorithms_are_refused(s1: Path) -> None:
    msg = "algorithm = 'seidel': expected one of gauss-seidel, jacobi"
    with pytest.raises(ValueError, match=f"^{re.escape(msg)}$"):
        ssp.simulate_system(s1, algorithm="seidel")


class _Fake:
    """A component for `_run`: output `y` = `gain * u + offset` (feedthrough) or the
    current time (a source); records its inputs."""

    def __init__(self, feedthrough: bool, gain: float = 0.0, offset: float = 0.0) -> None:
        self.feedthrough = feedthrough
        self.gain, self.offset = gain, offset
        self.u = float("nan")
        self.time = 0.0
        self.inputs: list[float] = []
        self.fmu = self

    def vr(self, names: list[str]) -> list[int]:
        return [{"u": 0, "y": 1}[n] for n in names]

    def get_real(self, refs: list[int]) -> list[float]:
        return [self.gain * self.u + self.offset if self.feedthrough else self.time for _ in refs]

    def set_real(self, refs: list[int], values: list[float]) -> None:
        (self.u,) = values
        self.inputs.append(self.u)

    def doStep(self, currentCommunicationPoint: float, communicationStepSize: float) -> None:  # noqa: N802, N803
        self.time = currentCommunicationPoint + communicationStepSize

    def terminate(self) -> None:
        pass


def test_the_jacobi_master_delays_each_feedthrough_by_one_step() -> None:
    # src (time) -> b (2 u) -> c (u + 1) -> sink, as in the Gauss-Seidel test.
    comps: dict[str, Any] = {
        "src": _Fake(False),
        "b": _Fake(True, 2.0),
        "c": _Fake(True, 1.0, 1.0),
        "sink": _Fake(False),
    }
    wires = [("src", "y", "b", "u"), ("b", "y", "c", "u"), ("c", "y", "sink", "u")]
    res = ssp._run(comps, wires, 0.0, 0.05, 0.01, 1, 1, jacobi=True)
    t = 0.01 * np.arange(6)
    # At the start time every input is consistent; after it, each input is the output
    # its source had after the step, computed from the source's previous inputs.
    np.testing.assert_allclose(comps["b"].inputs, t, rtol=0, atol=1e-15)
    np.testing.assert_allclose(comps["c"].inputs, 2 * np.r_[t[0], t[:-1]], atol=1e-15)
    np.testing.assert_allclose(comps["sink"].inputs, 2 * np.r_[t[0], t[0], t[:-2]] + 1, atol=1e-15)
    np.testing.assert_allclose(res["c.y"], 2 * np.r_[t[0], t[0], t[:-2]] + 1, atol=1e-15)
    gs = {n: _Fake(c.feedthrough, c.gain, c.offset) for n, c in comps.items()}
    ssp._run(gs, wires, 0.0, 0.05, 0.01, 1, 1)
    np.testing.assert_allclose(gs["sink"].inputs, 2 * t + 1, atol=1e-15)


# ------------------------------------------------------------------ fmpy's reader, the CLI


def test_fmpys_reader_reads_the_parameter_set_of_each_component(s1: Path) -> None:
    ssd = read_ssd(str(s1), validate=True)  # the SSP 1.0 schemas, SSV files included
    params = ssp.system_parameters("paper-attitude-s1")
    assert ssd.system.parameterBindings == []
    assert {u.name for u in ssd.units} >= {"m", "rad", "N", "N.m"}
    for el in ssd.system.elements:
        (b,) = el.parameterBindings
        (ps,) = b.parameterValues
        assert ps.name == "paper-attitude-s1"
        got = {p.name: (p.type, p.value) for p in ps.parameters}
        assert list(got) == list(params[el.name])
        for name, want in params[el.name].items():
            if isinstance(want, str):  # an enumeration: its item value
                assert got[name][0] == "Integer", name
            elif isinstance(want, bool):
                assert got[name] == ("Boolean", "true" if want else "false"), name
            elif isinstance(want, int):
                assert got[name] == ("Integer", str(want)), name
            else:
                assert got[name] == ("Real", repr(want)), name


def test_the_cli_selects_the_enumeration_form(
    library: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["fmu", "system", "hover", "--out", str(tmp_path), "--enumerations", "enumeration"]
    assert cli_main(argv) == 0
    assert capsys.readouterr().out == f"wrote {tmp_path / 'hover.ssp'}\n"
    with zipfile.ZipFile(tmp_path / "hover.ssp") as zf:
        text = zf.read("resources/reference.ssv").decode()
    assert '<ssv:Parameter name="trajectory"><ssv:Enumeration value="hover"/>' in text
    assert cli_main(argv[:-1] + ["names"]) == 2
    err = capsys.readouterr().err
    assert "argument --enumerations: invalid choice: 'names'" in err
