"""SSP systems that independent masters run as intended (issue 27): the parameter set
bound at each component under the FMU's own names, enumerations as ``ssv:Integer``
(``ssv:Enumeration`` selectable), the step in the Open Simulation Platform annotation.
libcosim (libcosimpy, an independent C++ master) applies the scenario's parameters and
its fixed-step run equals our Jacobi master's to rounding; our master reads only what
such masters read (per-component bindings) and refuses the rest; fmpy's SSP reader
reads the archive. The libcosim tests skip where libcosimpy is not installed (its
wheels are x86-64 Linux only).

SSP systems (issue 13): ``uamkit fmu system`` / :func:`uamkit.ssp.write_system` writes
a schema-valid SSP 1.0 archive (reference → controller → plant, one SSV parameter set
bound at each component, stop time and step sizes from the scenario), and co-simulating
it reproduces the native run: the paper attitude scenarios with both paper controllers,
FMI 2 and FMI 3.

The scenario → SSP system mapping field by field, the SSD/SSV XML it writes (parsed here
with xml.etree and fmpy, compared to the scenario and the FMUs' own model descriptions),
its exact refusals, and the co-simulation master: short in-process co-simulations of
scenarios that set every mappable field away from the FMUs' defaults agree exactly with
the native run (found by mutation testing: the other SSP tests run the paper scenarios
for 50 s, in subprocesses or deselected from mutmut's runs).
"""

from __future__ import annotations

import copy
import math
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

import uamkit
from uamkit import ssp
from uamkit.cli import main as cli_main
from uamkit.fmu import build_fmu, fmu_library
from uamkit.ssp import ANNOTATION, connections, simulate_system, system_parameters, write_system

pytestmark = pytest.mark.fmu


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


NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}


@pytest.mark.subprocess
@pytest.mark.parametrize(
    ("scenario", "controller", "fmi"),
    [
        ("paper-attitude-s1", "proposed", 2),
        ("paper-attitude-s1", "baseline", 3),
        ("paper-attitude-s2", "proposed", 3),
        ("paper-attitude-s2", "baseline", 2),
    ],
)
def test_cosimulated_system_reproduces_the_native_rmse(
    library: Path, tmp_path: Path, scenario: str, controller: str, fmi: int
) -> None:
    path = write_system(scenario, tmp_path, controller=controller, fmi_version=fmi)
    res = simulate_system(path)
    native = uamkit.simulate(scenario, controller)
    assert len(res.t) == len(native.t) and res.t[-1] == pytest.approx(50.0)
    got, want = res.rmse(), native.rmse()
    for key in ("position", "attitude"):
        rel = np.abs(got[key] - want[key]) / np.abs(want[key])
        print(f"{scenario} {controller} FMI {fmi}: {key} RMSE {got[key]} rel. diff {rel}")
        assert np.all(rel < 1e-6), (key, got[key], want[key])
    # The whole trajectory, not only its RMSE.
    for i in (1, 2, 3):
        assert np.max(np.abs(res[f"plant.X[{i}]"] - native.x[:, i - 1])) < 1e-9
        assert np.max(np.abs(res[f"controller.att_ref[{i}]"] - native.euler_ref[:, i - 1])) < 1e-9


def test_the_archive_is_schema_valid_and_carries_the_scenario(
    library: Path, tmp_path: Path
) -> None:
    path = write_system("paper-attitude-s2", tmp_path)
    assert path.name == "paper-attitude-s2.ssp"
    ssd = read_ssd(str(path), validate=True)  # SSP 1.0 schema, SSV included
    names = zipfile.ZipFile(path).namelist()
    assert "SystemStructure.ssd" in names
    for comp in ("reference", "controller", "plant"):
        assert f"resources/{comp}.ssv" in names
    comps = {e.name: e for e in ssd.system.elements}
    assert {n: e.source for n, e in comps.items()} == {
        "reference": "resources/uamkit_reference.fmu",
        "controller": "resources/uamkit_controller.fmu",
        "plant": "resources/uamkit_plant.fmu",
    }
    wired = {
        (c.startElement, c.startConnector, c.endElement, c.endConnector)
        for c in ssd.system.connections
    }
    assert wired == set(connections())
    assert ("controller", "tau[3]", "plant", "tau[3]") in wired
    assert ("reference", "yaw_d", "controller", "yaw_d") in wired
    with zipfile.ZipFile(path) as zf:
        for e in comps.values():
            fmu = tmp_path / Path(e.source).name
            fmu.write_bytes(zf.read(e.source))
            assert validate_fmu(str(fmu)) == [], e.source
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", NS)
    assert exp is not None and float(exp.attrib["stopTime"]) == 50.0
    fixed = exp.find(
        "ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']"
        "/osp:Algorithm/osp:FixedStepAlgorithm",
        NS,
    )
    assert fixed is not None and float(fixed.attrib["baseStepSize"]) == 0.001
    cosim = exp.find(f"ssd:Annotations/ssc:Annotation[@type='{ANNOTATION}']/*", NS)
    assert cosim is not None and float(cosim.attrib["macroStepSize"]) == 0.01
    # No system-level binding: one parameter set per component, FMU names, with units.
    assert ssd.system.parameterBindings == []
    params = {}
    for name, e in comps.items():
        (binding,) = e.parameterBindings
        assert binding.source == f"resources/{name}.ssv"
        (ps,) = binding.parameterValues
        assert ps.name == "paper-attitude-s2"
        params.update({(name, p.name): (p.type, p.value, p.unit) for p in ps.parameters})
    # Scenario 2's moment: constant + sinusoid + step at 30 s, as plant parameters.
    assert params["plant", "torque_step_time"] == ("Real", "30.0", "s")
    assert params["plant", "torque_sin1_phase[2]"] == ("Real", repr(np.pi / 2), "rad")
    assert params["plant", "force_constant[3]"] == ("Real", "-0.2", "N")
    assert params["controller", "controller"] == ("Integer", "1", None)  # proposed
    assert params["controller", "mass"] == ("Real", "2.9", "kg")
    assert params["reference", "trajectory"] == ("Integer", "1", None)  # paper
    assert params["plant", "internal_step"] == ("Real", "0.001", "s")


def test_scenarios_the_fmus_cannot_represent_are_refused_by_field(library: Path) -> None:
    with pytest.raises(ValueError, match=r"`plant.ideal_attitude` = True"):
        system_parameters("paper-position")
    # Joint samples are representable (up to 16).
    assert system_parameters("waypoints-grasp")["plant"]["joint_trajectory"] == "samples"
    # Wind, Dryden turbulence and a circle are representable.
    p = system_parameters("gusty-circle")
    assert p["plant"]["wind"] is True and p["plant"]["dryden"] is True
    assert p["reference"]["trajectory"] == "circle"


@pytest.mark.subprocess
def test_cli_writes_and_runs_the_system(library: Path, tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "uamkit.cli", "fmu", "system", "paper-attitude-s1"]
    p = subprocess.run(
        [*cmd, "--out", str(tmp_path), "--run"], capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    assert f"wrote {tmp_path / 'paper-attitude-s1.ssp'}" in p.stdout
    rmse = uamkit.simulate("paper-attitude-s1").rmse()["position"]
    assert f"position RMSE, native:        {rmse[0]:.6e}" in p.stdout
    rel = float(p.stdout.strip().splitlines()[-1].split(":")[1])
    assert rel < 1e-6
    bad = subprocess.run(
        [*cmd[:-1], "paper-position", "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert bad.returncode == 1
    assert "plant.ideal_attitude" in bad.stderr


HOVER: dict[str, Any] = uamkit.load_scenario("hover").to_dict()
NS_SSP = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
UAMKIT_NS = "urn:uamkit:ssp:1"
MASTER = (
    "Gauss-Seidel: outputs without feedthrough, feedthrough components in order, "
    "remaining inputs, then doStep"
)


def _hover() -> dict[str, Any]:
    return copy.deepcopy(HOVER)


def _refused(field: str, value: object, why: str) -> str:
    return re.escape(f"cannot write an SSP system: `{field}` = {value!r}: {why}")


def _rich() -> dict[str, Any]:
    """A scenario with every field the SSP system maps set away from the FMUs' defaults:
    a helix, fixed joints, a payload grasped mid-run, a force sum of constant, two
    sinusoids (one without a phase) and a step, a torque sinusoid, mean wind with Dryden
    turbulence and a gust, faster outer loop (per macro step 5 inner steps, per log 10)."""
    d = _hover()
    d["name"] = "rich"
    d["description"] = 'Rich & "quoted" <system>'
    d["duration"] = 0.6
    d["rates"] = {"inner_dt": 0.001, "outer_dt": 0.005, "log_dt": 0.01}
    d["plant"] = {
        "body_mass": 1.5,
        "gravity": 9.79,
        "body_inertia": [0.02, 0.023, 0.035],
        "thrust_line": "at-body-origin",
        "ideal_attitude": False,
        "actuators": {"type": "ideal"},
    }
    d["arm"] = {
        "dh": [
            {"alpha": 0.01, "a": 0.031, "d": 0.002, "theta": 0.03, "joint": True},
            {"alpha": -1.5, "a": 0.061, "d": -0.001, "theta": 0.02, "joint": True},
            {"alpha": 0.02, "a": 0.081, "d": 0.003, "theta": -0.01, "joint": True},
            {"alpha": 0.03, "a": 0.029, "d": 0.004, "theta": 0.05, "joint": False},
        ],
        "mount": {"translation": [0.01, -0.01, -0.06], "rpy": [3.1, 0.01, 0.02]},
        "link_masses": [0.06, 0.07, 0.1],
        "joints": {"type": "fixed", "angles": [0.1, -0.2, 0.3]},
    }
    d["payload"] = {"mass": 0.3, "t_grasp": 0.4}
    d["initial"] = {
        "position": [0.1, -0.1, 0.2],
        "velocity": [0.05, 0.0, 0.1],
        "euler": [0.02, -0.01, 0.1],
        "omega": [0.01, 0.02, -0.01],
    }
    d["disturbance"] = {
        "force": {
            "type": "sum",
            "terms": [
                {"type": "constant", "value": [0.1, 0.2, -0.1]},
                {
                    "type": "sinusoid",
                    "amplitude": [0.2, 0.1, 0.3],
                    "omega": [3.0, 4.0, 5.0],
                    "phase": [0.1, 0.2, 0.3],
                },
                {"type": "sinusoid", "amplitude": [0.05, 0.15, 0.1], "omega": [7.0, 6.0, 8.0]},
                {"type": "step", "t0": 0.3, "value": [0.3, -0.2, 0.4]},
            ],
        },
        "torque": {
            "type": "sinusoid",
            "amplitude": [0.01, 0.02, 0.005],
            "omega": [5.0, 6.0, 7.0],
            "phase": [0.5, 0.0, 1.0],
        },
        "wind": {
            "mean": [1.0, 0.5, -0.2],
            "drag_coefficient": 0.25,
            "dryden": {"altitude": 6.0, "w20": 4.0, "airspeed": 2.5, "seed": 7},
            "gust": {"t0": 0.2, "duration": 0.3, "amplitude": [1.0, -0.5, 0.3]},
        },
    }
    d["trajectory"] = {
        "type": "helix",
        "center": [0.2, -0.1, 0.5],
        "radius": 0.8,
        "omega": 0.7,
        "climb_rate": 0.1,
        "yaw": 0.1,
    }
    d["controller"].update(
        {
            "k_angle": [5.0, 5.5, 6.5],
            "k_rate": [6.5, 5.5, 7.0],
            "lambda": [2.5, 3.5, 3.0],
            "derivative_form": "advance-first",
            "filter": False,
            "alpha": 0.02,
            "beta": 1.4,
        }
    )
    return d


def _others() -> list[tuple[str, dict[str, Any], int]]:
    """Further systems: the other trajectories, controllers and profile shapes."""
    out = []
    d = _hover()
    d.update(name="eight-se3", duration=0.5)
    d["trajectory"] = {
        "type": "figure-eight",
        "center": [0.3, 0.2, 1.1],
        "a": 0.9,
        "omega": 0.8,
        "yaw": -0.2,
    }
    d["arm"]["joints"] = {"type": "paper"}
    d["disturbance"] = {
        "force": {"type": "step", "t0": 0.2, "value": [0.2, 0.1, -0.3]},
        "torque": {
            "type": "sum",
            "terms": [
                {"type": "zero"},
                {"type": "constant", "value": [0.01, -0.02, 0.03]},
                {"type": "step", "t0": 0.25, "value": [0.02, 0.01, -0.01]},
            ],
        },
    }
    out.append(("se3", d, 3))
    d = _hover()
    d.update(name="waypoints-pid", duration=0.5)
    d["trajectory"] = {
        "type": "waypoints",
        "points": [[0.0, 0.0, 0.0], [0.4, 0.1, 0.6], [0.5, -0.2, 0.9]],
        "times": [0.0, 0.3, 0.8],
        "yaw": 0.05,
    }
    d["disturbance"]["torque"] = {"type": "constant", "value": [0.01, 0.0, -0.01]}
    out.append(("pid", d, 3))
    d = _hover()
    d.update(name="circle-baseline", duration=0.5)
    d["trajectory"] = {"type": "circle", "center": [0.1, 0.2, 0.7], "radius": 0.6, "omega": 0.9}
    d["disturbance"] = {
        "force": {"type": "zero"},
        "torque": {"type": "zero"},
        "wind": {
            "mean": [0.5, -0.5, 0.0],
            "dryden": {"altitude": 4.0, "w20": 6.0, "airspeed": 2.0, "seed": 3, "dt": 0.002},
        },
    }
    out.append(("baseline", d, 2))
    return out


@pytest.fixture(scope="module")
def unpacked(rich_system: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """The rich system's FMUs (FMI 2), unzipped."""
    out = tmp_path_factory.mktemp("unpacked")
    with zipfile.ZipFile(rich_system) as zf:
        return {
            m: extract(extract_fmu(zf, f"uamkit_{m}", out), unzipdir=str(out / m))
            for m in ("reference", "controller", "plant")
        }


@pytest.fixture(scope="module")
def fmi2_models(unpacked: dict[str, str]) -> dict[str, Any]:
    """fmpy's reading of the FMI 2 model descriptions (the second path to the variables)."""
    return {m: read_model_description(d) for m, d in unpacked.items()}


@pytest.fixture(scope="module")
def rich_system(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return ssp.write_system(uamkit.Scenario.from_dict(_rich()), tmp_path_factory.mktemp("rich"))


def _assert_equals_native(res: ssp.SystemResult, native: Any) -> None:
    assert np.array_equal(res.t, native.t)
    for i in (1, 2, 3):
        assert np.array_equal(res[f"plant.X[{i}]"], native.x[:, i - 1]), i
        assert np.array_equal(res[f"plant.V[{i}]"], native.v[:, i - 1]), i
        assert np.array_equal(res[f"plant.omega[{i}]"], native.omega[:, i - 1]), i
        assert np.array_equal(res[f"plant.euler[{i}]"], native.euler[:, i - 1]), i
        assert np.array_equal(res[f"controller.att_ref[{i}]"], native.euler_ref[:, i - 1]), i
        assert np.array_equal(res[f"reference.X_d[{i}]"], native.x_ref[:, i - 1]), i
        assert np.array_equal(res[f"reference.V_d[{i}]"], native.v_ref[:, i - 1]), i
    for i in (1, 2, 3, 4):
        assert np.array_equal(res[f"plant.q[{i}]"], native.q[:, i - 1]), i
    # The thrust up to the last row (there the native log repeats the command applied
    # over the last step; the master reads the controller's new output).
    assert np.array_equal(res["controller.f"][:-1], native.thrust[:-1])
    got, want = res.rmse(), native.rmse()
    for key in ("position", "attitude"):
        np.testing.assert_allclose(got[key], want[key], rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ co-simulation


def test_the_rich_system_cosimulates_exactly_as_the_native_run(rich_system: Path) -> None:
    sc = uamkit.Scenario.from_dict(_rich())
    native = uamkit.simulate(sc)
    res = ssp.simulate_system(rich_system)
    assert len(res.t) == 61 and res.t[-1] == pytest.approx(0.6)
    _assert_equals_native(res, native)
    # The moving arm, the payload and the disturbances reached the plant: the run is not
    # the plain hover with the scenario's initial state.
    plain = _rich()
    plain["disturbance"] = {"force": {"type": "zero"}, "torque": {"type": "zero"}}
    assert not np.array_equal(uamkit.simulate(uamkit.Scenario.from_dict(plain)).x, native.x)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_other_trajectories_controllers_and_fmi_versions_cosimulate_exactly(
    tmp_path: Path, index: int
) -> None:
    controller, d, fmi = _others()[index]
    sc = uamkit.Scenario.from_dict(d)
    path = ssp.write_system(sc, tmp_path, controller=controller, fmi_version=fmi)
    assert path == tmp_path / f"{d['name']}-{controller}.ssp"
    with zipfile.ZipFile(path) as zf:
        md = read_model_description(extract_fmu(zf, "uamkit_plant", tmp_path))
    assert md.fmiVersion == ("3.0" if fmi == 3 else "2.0")
    res = ssp.simulate_system(path)
    _assert_equals_native(res, uamkit.simulate(sc.with_controller(controller)))


def extract_fmu(zf: zipfile.ZipFile, ident: str, tmp: Path) -> str:
    out = tmp / f"{ident}.fmu"
    out.write_bytes(zf.read(f"resources/{ident}.fmu"))
    return str(out)


def test_stop_time_and_a_start_time_reach_the_run(
    rich_system: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    native = uamkit.simulate(uamkit.Scenario.from_dict(dict(_rich(), duration=0.2)))
    res = ssp.simulate_system(rich_system, stop_time=0.2)
    _assert_equals_native(res, native)
    # The FMUs are told the experiment's start and stop time.
    seen: list[tuple[float, float]] = []
    setup = FMU2Slave.setupExperiment

    def spy(self: Any, **kw: Any) -> Any:
        seen.append((kw["startTime"], kw["stopTime"]))
        return setup(self, **kw)

    monkeypatch.setattr(FMU2Slave, "setupExperiment", spy)
    later = _edit_ssd_ssp(
        rich_system, tmp_path, lambda s: s.replace('startTime="0.0"', 'startTime="1.0"')
    )
    res = ssp.simulate_system(later, stop_time=1.05)
    assert seen == [(1.0, 1.05)] * 3
    assert len(res.t) == 6
    np.testing.assert_allclose(res.t, 1.0 + 0.01 * np.arange(6), rtol=0, atol=1e-12)
    seen.clear()
    ssp.simulate_system(rich_system, stop_time=0.01)
    assert seen == [(0.0, 0.01)] * 3
    # No startTime: 0.
    seen.clear()
    bare = _edit_ssd_ssp(rich_system, tmp_path, lambda s: s.replace(' startTime="0.0"', ""))
    res = ssp.simulate_system(bare, stop_time=0.02)
    assert seen == [(0.0, 0.02)] * 3
    assert list(res.t) == [0.0, 0.01, 0.02]


def test_fmi3_components_get_start_and_stop_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list[tuple[float, float]] = []
    enter = FMU3Slave.enterInitializationMode

    def spy(self: Any, **kw: Any) -> Any:
        seen.append((kw["startTime"], kw["stopTime"]))
        return enter(self, **kw)

    monkeypatch.setattr(FMU3Slave, "enterInitializationMode", spy)
    path = ssp.write_system("hover", tmp_path, fmi_version=3)
    res = ssp.simulate_system(path, stop_time=0.03)
    assert seen == [(0.0, 0.03)] * 3
    assert len(res.t) == 4


def _edit_ssd_ssp(path: Path, tmp: Path, edit: Callable[[str], str], entry: str = "") -> Path:
    """A copy of the archive with SystemStructure.ssd (or ``entry``) edited."""
    entry = entry or "SystemStructure.ssd"
    out = tmp / f"edited-{len(list(tmp.glob('edited-*')))}.ssp"
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(out, "w") as dst:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == entry:
                data = edit(data.decode("utf-8")).encode("utf-8")
            dst.writestr(info.filename, data)
    return out


def test_unusable_experiments_are_refused_with_the_file_named(
    rich_system: Path, tmp_path: Path
) -> None:
    def drop(tag: str) -> Callable[[str], str]:
        return lambda s: re.sub(rf"\s*<{tag}\b.*?</{tag}>", "", s, flags=re.S)

    bad = _edit_ssd_ssp(rich_system, tmp_path, drop("ssd:DefaultExperiment"))
    with pytest.raises(
        ValueError, match=re.escape(f"{bad}: SystemStructure.ssd has no DefaultExperiment")
    ):
        ssp.simulate_system(bad)
    bad = _edit_ssd_ssp(rich_system, tmp_path, drop("ssd:Annotations"))
    msg = (
        f"{bad}: the DefaultExperiment has no com.opensimulationplatform annotation with an "
        "osp:FixedStepAlgorithm"
    )
    with pytest.raises(ValueError, match=re.escape(msg)):
        ssp.simulate_system(bad)
    no_osp = _edit_ssd_ssp(
        rich_system,
        tmp_path,
        lambda s: s.replace('type="com.opensimulationplatform"', 'type="org.other"'),
    )
    with pytest.raises(ValueError, match="has no com.opensimulationplatform annotation"):
        ssp.simulate_system(no_osp)
    no_fixed = _edit_ssd_ssp(
        rich_system,
        tmp_path,
        lambda s: s.replace("osp:FixedStepAlgorithm ", "osp:OtherAlgorithm "),
    )
    with pytest.raises(ValueError, match="annotation with an osp:FixedStepAlgorithm"):
        ssp.simulate_system(no_fixed)
    bad = _edit_ssd_ssp(
        rich_system,
        tmp_path,
        lambda s: re.sub(
            r'\s*<ssc:Annotation type="org.uamkit.cosimulation">.*?</ssc:Annotation>',
            "",
            s,
            flags=re.S,
        ),
    )
    msg = f"{bad}: the DefaultExperiment has no org.uamkit.cosimulation annotation"
    with pytest.raises(ValueError, match=re.escape(msg)):
        ssp.simulate_system(bad)
    other = _edit_ssd_ssp(
        rich_system,
        tmp_path,
        lambda s: s.replace('type="org.uamkit.cosimulation"', 'type="org.other"'),
    )
    with pytest.raises(ValueError, match="has no org.uamkit.cosimulation annotation"):
        ssp.simulate_system(other)
    # The archive is validated against the SSP 1.0 schema before it is run.
    bogus = _edit_ssd_ssp(
        rich_system, tmp_path, lambda s: s.replace("<ssd:System ", '<ssd:System bogus="1" ')
    )
    with pytest.raises(Exception, match="Failed to validate SystemStructure.ssd"):
        ssp.simulate_system(bogus)
    msg = "macroStepSize and logInterval must be multiples of baseStepSize"
    for old, new in [
        ('macroStepSize="0.005"', 'macroStepSize="0.0055"'),
        ('logInterval="0.01"', 'logInterval="0.0125"'),
    ]:
        bad = _edit_ssd_ssp(rich_system, tmp_path, lambda s, o=old, n=new: s.replace(o, n))
        with pytest.raises(ValueError, match=re.escape(f"{bad}: {msg}")):
            ssp.simulate_system(bad)


def test_the_log_interval_and_macro_step_of_the_annotation_drive_the_run(
    rich_system: Path, tmp_path: Path
) -> None:
    coarse = _edit_ssd_ssp(
        rich_system, tmp_path, lambda s: s.replace('logInterval="0.01"', 'logInterval="0.03"')
    )
    res = ssp.simulate_system(coarse, stop_time=0.09)
    np.testing.assert_allclose(res.t, [0.0, 0.03, 0.06, 0.09], rtol=0, atol=1e-12)
    fine = ssp.simulate_system(rich_system, stop_time=0.09)
    for key, col in res.columns.items():
        assert np.array_equal(col, fine[key][::3]), key


def test_components_are_freed_and_unpacked_folders_removed(
    rich_system: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    made: list[str] = []
    freed: list[str] = []
    terminated: list[str] = []
    real_extract, free, terminate = fmpy.extract, FMU2Slave.freeInstance, FMU2Slave.terminate

    def spy_extract(*a: Any, **kw: Any) -> Any:
        made.append(real_extract(*a, **kw))
        return made[-1]

    def spy_free(self: Any) -> Any:
        freed.append(self.instanceName)
        return free(self)

    def spy_terminate(self: Any) -> Any:
        terminated.append(self.instanceName)
        return terminate(self)

    monkeypatch.setattr(fmpy, "extract", spy_extract)
    monkeypatch.setattr(FMU2Slave, "freeInstance", spy_free)
    monkeypatch.setattr(FMU2Slave, "terminate", spy_terminate)
    ssp.simulate_system(rich_system, stop_time=0.01)
    assert len(made) == 4 and not any(Path(d).exists() for d in made)
    assert freed == terminated == ["reference", "controller", "plant"]
    # A parameter the controller refuses: the instances made so far are freed, nothing
    # is left unpacked.
    made.clear()
    freed.clear()
    terminated.clear()
    bad = _edit_ssd_ssp(
        rich_system,
        tmp_path,
        lambda s: s.replace(
            '"controller"><ssv:Integer value="1"/><!-- proposed -->',
            '"controller"><ssv:Integer value="9"/>',
        ),
        entry="resources/controller.ssv",
    )
    msg = "controller.controller = 9: expected one of 1 (proposed), 2 (baseline), 3 (se3), 4 (pid)"
    with pytest.raises(ValueError, match=re.escape(msg)):
        ssp.simulate_system(bad)
    assert freed == ["reference", "controller"] and terminated == []
    assert len(made) == 4 and not any(Path(d).exists() for d in made)


# ------------------------------------------------------------------ the master, alone


class _Fake_ssp:
    """A component for `_run`: output `y` = `gain * u + offset` (feedthrough) or the
    current time (a source); records its inputs and steps."""

    def __init__(self, feedthrough: bool, gain: float = 0.0, offset: float = 0.0) -> None:
        self.feedthrough = feedthrough
        self.gain, self.offset = gain, offset
        self.u = math.nan
        self.time = 0.0
        self.inputs: list[float] = []
        self.steps: list[tuple[float, float]] = []
        self.terminated = 0
        self.fmu = self

    def vr(self, names: list[str]) -> list[int]:
        return [{"u": 0, "y": 1}[n] for n in names]

    def get_real(self, refs: list[int]) -> list[float]:
        assert refs in ([], [1])
        return [self.gain * self.u + self.offset if self.feedthrough else self.time for _ in refs]

    def set_real(self, refs: list[int], values: list[float]) -> None:
        assert refs == [0]
        (self.u,) = values
        self.inputs.append(self.u)

    def doStep(self, currentCommunicationPoint: float, communicationStepSize: float) -> None:  # noqa: N802, N803
        self.steps.append((currentCommunicationPoint, communicationStepSize))
        self.time = currentCommunicationPoint + communicationStepSize

    def terminate(self) -> None:
        self.terminated += 1


def test_the_master_orders_feedthrough_components_and_logs_on_its_grid() -> None:
    # src (time) -> b (2 u) -> c (u + 1) -> sink; listed so that c comes before b.
    comps: dict[str, Any] = {
        "c": _Fake_ssp(True, 1.0, 1.0),
        "sink": _Fake_ssp(False),
        "b": _Fake_ssp(True, 2.0),
        "src": _Fake_ssp(False),
    }
    comps["src"].time = 1.0
    wires = [("c", "y", "sink", "u"), ("b", "y", "c", "u"), ("src", "y", "b", "u")]
    res = ssp._run(comps, wires, 1.0, 1.07, 0.01, 2, 3)
    t = 1.0 + 0.01 * np.arange(8)
    # Each input carries this communication point's value (Gauss-Seidel, no delay).
    np.testing.assert_allclose(comps["sink"].inputs, 2.0 * t + 1.0, rtol=1e-14)
    np.testing.assert_allclose(comps["b"].inputs, t, rtol=1e-14)
    assert comps["src"].inputs == []
    for c in comps.values():
        assert [s[0] for s in c.steps] == pytest.approx(list(t[:-1]), abs=1e-12)
        assert [s[1] for s in c.steps] == pytest.approx([0.01] * 7, abs=1e-12)
        assert c.terminated == 1
    np.testing.assert_allclose(res.t, [1.0, 1.03, 1.06], rtol=0, atol=1e-12)
    assert sorted(res.columns) == ["b.y", "c.y", "src.y"]
    np.testing.assert_allclose(res["c.y"], 2.0 * res.t + 1.0, rtol=1e-14)
    np.testing.assert_allclose(res["src.y"], res.t, rtol=1e-14)


def test_an_algebraic_loop_is_refused_naming_its_components() -> None:
    comps: dict[str, Any] = {
        "a": _Fake_ssp(False),
        "b": _Fake_ssp(True, 1.0),
        "c": _Fake_ssp(True, 1.0),
    }
    wires = [("b", "y", "c", "u"), ("c", "y", "b", "u"), ("a", "y", "a", "u")]
    with pytest.raises(ValueError, match=r"^an algebraic loop between b, c$"):
        ssp._run(comps, wires, 0.0, 0.01, 0.01, 1, 1)


def test_rmse_per_axis_of_position_and_attitude() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0])
    cols = {}
    for i in (1, 2, 3):
        cols[f"plant.X[{i}]"] = np.array([1.0, -1.0, 1.0, -1.0]) * i
        cols[f"reference.X_d[{i}]"] = np.zeros(4)
        cols[f"plant.euler[{i}]"] = np.array([0.0, 0.0, 0.0, 2.0 * i])
        cols[f"controller.att_ref[{i}]"] = np.array([0.0, 0.0, 0.0, i])
    r = ssp.SystemResult(t=t, columns=cols).rmse()
    assert sorted(r) == ["attitude", "position"]
    np.testing.assert_allclose(r["position"], [1.0, 2.0, 3.0], rtol=1e-15)
    np.testing.assert_allclose(r["attitude"], [0.5, 1.0, 1.5], rtol=1e-15)


# ------------------------------------------------------------------ the components


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_component_sets_every_kind_of_ssv_parameter(
    library_ssp: Path, tmp_path: Path, fmi: int
) -> None:
    d = extract(str(build_fmu(fmi, "plant", tmp_path, library=library_ssp)))
    c = ssp._Component("plant", d)
    assert c.fmi3 is (fmi == 3) and c.feedthrough is False
    c.fmu.instantiate()
    try:
        f = c.fmu
        if fmi == 3:
            f.enterInitializationMode(startTime=0.0)
        else:
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
        md = read_model_description(d)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        assert c.vr(["body_mass", "X[2]", "thrust_line"]) == [
            vr["body_mass"],
            vr["X[2]"],
            vr["thrust_line"],
        ]
        c.set_parameter("body_mass", "Real", "2.25")
        assert c.get_real([vr["body_mass"]]) == [2.25]
        ints = f.getInt64 if fmi == 3 else f.getInteger
        c.set_parameter("thrust_line", "Enumeration", "at_body_origin")
        assert list(ints([vr["thrust_line"]])) == [2]
        c.set_parameter("dryden_seed", "Integer", "12345")
        assert list(ints([vr["dryden_seed"]])) == [12345]
        for text, want in [("true", True), (" TRUE ", True), ("1", True), ("false", False)]:
            c.set_parameter("wind", "Boolean", text)
            assert list(f.getBoolean([vr["wind"]])) == [want], text
            c.set_parameter("dryden", "Boolean", "0" if want else "True")
            assert list(f.getBoolean([vr["dryden"]])) == [not want], text
        c.set_real([vr["gravity"], vr["payload_mass"]], [9.5, 0.25])
        assert c.get_real([vr["gravity"], vr["payload_mass"]]) == [9.5, 0.25]
        with pytest.raises(
            ValueError,
            match=r"^the SSV parameter plant\.mass_x is not a variable of the FMU$",
        ):
            c.set_parameter("mass_x", "Real", "1.0")
        with pytest.raises(
            ValueError,
            match=r"^plant\.actuators = 'quad': expected one of ideal, rotors$",
        ):
            c.set_parameter("actuators", "Enumeration", "quad")
    finally:
        c.fmu.freeInstance()
        shutil.rmtree(d, ignore_errors=True)


def test_only_the_controller_has_direct_feedthrough(unpacked: dict[str, str]) -> None:
    for model, want in [("controller", True), ("reference", False), ("plant", False)]:
        c = ssp._Component(model, unpacked[model])
        assert (c.name, c.feedthrough, c.live, c.fmi3) == (model, want, False, False)


#: The plant's continuous states (their derivatives are Model Exchange variables).
_STATE = [
    *(f"X[{i}]" for i in (1, 2, 3)),
    *(f"V[{i}]" for i in (1, 2, 3)),
    *(f"q[{i}]" for i in (1, 2, 3, 4)),
    *(f"omega[{i}]" for i in (1, 2, 3)),
]


def test_variables_agree_with_fmpy_for_both_fmi_versions(
    library_ssp: Path, fmi2_models: dict[str, Any]
) -> None:
    for model, md in fmi2_models.items():
        two = ssp._variables(2, model, library_ssp)
        three = ssp._variables(3, model, library_ssp)
        assert list(two) == list(three) == [v.name for v in md.modelVariables]
        # the plant's Model Exchange derivatives and event indicators (locals, last)
        ders = [n for n in two if two[n].causality == "local"]
        indicators = [f"rotor_margin_{b}[{i}]" for i in (1, 2, 3, 4) for b in ("min", "max")]
        indicators += [f"joint_margin_{b}[{j}]" for j in (1, 2, 3) for b in ("lower", "upper")]
        states = [*_STATE, *(f"{b}[{j}]" for b in ("theta", "theta_dot") for j in (1, 2, 3))]
        me = [f"der({n})" for n in states] + indicators
        assert ders == (me if model == "plant" else [])
        for v in md.modelVariables:
            items = (
                {i.name: int(i.value) for i in v.declaredType.items}
                if v.type == "Enumeration"
                else {}
            )
            unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            base: dict[str, str] = {}
            if unit:
                (u,) = [u for u in md.unitDefinitions if u.name == unit]
                dims = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                base = {k: str(getattr(u.baseUnit, k)) for k in dims if getattr(u.baseUnit, k)}
                assert (u.baseUnit.factor, u.baseUnit.offset) == (1.0, 0.0)
            want = ssp._Var(v.name, v.valueReference, v.type, v.causality, items, unit or "", base)
            assert two[v.name] == want, v.name
            assert three[v.name] == want, v.name
    # Units the tests below rely on.
    plant = ssp._variables(2, "plant", library_ssp)
    assert (plant["body_mass"].unit, plant["body_mass"].base_unit) == ("kg", {"kg": "1"})
    assert plant["tau[1]"].base_unit == {"kg": "1", "m": "2", "s": "-2"}
    assert (plant["dryden_seed"].unit, plant["wind"].unit) == ("", "")


# ------------------------------------------------------------------ the SSV set


def _xml(text: bytes | str) -> ET.Element:
    """Parsed with the comments kept (the item names of enumeration parameters)."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    parser.feed(text)
    return parser.close()


def test_the_ssv_carries_every_parameter_with_the_fmus_kind_and_value(
    rich_system: Path, fmi2_models: dict[str, Any]
) -> None:
    params = ssp.system_parameters(uamkit.Scenario.from_dict(_rich()))
    got: dict[tuple[str, str], tuple[str, str, str | None, str | None]] = {}
    want: dict[tuple[str, str], tuple[str, str, str | None, str | None]] = {}
    for comp, values in params.items():
        with zipfile.ZipFile(rich_system) as zf:
            root = _xml(zf.read(f"resources/{comp}.ssv"))
        assert root.tag == f"{{{NS_SSP['ssv']}}}ParameterSet"
        assert (root.attrib["version"], root.attrib["name"]) == ("1.0", "rich")
        rows = root.findall("ssv:Parameters/ssv:Parameter", NS_SSP)
        for p in rows:
            el, *comment = list(p)
            assert len(comment) <= 1
            text = comment[0].text if comment else None
            assert all(c.tag is ET.Comment for c in comment)
            got[comp, p.attrib["name"]] = (
                el.tag.split("}")[1],
                el.attrib["value"],
                el.attrib.get("unit"),
                text,
            )
        by_name = {v.name: v for v in fmi2_models[comp].modelVariables}
        used = set()
        for name, value in values.items():
            v = by_name[name]
            assert v.causality == "parameter", (comp, name)
            if v.type == "Enumeration":
                items = {i.name: i.value for i in v.declaredType.items}
                want[comp, name] = ("Integer", str(items[str(value)]), None, f" {value} ")
            elif v.type == "Boolean":
                want[comp, name] = ("Boolean", "true" if value else "false", None, None)
            elif v.type == "Integer":
                want[comp, name] = ("Integer", str(int(value)), None, None)
            else:
                want[comp, name] = ("Real", repr(float(value)), v.unit, None)
                used.add(v.unit)
        assert len(rows) == len(values)
        # Every unit the reals use is defined, with the FMU's base unit, once.
        units = {
            u.attrib["name"]: {k: int(x) for k, x in u[0].attrib.items()}
            for u in root.findall("ssv:Units/ssc:Unit", NS_SSP)
        }
        assert len(root.findall("ssv:Units/ssc:Unit", NS_SSP)) == len(units)
        defs = {u.name: u.baseUnit for u in fmi2_models[comp].unitDefinitions}
        assert set(units) == used - {None}
        for name, base in units.items():
            assert {k: getattr(defs[name], k) for k in base} == base
            assert all(
                getattr(defs[name], k) == 0 for k in ("kg", "m", "s", "rad") if k not in base
            )
    assert got == want
    assert got["plant", "wind"] == ("Boolean", "true", None, None)
    assert got["controller", "filter"] == ("Boolean", "false", None, None)
    assert got["plant", "dryden_seed"] == ("Integer", "7", None, None)
    assert got["controller", "derivative_form"] == ("Integer", "2", None, " advance_first ")
    assert got["plant", "thrust_line"] == ("Integer", "2", None, " at_body_origin ")
    assert got["plant", "body_mass"][2] == "kg"


def test_the_ssv_refuses_what_the_fmus_do_not_have(library_ssp: Path) -> None:
    variables = {c: ssp._variables(2, m, library_ssp) for c, m in ssp.COMPONENTS.items()}
    with pytest.raises(
        ValueError, match=r"^plant\.rotor_count is not a parameter of the plant FMU$"
    ):
        ssp._ssv("x", "plant", {"rotor_count": 4}, variables["plant"])
    with pytest.raises(ValueError, match=r"^plant\.X\[1\] is not a parameter of the plant FMU$"):
        ssp._ssv("x", "plant", {"X[1]": 0.0}, variables["plant"])
    msg = (
        r"^reference\.trajectory = 'spiral': expected one of paper, hover, circle, helix, "
        r"figure_eight, waypoints$"
    )
    for form in ssp.ENUMERATIONS:
        with pytest.raises(ValueError, match=msg):
            ssp._ssv(
                "x",
                "reference",
                {"trajectory": "spiral"},
                variables["reference"],
                enumerations=form,
            )
    with pytest.raises(
        ValueError, match=r"^enumerations = 'int': expected one of integer, enumeration$"
    ):
        ssp._ssv("x", "reference", {"omega": 1.0}, variables["reference"], enumerations="int")
    values = {"waypoint_count": 3.0, "omega": 2, "trajectory": "circle"}
    text = ssp._ssv("a<b", "reference", values, variables["reference"])
    root = ET.fromstring(text)
    assert root.attrib["name"] == "a<b"
    rows = list(root.iter(f"{{{NS_SSP['ssv']}}}Parameter"))
    assert [p.attrib["name"] for p in rows] == ["waypoint_count", "omega", "trajectory"]
    assert [list(p)[0].attrib for p in rows] == [
        {"value": "3"},
        {"value": "2.0", "unit": "rad/s"},
        {"value": "3"},
    ]
    assert "<!-- circle -->" in text
    assert [(u.attrib, u[0].attrib) for u in root.findall("ssv:Units/ssc:Unit", NS_SSP)] == [
        ({"name": "rad/s"}, {"s": "-1", "rad": "1"})
    ]
    named = ssp._ssv("n", "reference", values, variables["reference"], enumerations="enumeration")
    assert [list(p)[0].attrib for p in ET.fromstring(named).iter(f"{{{NS_SSP['ssv']}}}Parameter")][
        2
    ] == {"value": "circle"}
    assert "<!--" not in named
    # No real with a unit, no ssv:Units.
    assert "Units" not in ssp._ssv("n", "reference", {"waypoint_count": 1}, variables["reference"])


# ------------------------------------------------------------------ the SSD


def test_the_ssd_describes_the_system_the_scenario_and_the_master(
    rich_system: Path, fmi2_models: dict[str, Any]
) -> None:
    with zipfile.ZipFile(rich_system) as zf:
        names = sorted(zf.namelist())
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    assert names == [
        "SystemStructure.ssd",
        "resources/controller.ssv",
        "resources/plant.ssv",
        "resources/reference.ssv",
        "resources/uamkit_controller.fmu",
        "resources/uamkit_plant.fmu",
        "resources/uamkit_reference.fmu",
    ]
    assert not list(rich_system.parent.glob("*.part"))
    with zipfile.ZipFile(rich_system) as zf:
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in zf.infolist())
    assert root.tag == f"{{{NS_SSP['ssd']}}}SystemStructureDescription"
    assert root.attrib == {"version": "1.0", "name": "rich", "generationTool": "uamkit"}
    system = root.find("ssd:System", NS_SSP)
    assert system is not None
    assert system.attrib == {"name": "rich", "description": 'Rich & "quoted" <system>'}
    # Parameters are bound at each component, none at the system.
    assert system.find("ssd:ParameterBindings", NS_SSP) is None
    assert [ssp.ssv_path(c) for c in ssp.COMPONENTS] == [
        "resources/reference.ssv",
        "resources/controller.ssv",
        "resources/plant.ssv",
    ]
    wired: dict[str, set[str]] = {"reference": set(), "controller": set(), "plant": set()}
    for a, ca, b, cb in ssp.connections():
        wired[a].add(ca)
        wired[b].add(cb)
    comps = system.findall("ssd:Elements/ssd:Component", NS_SSP)
    assert [c.attrib["name"] for c in comps] == ["reference", "controller", "plant"]
    units_used: set[str] = set()
    for c in comps:
        name = c.attrib["name"]
        assert c.attrib == {
            "name": name,
            "type": "application/x-fmu-sharedlibrary",
            "source": f"resources/uamkit_{name}.fmu",
        }
        assert [e.tag.split("}")[1] for e in c] == ["Connectors", "ParameterBindings"]
        bindings = c.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS_SSP)
        assert [b.attrib for b in bindings] == [{"source": f"resources/{name}.ssv"}]
        assert list(bindings[0]) == []
        connectors = c.findall("ssd:Connectors/ssd:Connector", NS_SSP)
        want_vars = [v for v in fmi2_models[name].modelVariables if v.name in wired[name]]
        want = [{"name": v.name, "kind": v.causality} for v in want_vars]
        assert [x.attrib for x in connectors] == want
        assert len(want) == len(wired[name])
        for x, v in zip(connectors, want_vars, strict=True):
            unit = {} if v.unit is None else {"unit": v.unit}  # the quaternion has none
            assert [(e.tag, e.attrib) for e in x] == [(f"{{{NS_SSP['ssc']}}}Real", unit)]
            units_used.update(unit.values())
    # Every unit the connectors use is defined once, with the FMUs' base unit.
    units = root.findall("ssd:Units/ssc:Unit", NS_SSP)
    defs = {u.name: u.baseUnit for m in fmi2_models.values() for u in m.unitDefinitions}
    assert sorted(u.attrib["name"] for u in units) == sorted(units_used)
    assert units_used >= {"m", "m/s", "m/s2", "rad", "rad/s", "N", "N.m"}
    for u in units:
        (base,) = list(u)
        assert base.tag == f"{{{NS_SSP['ssc']}}}BaseUnit"
        want_base = {
            k: str(getattr(defs[u.attrib["name"]], k))
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
            if getattr(defs[u.attrib["name"]], k)
        }
        assert base.attrib == want_base
    # ssd:Units sits between the system and the experiment (the schema's order).
    assert [e.tag.split("}")[1] for e in root] == ["System", "Units", "DefaultExperiment"]
    conns = system.findall("ssd:Connections/ssd:Connection", NS_SSP)
    assert [
        (
            x.attrib["startElement"],
            x.attrib["startConnector"],
            x.attrib["endElement"],
            x.attrib["endConnector"],
        )
        for x in conns
    ] == ssp.connections()
    assert all(len(x.attrib) == 4 for x in conns)
    exp = root.find("ssd:DefaultExperiment", NS_SSP)
    assert exp is not None and exp.attrib == {"startTime": "0.0", "stopTime": "0.6"}
    ann = exp.findall("ssd:Annotations/ssc:Annotation", NS_SSP)
    assert [a.attrib for a in ann] == [{"type": ssp.OSP_ANNOTATION}, {"type": ssp.ANNOTATION}]
    assert ssp.ANNOTATION == "org.uamkit.cosimulation"
    assert ssp.OSP_ANNOTATION == "com.opensimulationplatform"
    # The step as libcosim reads it: osp:Algorithm/osp:FixedStepAlgorithm, no attribute
    # on osp:Algorithm (libcosim would take one for an unknown algorithm).
    (algorithm,) = list(ann[0])
    assert (algorithm.tag, algorithm.attrib) == (f"{{{NS_SSP['osp']}}}Algorithm", {})
    (fixed,) = list(algorithm)
    assert fixed.tag == f"{{{NS_SSP['osp']}}}FixedStepAlgorithm"
    assert fixed.attrib == {"baseStepSize": "0.001"}
    (cosim,) = list(ann[1])
    assert cosim.tag == f"{{{UAMKIT_NS}}}CoSimulation"
    assert cosim.attrib == {
        "macroStepSize": "0.005",
        "logInterval": "0.01",
        "master": MASTER,
    }


def test_connections_wire_reference_and_plant_into_the_controller_and_back() -> None:
    ref = ["X_d[1]", "X_d[2]", "X_d[3]", "V_d[1]", "V_d[2]", "V_d[3]"]
    ref += ["A_d[1]", "A_d[2]", "A_d[3]", "yaw_d"]
    state = ["X[1]", "X[2]", "X[3]", "V[1]", "V[2]", "V[3]", "q[1]", "q[2]", "q[3]", "q[4]"]
    state += ["omega[1]", "omega[2]", "omega[3]"]
    want = [("reference", n, "controller", n) for n in ref]
    want += [("plant", n, "controller", n) for n in state]
    want += [("controller", n, "plant", n) for n in ["f", "tau[1]", "tau[2]", "tau[3]"]]
    assert ssp.connections() == want
    assert ssp.COMPONENTS == {
        "reference": "reference",
        "controller": "controller",
        "plant": "plant",
    }


def test_write_system_names_the_archive_and_uses_the_given_library(
    tmp_path: Path, library_ssp: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = ssp.write_system(
        "hover", tmp_path / "new" / "dir", controller="se3", library=library_ssp
    )
    assert path == tmp_path / "new" / "dir" / "hover-se3.ssp"
    with zipfile.ZipFile(path) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
        ssv = ET.fromstring(zf.read("resources/controller.ssv"))
        fmu = extract_fmu(zf, "uamkit_controller", tmp_path)
    assert root.attrib["name"] == "hover-se3"
    assert ssv.attrib["name"] == "hover-se3"
    exp = root.find("ssd:DefaultExperiment", NS_SSP)
    assert exp is not None and exp.attrib["stopTime"] == "10.0"
    assert read_model_description(fmu).fmiVersion == "2.0"
    values = {
        p.attrib["name"]: list(p)[0].attrib["value"]
        for p in ssv.iter(f"{{{NS_SSP['ssv']}}}Parameter")
    }
    assert values["controller"] == "3"  # se3
    assert values["k_x"] == repr(HOVER_SE3["k_x"])
    # The given library builds the FMUs and describes their variables.
    copy_lib = tmp_path / "copy" / "libuamkit_fmu.so"
    copy_lib.parent.mkdir()
    shutil.copyfile(library_ssp, copy_lib)
    used: list[object] = []
    build, describe = ssp.build_fmu, ssp.model_description

    def spy_build(*a: Any, **kw: Any) -> Path:
        used.append(("build", kw["library"]))
        return build(*a, **kw)

    def spy_describe(*a: Any, **kw: Any) -> str:
        used.append(("describe", kw["library"]))
        return describe(*a, **kw)

    monkeypatch.setattr(ssp, "build_fmu", spy_build)
    monkeypatch.setattr(ssp, "model_description", spy_describe)
    ssp.write_system("hover", tmp_path / "copy", fmi_version=3, library=str(copy_lib))
    # (system_parameters reads the controller's variables from the default library)
    assert (
        used
        == [("describe", library_ssp)] + [("describe", copy_lib)] * 3 + [("build", copy_lib)] * 3
    )
    missing = tmp_path / "missing.so"
    with pytest.raises(OSError):
        ssp.write_system("hover", tmp_path, library=missing)


HOVER_SE3: dict[str, Any] = (
    uamkit.load_scenario("hover").with_controller("se3").to_dict()["controller"]
)


# ------------------------------------------------------------------ parameters


def test_the_plant_parameters_of_the_rich_scenario() -> None:
    d = _rich()
    p = ssp._plant(d)

    def vec(name: str, values: list[float]) -> dict[str, float]:
        return {f"{name}[{i}]": v for i, v in enumerate(values, start=1)}

    want: dict[str, Any] = {
        "body_mass": 1.5,
        "gravity": 9.79,
        "payload_mass": 0.3,
        "t_grasp": 0.4,
        "internal_step": 0.001,
        **vec("J_b", [0.02, 0.023, 0.035]),
        "thrust_line": "at_body_origin",
        "actuators": "ideal",
        "joint_trajectory": "fixed",
        **vec("joint_angle", [0.1, -0.2, 0.3]),
        **vec("X0", [0.1, -0.1, 0.2]),
        **vec("V0", [0.05, 0.0, 0.1]),
        **vec("euler0", [0.02, -0.01, 0.1]),
        **vec("omega0", [0.01, 0.02, -0.01]),
        **vec("mount_translation", [0.01, -0.01, -0.06]),
        **vec("mount_rpy", [3.1, 0.01, 0.02]),
        **vec("link_mass", [0.06, 0.07, 0.1]),
        **vec("force_constant", [0.1, 0.2, -0.1]),
        **vec("force_sin1_amplitude", [0.2, 0.1, 0.3]),
        **vec("force_sin1_omega", [3.0, 4.0, 5.0]),
        **vec("force_sin1_phase", [0.1, 0.2, 0.3]),
        **vec("force_sin2_amplitude", [0.05, 0.15, 0.1]),
        **vec("force_sin2_omega", [7.0, 6.0, 8.0]),
        **vec("force_sin2_phase", [0.0, 0.0, 0.0]),
        "force_step_time": 0.3,
        **vec("force_step", [0.3, -0.2, 0.4]),
        **vec("torque_sin1_amplitude", [0.01, 0.02, 0.005]),
        **vec("torque_sin1_omega", [5.0, 6.0, 7.0]),
        **vec("torque_sin1_phase", [0.5, 0.0, 1.0]),
        "wind": True,
        **vec("wind_mean", [1.0, 0.5, -0.2]),
        "drag_coefficient": 0.25,
        "dryden": True,
        "dryden_altitude": 6.0,
        "dryden_w20": 4.0,
        "dryden_airspeed": 2.5,
        "dryden_seed": 7,
        "dryden_dt": 0.001,
        "gust": True,
        "gust_t0": 0.2,
        "gust_duration": 0.3,
        **vec("gust_amplitude", [1.0, -0.5, 0.3]),
    }
    for j, row in enumerate(d["arm"]["dh"], start=1):
        for key in ("alpha", "a", "d", "theta"):
            want[f"dh_{key}[{j}]"] = row[key]
    assert p == want
    assert isinstance(p["dryden_seed"], int) and not isinstance(p["dryden_seed"], bool)
    # Defaults of a minimal dict: the paper joints, no disturbance table, dryden dt.
    m = _hover()
    m["plant"] = dict(m["plant"], thrust_line="through-cog")
    m["arm"]["joints"] = {"type": "paper"}
    del m["disturbance"]
    p = ssp._plant(m)
    assert p["joint_trajectory"] == "paper" and p["thrust_line"] == "through_cog"
    assert not any(
        k.startswith(("joint_angle", "force", "torque", "wind", "dryden", "gust")) for k in p
    )
    m["disturbance"] = {"wind": {"dryden": {"altitude": 1.0, "w20": 2.0, "airspeed": 3.0}}}
    p = ssp._plant(m)
    assert (p["dryden_seed"], p["dryden_dt"], p["wind"], p["dryden"]) == (0, 0.001, True, True)
    assert "gust" not in p
    del m["plant"]["ideal_attitude"]
    assert ssp._plant(m)["body_mass"] == 1.68


def test_plant_refusals_name_the_field_value_and_reason() -> None:
    d = _hover()
    d["plant"]["ideal_attitude"] = True
    why = (
        "the plant FMU integrates the full attitude dynamics (the ideal-attitude mode "
        "needs the controller's reference inside the plant)"
    )
    with pytest.raises(ValueError, match=_refused("plant.ideal_attitude", True, why)):
        ssp._plant(d)
    d = _hover()
    d["plant"]["thrust_line"] = "above"
    with pytest.raises(
        ValueError, match=_refused("plant.thrust_line", "above", "not a plant FMU choice")
    ):
        ssp._plant(d)
    d = _hover()
    d["arm"]["joints"] = {"type": "spline", "t": [0.0]}
    why = "the FMUs have the paper, fixed and samples joints"
    with pytest.raises(ValueError, match=_refused("arm.joints.type", "spline", why)):
        ssp._plant(d)
    d["arm"]["joints"] = {"type": "samples", "t": [0.1 * i for i in range(17)]}
    d["arm"]["joints"]["angles"] = [[0.0, 0.0, 0.0]] * 17
    with pytest.raises(
        ValueError, match=_refused("arm.joints.t", "17 samples", "the FMUs take 16")
    ):
        ssp._plant(d)
    for dh in (HOVER["arm"]["dh"][:3], [*HOVER["arm"]["dh"], HOVER["arm"]["dh"][3]]):
        d = _hover()
        d["arm"]["dh"] = copy.deepcopy(dh)
        why = "the plant FMU has 3 joints and a fixed tool row"
        with pytest.raises(ValueError, match=_refused("arm.dh", dh, why)):
            ssp._plant(d)
    for seed, ok in [(-1, False), (0, True), (2**31 - 1, True), (2**31, False)]:
        d = _hover()
        d["disturbance"] = {
            "wind": {"dryden": {"altitude": 1.0, "w20": 2.0, "airspeed": 3.0, "seed": seed}}
        }
        if ok:
            assert ssp._plant(d)["dryden_seed"] == seed
        else:
            why = "the plant FMU takes seeds < 2^31"
            with pytest.raises(
                ValueError, match=_refused("disturbance.wind.dryden.seed", seed, why)
            ):
                ssp._plant(d)


def test_an_arm_without_its_fixed_tool_row_is_refused_by_field() -> None:
    d = _hover()
    d["arm"]["dh"][3]["joint"] = True  # four rows, but four joints
    why = "the plant FMU has 3 joints and a fixed tool row"
    with pytest.raises(ValueError, match=_refused("arm.dh", d["arm"]["dh"], why)):
        ssp._plant(d)


@pytest.mark.parametrize("time_constant", [0.0, 0.03])
def test_rotor_actuators_are_refused_the_controller_outputs_f_and_tau(
    time_constant: float,
) -> None:
    """The plant FMU's rotor mode takes rotor[1..4] and ignores f and tau: a system with
    rotors would fly its rotors at their start values (a bug found by the co-simulation
    test above: lag-free rotors were mapped and the system diverged from the native run)."""
    d = _hover()
    act = {
        "type": "rotors",
        "arm_length": 0.2,
        "yaw_coefficient": 0.01,
        "thrust_min": 0.5,
        "thrust_max": 9.0,
        "time_constant": time_constant,
    }
    d["plant"]["actuators"] = act
    why = (
        "the controller FMU outputs f and tau, which the plant FMU takes with ideal "
        "actuators only (its rotor mode takes rotor thrusts)"
    )
    with pytest.raises(ValueError, match=_refused("plant.actuators", act, why)):
        ssp._plant(d)
    with pytest.raises(ValueError, match=re.escape("`plant.actuators` = ")):
        ssp.system_parameters(uamkit.Scenario.from_dict(d))


def test_wind_without_a_mean_is_still_air_with_the_default_drag() -> None:
    d = _hover()
    d["disturbance"] = {"wind": {}}
    p = ssp._plant(d)
    assert p["wind"] is True
    assert [p[f"wind_mean[{i}]"] for i in (1, 2, 3)] == [0.0, 0.0, 0.0]
    assert p["drag_coefficient"] == 0.3
    assert "dryden" not in p and "gust" not in p
    d["disturbance"] = {"wind": {"mean": [1.0, -2.0, 0.5], "drag_coefficient": 0.7}}
    p = ssp._plant(d)
    assert [p[f"wind_mean[{i}]"] for i in (1, 2, 3)] == [1.0, -2.0, 0.5]
    assert p["drag_coefficient"] == 0.7


def test_profiles_map_in_the_plants_order_and_refuse_what_it_lacks() -> None:
    const = {"type": "constant", "value": [1.0, 2.0, 3.0]}
    sin = {"type": "sinusoid", "amplitude": [1.0, 1.0, 1.0], "omega": [2.0, 2.0, 2.0]}
    step = {"type": "step", "t0": 1.5, "value": [0.5, 0.5, 0.5]}
    assert ssp._profile("force", {"type": "zero"}, "f") == {}
    assert ssp._profile("force", {}, "f") == {}
    assert ssp._profile("torque", {"type": "sum", "terms": [{}, {"type": "zero"}]}, "t") == {}
    got = ssp._profile("torque", step, "t")
    assert got == {
        "torque_step_time": 1.5,
        "torque_step[1]": 0.5,
        "torque_step[2]": 0.5,
        "torque_step[3]": 0.5,
    }
    got = ssp._profile(
        "force", {"type": "sum", "terms": [const, sin, {"type": "zero"}, sin, step]}, "x"
    )
    assert got["force_constant[3]"] == 3.0 and got["force_sin2_omega[1]"] == 2.0
    assert got["force_sin1_phase[2]"] == 0.0 and got["force_step_time"] == 1.5
    assert len(got) == 3 + 2 * 9 + 4
    field = "disturbance.torque"

    def refused(terms: list[dict[str, Any]], k: int, what: str, value: object, why: str) -> None:
        with pytest.raises(ValueError, match=_refused(f"{field}.terms[{k}]{what}", value, why)):
            ssp._profile("torque", {"type": "sum", "terms": terms}, field)

    refused([const, const], 1, "", const, "the plant FMU has one constant part")
    refused([sin, sin, sin], 2, "", sin, "the plant FMU has two sinusoids per channel")
    refused([step, step], 1, "", step, "the plant FMU has one step per channel")
    why = "the plant FMU sums constant, sinusoids, step in that order"
    refused([sin, const], 1, ".type", "constant", why)
    refused([step, sin], 1, ".type", "sinusoid", why)
    refused([const, step, sin], 2, ".type", "sinusoid", why)
    refused(
        [const, {"type": "sampled"}],
        1,
        ".type",
        "sampled",
        "the plant FMU has constant, sinusoid and step parts only",
    )
    # A single profile is named by its own field.
    why = "the plant FMU has constant, sinusoid and step parts only"
    with pytest.raises(ValueError, match=_refused("disturbance.force.type", "ramp", why)):
        ssp._profile("force", {"type": "ramp"}, "disturbance.force")


def test_reference_parameters_of_every_trajectory_type() -> None:
    def ref(tr: dict[str, Any]) -> dict[str, Any]:
        return ssp._reference({"trajectory": tr})

    assert ref({"type": "paper", "yaw": 3.0}) == {"trajectory": "paper"}
    assert ref({"type": "hover"}) == {
        "trajectory": "hover",
        "center[1]": 0.0,
        "center[2]": 0.0,
        "center[3]": 0.0,
        "yaw": 0.0,
    }
    assert ref({"type": "hover", "position": [1.0, 2.0, 3.0], "yaw": 0.5}) == {
        "trajectory": "hover",
        "center[1]": 1.0,
        "center[2]": 2.0,
        "center[3]": 3.0,
        "yaw": 0.5,
    }
    center = {"center[1]": 0.1, "center[2]": 0.2, "center[3]": 0.3}
    base = {"center": [0.1, 0.2, 0.3], "omega": 0.4}
    assert ref({"type": "circle", "radius": 2.0, **base}) == {
        "trajectory": "circle",
        **center,
        "omega": 0.4,
        "radius": 2.0,
        "yaw": 0.0,
    }
    assert ref({"type": "helix", "radius": 2.0, "climb_rate": 0.5, "yaw": 1.0, **base}) == {
        "trajectory": "helix",
        **center,
        "omega": 0.4,
        "radius": 2.0,
        "climb_rate": 0.5,
        "yaw": 1.0,
    }
    assert ref({"type": "figure-eight", "a": 1.5, **base}) == {
        "trajectory": "figure_eight",
        **center,
        "omega": 0.4,
        "a": 1.5,
        "yaw": 0.0,
    }
    pts = [[float(i), 10.0 + i, 20.0 + i] for i in range(8)]
    got = ref({"type": "waypoints", "points": pts, "times": [0.5 * i for i in range(8)]})
    want: dict[str, Any] = {"trajectory": "waypoints", "waypoint_count": 8}
    for i in range(8):
        want[f"waypoint_x[{i + 1}]"] = float(i)
        want[f"waypoint_y[{i + 1}]"] = 10.0 + i
        want[f"waypoint_z[{i + 1}]"] = 20.0 + i
        want[f"waypoint_t[{i + 1}]"] = 0.5 * i
    want["yaw"] = 0.0
    assert got == want
    with pytest.raises(
        ValueError, match=_refused("trajectory.points", 9, "the reference FMU has 8 waypoints")
    ):
        ref({"type": "waypoints", "points": [*pts, [0.0, 0.0, 0.0]], "times": list(range(9))})
    why = "the reference FMU has paper, hover, circle, helix, figure-eight, waypoints"
    with pytest.raises(ValueError, match=_refused("trajectory.type", "spiral", why)):
        ref({"type": "spiral"})


def test_controller_parameters_and_refusals(library_ssp: Path) -> None:
    ctrl_vars = ssp._variables(2, "controller", library_ssp)
    d = _rich()
    p = ssp._controller(d, ctrl_vars)
    c = d["controller"]
    want: dict[str, Any] = {
        "controller": "proposed",
        "mass": 1.5 + sum([0.06, 0.07, 0.1]) + 0.3,
        "gravity": 9.79,
        "outer_period": 0.005,
        "inner_period": 0.001,
        "J[1]": 0.02,
        "J[2]": 0.023,
        "J[3]": 0.035,
        "derivative_form": "advance_first",
    }
    for key, value in c.items():
        if key in ("type", "derivative_form"):
            continue
        if isinstance(value, list):
            want.update({f"{key}[{i}]": v for i, v in enumerate(value, start=1)})
        else:
            want[key] = value
    assert p == want
    assert p["mass"] == pytest.approx(2.03, rel=1e-15)
    assert p["filter"] is False and p["dob"] is True
    assert isinstance(p["alpha"], float) and isinstance(p["k_angle[1]"], float)
    d["controller"]["xi"] = 1  # an integer gain is written as a float
    assert ssp._controller(d, ctrl_vars)["xi"] == 1.0
    assert isinstance(ssp._controller(d, ctrl_vars)["xi"], float)
    for key, value, why in [
        ("k_angle", [1.0, 2.0, 3.0, 4.0], "no such controller FMU parameter"),
        ("k_magic", [1.0], "no such controller FMU parameter"),
        ("gain", 2.0, "no such controller FMU parameter"),
        ("derivative_form", "sideways", "expected one of output_first, advance_first"),
    ]:
        bad = _rich()
        bad["controller"][key] = value
        with pytest.raises(ValueError, match=_refused(f"controller.{key}", value, why)):
            ssp._controller(bad, ctrl_vars)


def test_system_parameters_take_the_controller_and_refuse_sensors() -> None:
    p = ssp.system_parameters("hover", "pid")
    assert sorted(p) == ["controller", "plant", "reference"]
    assert list(p) == ["reference", "controller", "plant"]
    assert p["controller"]["controller"] == "pid"
    assert p["controller"]["rate_p[1]"] == 40.0
    assert p["reference"]["center[3]"] == 1.0
    assert p["plant"]["body_mass"] == 1.68
    assert ssp.system_parameters("hover")["controller"]["controller"] == "proposed"
    sensors = uamkit.load_scenario("paper-attitude-s1-mocap").to_dict()["sensors"]
    with pytest.raises(
        ValueError, match=_refused("sensors", sensors, "the FMUs see the true state")
    ):
        ssp.system_parameters("paper-attitude-s1-mocap")


def test_the_plant_names_the_disturbance_field_it_refuses() -> None:
    sin = {"type": "sinusoid", "amplitude": [1.0, 1.0, 1.0], "omega": [2.0, 2.0, 2.0]}
    why = "the plant FMU has two sinusoids per channel"
    for channel in ("force", "torque"):
        d = _hover()
        d["disturbance"] = {channel: {"type": "sum", "terms": [sin, sin, sin]}}
        field = f"disturbance.{channel}.terms[2]"
        with pytest.raises(ValueError, match=_refused(field, sin, why)):
            ssp._plant(d)


def test_a_written_system_is_deflated(tmp_path: Path) -> None:
    path = ssp.write_system(uamkit.Scenario.from_dict(_hover()), tmp_path)
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
    assert infos and all(i.compress_type == zipfile.ZIP_DEFLATED for i in infos)


def test_variables_of_every_fmi3_type(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    xml = """<fmiModelDescription fmiVersion="3.0">
  <TypeDefinitions>
    <EnumerationType name="Mode">
      <Item name="a" value="1"/><Item name="b" value="2"/>
    </EnumerationType>
  </TypeDefinitions>
  <ModelVariables>
    <Float64 name="x" valueReference="1" causality="output"/>
    <Int64 name="n" valueReference="2" causality="parameter"/>
    <Int32 name="k" valueReference="3" causality="parameter"/>
    <Boolean name="on" valueReference="4" causality="parameter"/>
    <Enumeration name="mode" valueReference="5" causality="parameter" declaredType="Mode"/>
  </ModelVariables>
</fmiModelDescription>"""
    seen: list[tuple[int, str, Path]] = []

    def fake(fmi: int, model: str, library: Path) -> str:
        seen.append((fmi, model, library))
        return xml

    monkeypatch.setattr(ssp, "model_description", fake)
    got = ssp._variables(3, "plant", tmp_path)
    assert seen == [(3, "plant", tmp_path)]
    assert {n: (v.vr, v.kind, v.causality) for n, v in got.items()} == {
        "x": (1, "Real", "output"),
        "n": (2, "Integer", "parameter"),
        "k": (3, "Integer", "parameter"),
        "on": (4, "Boolean", "parameter"),
        "mode": (5, "Enumeration", "parameter"),
    }
    assert got["mode"].items == {"a": 1, "b": 2} and got["x"].items == {}


# ------------------------------------------------------------ the actuated arm (SPEC §11)

_JOINT_WIRES = [
    *(("plant", f"theta_m[{i}]", "controller", f"theta[{i}]") for i in (1, 2, 3)),
    *(("plant", f"theta_dot_m[{i}]", "controller", f"theta_dot[{i}]") for i in (1, 2, 3)),
    *(("controller", f"tau_joint[{i}]", "plant", f"tau_joint[{i}]") for i in (1, 2, 3)),
]


def test_an_actuated_system_wires_the_joints_and_a_prescribed_one_does_not() -> None:
    assert connections(actuated=True) == connections() + _JOINT_WIRES
    assert not {w[1] for w in connections()} & {"theta_m[1]", "tau_joint[1]"}


def test_the_actuated_parameters_of_both_fmus() -> None:
    d = uamkit.load_scenario("hover-reach").to_dict()
    d["arm"]["drive"] = {"torque_max": [3.0, 4.0, 5.0], "viscous": 0.1, "limits": [[-1, 1]] * 3}
    d["arm"]["link_inertias"] = [[1e-4, 2e-4, 3e-4]] * 3
    d["arm"]["controller"] = {"type": "computed-torque", "omega_n": 30.0}
    p = system_parameters(uamkit.Scenario.from_dict(d))
    plant, ctrl = p["plant"], p["controller"]
    assert plant["arm_actuation"] == ctrl["arm_actuation"] == "torque"
    assert [plant[f"torque_max[{j}]"] for j in (1, 2, 3)] == [3.0, 4.0, 5.0]
    assert [plant[f"viscous[{j}]"] for j in (1, 2, 3)] == [0.1] * 3
    assert plant["joint_limits"] is True
    assert (plant["limit_lower[2]"], plant["limit_upper[2]"]) == (-1.0, 1.0)
    assert "torque_max[1]" not in ctrl  # the drives are the plant's
    for comp in (plant, ctrl):
        assert comp["link_inertia_zz[3]"] == 3e-4
        assert comp["joint_trajectory"] == "samples"
        assert comp["joint_sample_count"] == 10
        assert comp["joint_interpolation"] == "quintic"
        assert comp["joint_sample_t[4]"] == 1.15
        assert comp["joint_sample_angle_2[1]"] == -1.4
    assert ctrl["arm_controller"] == "computed_torque"
    assert ctrl["arm_omega_n"] == 30.0
    assert ctrl["payload_mass"] == 1.0 and ctrl["dh_alpha[2]"] == -math.pi / 2
    # A prescribed scenario writes none of them (its SSV is as before).
    prescribed = system_parameters("paper-attitude-s1")
    assert "arm_actuation" not in prescribed["plant"]
    assert "arm_actuation" not in prescribed["controller"]


def test_actuated_refusals_name_the_field() -> None:
    d = uamkit.load_scenario("hover-reach").to_dict()
    d["arm"]["drive"] = {"torque_max": math.inf}
    why = "the FMUs take 3 finite values, one per joint"
    with pytest.raises(ValueError, match=_refused("arm.drive.torque_max", math.inf, why)):
        system_parameters(uamkit.Scenario.from_dict(d))
    d = uamkit.load_scenario("hover-reach").to_dict()
    d["arm"]["joints"]["t"] = [0.01 * i for i in range(17)]
    d["arm"]["joints"]["angles"] = [[0.0, -1.4, 1.4]] * 17
    with pytest.raises(
        ValueError, match=_refused("arm.joints.t", "17 samples", "the FMUs take 16")
    ):
        system_parameters(uamkit.Scenario.from_dict(d))


@pytest.mark.parametrize(
    ("name", "duration", "fmi"),
    [("paper-attitude-s1-actuated", 0.6, 2), ("hover-reach", 1.25, 3)],
)
def test_actuated_systems_cosimulate_exactly_as_the_native_run(
    tmp_path: Path, name: str, duration: float, fmi: int
) -> None:
    d = uamkit.load_scenario(name).to_dict()
    d["duration"] = duration
    sc = uamkit.Scenario.from_dict(d)
    native = uamkit.simulate(sc)
    res = simulate_system(write_system(sc, tmp_path, fmi_version=fmi))
    _assert_equals_native(res, native)
    for i in (1, 2, 3):
        assert np.array_equal(res[f"plant.theta_m[{i}]"], native.theta[:, i - 1]), i
        assert np.array_equal(res[f"plant.theta_dot_m[{i}]"], native.theta_dot[:, i - 1]), i
        # The command up to the last row (there the native log repeats the last one).
        got = res[f"controller.tau_joint[{i}]"][:-1]
        assert np.array_equal(got, native.tau_joint_cmd[:-1, i - 1]), i
    # The joints move under the servos (not the prescribed motion); hover-reach's reach
    # saturates them.
    assert not np.array_equal(native.theta, native.theta_ref)
    if name == "hover-reach":
        assert native.joint_saturated.max() == 1.0


def test_arm_geometry_is_the_arm_both_fmus_take() -> None:
    arm = {
        "dh": [
            {"alpha": 0.5, "a": 0.03, "d": 0.01, "theta": 0.2, "joint": True},
            {"alpha": -1.5, "a": 0.06, "d": 0.0, "theta": 0.0, "joint": False},
        ],
        "mount": {"translation": [0.1, 0.2, -0.05], "rpy": [3.0, 0.0, 0.25]},
        "link_masses": [0.05, 0.08],
        "joints": {"type": "fixed", "angles": [0.3, -0.4]},
    }
    assert ssp._arm_geometry(arm) == {
        "dh_alpha[1]": 0.5, "dh_a[1]": 0.03, "dh_d[1]": 0.01, "dh_theta[1]": 0.2,
        "dh_alpha[2]": -1.5, "dh_a[2]": 0.06, "dh_d[2]": 0.0, "dh_theta[2]": 0.0,
        "mount_translation[1]": 0.1, "mount_translation[2]": 0.2,
        "mount_translation[3]": -0.05,
        "mount_rpy[1]": 3.0, "mount_rpy[2]": 0.0, "mount_rpy[3]": 0.25,
        "link_mass[1]": 0.05, "link_mass[2]": 0.08,
        "joint_trajectory": "fixed", "joint_angle[1]": 0.3, "joint_angle[2]": -0.4,
    }  # fmt: skip
    # the plant FMU's parameters hold the scenario's arm
    plant = ssp.system_parameters("paper-attitude-s1")["plant"]
    geometry = ssp._arm_geometry(uamkit.load_scenario("paper-attitude-s1").to_dict()["arm"])
    assert len(geometry) == 16 + 3 + 3 + 3 + 1  # 4 DH rows, mount, masses, "paper"
    assert {k: plant[k] for k in geometry} == geometry
