"""SSP systems (issue 13): ``uamkit fmu system`` / :func:`uamkit.ssp.write_system` writes
a schema-valid SSP 1.0 archive (reference → controller → plant, one SSV parameter set
bound at each component, stop time and step sizes from the scenario), and co-simulating
it reproduces the native run: the paper attitude scenarios with both paper controllers,
FMI 2 and FMI 3."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy.ssp.ssd import read_ssd
from fmpy.validation import validate_fmu

import uamkit
from uamkit.fmu import fmu_library
from uamkit.ssp import ANNOTATION, connections, simulate_system, system_parameters, write_system

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}


@pytest.fixture(scope="module")
def library() -> Path:
    try:
        return fmu_library(build=True)
    except (FileNotFoundError, RuntimeError) as e:
        pytest.fail(f"the FMU library is missing and could not be built: {e}")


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
    with pytest.raises(ValueError, match=r"`arm.joints.type` = 'samples'"):
        system_parameters("waypoints-grasp")
    # Wind, Dryden turbulence and a circle are representable.
    p = system_parameters("gusty-circle")
    assert p["plant"]["wind"] is True and p["plant"]["dryden"] is True
    assert p["reference"]["trajectory"] == "circle"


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
