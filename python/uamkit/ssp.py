"""A whole uamkit experiment as an SSP system (System Structure and Parameterization 1.0).

:func:`write_system` turns a scenario into ``<scenario>.ssp``: ``SystemStructure.ssd``
wiring the reference FMU → controller FMU → plant FMU (plant outputs back to the
controller), the three FMUs under ``resources/``, and one SSV parameter set per
component (``resources/<component>.ssv``, see :func:`ssv_path`), bound at that
component and named after the system, with every parameter the scenario fixes under
the name the FMU declares — the plant's mass, inertia, arm, payload, initial state and
disturbances (SPEC §4, as plant parameters), the controller's type, gains, nominal
model and periods, the reference's trajectory. Reals carry their unit (``ssc:Units``
in the SSV and the SSD); enumerations are ``ssv:Integer`` item values with the item
name in an XML comment (or ``ssv:Enumeration`` item names, ``enumerations=
"enumeration"``). The SSD's ``DefaultExperiment`` carries the scenario's start and
stop time, the Open Simulation Platform annotation (``com.opensimulationplatform``:
``osp:FixedStepAlgorithm baseStepSize``) the communication step (the inner period),
and uamkit's annotation ``org.uamkit.cosimulation`` the macro step (the outer period)
and the log interval. This is the layout independent masters apply: libcosim
(libcosimpy) ignores bindings on the system and refuses ``ssv:Enumeration`` values.

:func:`simulate_system` co-simulates such an ``.ssp`` with fmpy's FMU classes. It is a
small documented master, not fmpy's ``fmpy.ssp.simulation.simulate_ssp``: that runner
(fmpy 0.3) drives FMI 1/2 FMUs only, starts every connector at 0, uses one step size,
passes no stop time, and leaves SSV bindings to the caller. This master reads the file
with fmpy's own parser (``fmpy.ssp.ssd.read_ssd``, validated against the SSP 1.0
schema, SSV files included) and applies what independent masters apply, one parameter
set bound at each component (a system-level binding is refused, see
:func:`_bindings`). Its default scheme is Gauss–Seidel at each communication point:
read the outputs of the components without direct feedthrough (reference, plant), set
the inputs of those with it (the controller) and read their outputs, set the remaining
inputs, then ``doStep`` every component — the order in which the native loop (SPEC §6)
evaluates the same functions, so it reproduces the native run (paper-attitude-s1 and
-s2: RMSE equal to 1e-6 relative, states to 1e-9). ``algorithm="jacobi"`` runs
libcosim's fixed-step order instead: after the consistent exchange at the start time,
``doStep`` every component, then read every output and set every input, so the
controller's direct feedthrough reaches the plant one step late; libcosim's run of the
same archive matches it to rounding (≈1e-14 on the states over 50 s).

>>> from uamkit.ssp import simulate_system, write_system
>>> path = write_system("paper-attitude-s1", "out")          # doctest: +SKIP
>>> simulate_system(path).rmse()                               # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import numpy as np
import numpy.typing as npt

import uamkit
from uamkit.fmu import build_fmu, fmu_library, model_description, model_identifier

__all__ = [
    "ALGORITHMS",
    "ANNOTATION",
    "COMPONENTS",
    "ENUMERATIONS",
    "OSP_ANNOTATION",
    "SystemResult",
    "connections",
    "simulate_system",
    "ssv_path",
    "system_parameters",
    "write_system",
]

FloatArray = npt.NDArray[np.float64]

#: The components of a uamkit system, by name, with the model each one runs.
COMPONENTS: dict[str, str] = {
    "reference": "reference",
    "controller": "controller",
    "plant": "plant",
}
#: Type of the SSD annotation with uamkit's own settings (macro step, log interval).
ANNOTATION = "org.uamkit.cosimulation"
#: Type of the Open Simulation Platform's SSD annotation, which carries the
#: communication step (``osp:FixedStepAlgorithm baseStepSize``) as libcosim reads it.
OSP_ANNOTATION = "com.opensimulationplatform"
#: How enumeration parameters are written: ``ssv:Integer`` item values (the FMI 2 and 3
#: representation of an enumeration; the item name in an XML comment) or
#: ``ssv:Enumeration`` item names.
ENUMERATIONS = ("integer", "enumeration")
#: The master algorithms of :func:`simulate_system`.
ALGORITHMS = ("gauss-seidel", "jacobi")
_NS_ANNOTATION = "urn:uamkit:ssp:1"
_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
_STATE = ["X", "V", "q", "omega"]
_SIZES = {"X": 3, "V": 3, "q": 4, "omega": 3, "X_d": 3, "V_d": 3, "A_d": 3, "yaw_d": 0}
_SIZES.update({"f": 0, "tau": 3})


def _names(base: str) -> list[str]:
    n = _SIZES[base]
    return [base] if n == 0 else [f"{base}[{i}]" for i in range(1, n + 1)]


def ssv_path(component: str) -> str:
    """Where ``component``'s parameter set lives in the archive: ``resources/<component>.ssv``."""
    return f"resources/{component}.ssv"


def connections(actuated: bool = False) -> list[tuple[str, str, str, str]]:
    """The wiring as ``(start element, start connector, end element, end connector)``:
    reference ``X_d``, ``V_d``, ``A_d``, ``yaw_d`` → controller; plant ``X``, ``V``,
    ``q``, ``omega`` → controller; controller ``f``, ``tau`` → plant. With a
    torque-actuated arm (``actuated``, SPEC §11) also the joint encoders, plant
    ``theta_m`` → controller ``theta`` and ``theta_dot_m`` → ``theta_dot``, and the
    arm controller's command, controller ``tau_joint`` → plant ``tau_joint``."""
    out: list[tuple[str, str, str, str]] = []
    for base in ("X_d", "V_d", "A_d", "yaw_d"):
        out += [("reference", n, "controller", n) for n in _names(base)]
    for base in _STATE:
        out += [("plant", n, "controller", n) for n in _names(base)]
    for base in ("f", "tau"):
        out += [("controller", n, "plant", n) for n in _names(base)]
    if actuated:
        for src, dst in (("theta_m", "theta"), ("theta_dot_m", "theta_dot")):
            out += [("plant", f"{src}[{i}]", "controller", f"{dst}[{i}]") for i in (1, 2, 3)]
        out += [("controller", f"tau_joint[{i}]", "plant", f"tau_joint[{i}]") for i in (1, 2, 3)]
    return out


def _actuated(d: Mapping[str, Any]) -> bool:
    """Whether the scenario's arm is torque-actuated (SPEC §11)."""
    return bool(d["arm"].get("actuation", "prescribed") == "torque")


def _unsupported(field_name: str, value: object, why: str) -> ValueError:
    return ValueError(f"cannot write an SSP system: `{field_name}` = {value!r}: {why}")


def _vec(prefix: str, values: Sequence[float]) -> dict[str, float]:
    return {f"{prefix}[{i}]": float(v) for i, v in enumerate(values, start=1)}


def _profile(channel: str, profile: Mapping[str, Any], field_name: str) -> dict[str, float]:
    """A SPEC §4 profile as the plant's ``<channel>_*`` parameters: at most one constant,
    two sinusoids and one step (summed in that order, as the plant sums them)."""
    kind = profile.get("type", "zero")
    terms = list(profile["terms"]) if kind == "sum" else [profile]
    out: dict[str, float] = {}
    n_const = n_sin = n_step = 0
    order = {"constant": 0, "sinusoid": 1, "step": 2, "zero": -1}
    last = -1
    for k, term in enumerate(terms):
        t = term.get("type", "zero")
        here = f"{field_name}.terms[{k}]" if kind == "sum" else field_name
        if t not in order:
            raise _unsupported(
                here + ".type", t, "the plant FMU has constant, sinusoid and step parts only"
            )
        if t == "zero":
            continue
        if order[t] < last:
            raise _unsupported(
                here + ".type", t, "the plant FMU sums constant, sinusoids, step in that order"
            )
        last = order[t]
        if t == "constant":
            n_const += 1
            if n_const > 1:
                raise _unsupported(here, term, "the plant FMU has one constant part")
            out.update(_vec(f"{channel}_constant", term["value"]))
        elif t == "sinusoid":
            n_sin += 1
            if n_sin > 2:
                raise _unsupported(here, term, "the plant FMU has two sinusoids per channel")
            out.update(_vec(f"{channel}_sin{n_sin}_amplitude", term["amplitude"]))
            out.update(_vec(f"{channel}_sin{n_sin}_omega", term["omega"]))
            out.update(_vec(f"{channel}_sin{n_sin}_phase", term.get("phase", [0.0] * 3)))
        else:
            n_step += 1
            if n_step > 1:
                raise _unsupported(here, term, "the plant FMU has one step per channel")
            out[f"{channel}_step_time"] = float(term["t0"])
            out.update(_vec(f"{channel}_step", term["value"]))
    return out


def _plant(d: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    p, arm, payload, init = d["plant"], d["arm"], d["payload"], d["initial"]
    if p.get("ideal_attitude", False):
        raise _unsupported(
            "plant.ideal_attitude",
            True,
            "the plant FMU integrates the full attitude dynamics (the ideal-attitude mode "
            "needs the controller's reference inside the plant)",
        )
    out: dict[str, float | int | bool | str] = {
        "body_mass": float(p["body_mass"]),
        "gravity": float(p["gravity"]),
        "payload_mass": float(payload["mass"]),
        "t_grasp": float(payload["t_grasp"]),
        "internal_step": float(d["rates"]["inner_dt"]),
    }
    out.update(_vec("J_b", p["body_inertia"]))
    lines = {"through-cog": "through_cog", "at-body-origin": "at_body_origin"}
    if p["thrust_line"] not in lines:
        raise _unsupported("plant.thrust_line", p["thrust_line"], "not a plant FMU choice")
    out["thrust_line"] = lines[p["thrust_line"]]
    act = p["actuators"]
    # The plant FMU's rotor mode takes rotor thrusts (rotor[1..4]) and ignores f and tau,
    # the controller FMU's outputs: a system with rotors would fly open loop.
    if act["type"] != "ideal":
        raise _unsupported(
            "plant.actuators",
            act,
            "the controller FMU outputs f and tau, which the plant FMU takes with ideal "
            "actuators only (its rotor mode takes rotor thrusts)",
        )
    out["actuators"] = "ideal"
    dh = arm["dh"]
    if len(dh) != 4 or [bool(r["joint"]) for r in dh] != [True, True, True, False]:
        raise _unsupported("arm.dh", dh, "the plant FMU has 3 joints and a fixed tool row")
    out.update(_arm_geometry(arm))
    if _actuated(d):
        out.update(_arm_model(d))
        out.update(_drives(arm.get("drive", {})))
    out.update(_vec("X0", init["position"]))
    out.update(_vec("V0", init["velocity"]))
    out.update(_vec("euler0", init["euler"]))
    out.update(_vec("omega0", init["omega"]))
    dist = d.get("disturbance", {})
    out.update(_profile("force", dist.get("force", {"type": "zero"}), "disturbance.force"))
    out.update(_profile("torque", dist.get("torque", {"type": "zero"}), "disturbance.torque"))
    wind = dist.get("wind")
    if wind is not None:
        out["wind"] = True
        out.update(_vec("wind_mean", wind.get("mean", [0.0, 0.0, 0.0])))
        out["drag_coefficient"] = float(wind.get("drag_coefficient", 0.3))
        dr = wind.get("dryden")
        if dr is not None:
            seed = int(dr.get("seed", 0))
            if not 0 <= seed <= 2**31 - 1:
                raise _unsupported(
                    "disturbance.wind.dryden.seed", seed, "the plant FMU takes seeds < 2^31"
                )
            out["dryden"] = True
            out["dryden_altitude"] = float(dr["altitude"])
            out["dryden_w20"] = float(dr["w20"])
            out["dryden_airspeed"] = float(dr["airspeed"])
            out["dryden_seed"] = seed
            out["dryden_dt"] = float(dr.get("dt", 0.001))
        g = wind.get("gust")
        if g is not None:
            out["gust"] = True
            out["gust_t0"] = float(g["t0"])
            out["gust_duration"] = float(g["duration"])
            out.update(_vec("gust_amplitude", g["amplitude"]))
    return out


#: Largest number of joint samples of the FMUs (``joint_sample_*``).
_MAX_JOINT_SAMPLES = 16


def _arm_geometry(arm: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    """The arm as both FMUs take it: its DH rows (``dh_alpha[j]``, ``dh_a[j]``,
    ``dh_d[j]``, ``dh_theta[j]``, rad and m, j from 1), its mount on the body
    (``mount_translation`` m, ``mount_rpy`` rad), its link masses (kg) and its joint
    trajectory (:func:`_joints`)."""
    out: dict[str, float | int | bool | str] = {}
    for j, row in enumerate(arm["dh"], start=1):
        for key in ("alpha", "a", "d", "theta"):
            out[f"dh_{key}[{j}]"] = float(row[key])
    out.update(_vec("mount_translation", arm["mount"]["translation"]))
    out.update(_vec("mount_rpy", arm["mount"]["rpy"]))
    out.update(_vec("link_mass", arm["link_masses"]))
    out.update(_joints(arm))
    return out


def _joints(arm: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    """The joint trajectory ``arm.joints`` as the FMUs' ``joint_trajectory`` and its
    parameters (the plant's motion, or with a torque-actuated arm the arm controller's
    reference)."""
    joints = arm["joints"]
    out: dict[str, float | int | bool | str] = {}
    if joints["type"] == "paper":
        out["joint_trajectory"] = "paper"
    elif joints["type"] == "fixed":
        out["joint_trajectory"] = "fixed"
        out.update(_vec("joint_angle", joints["angles"]))
    elif joints["type"] == "samples":
        t, angles = joints["t"], joints["angles"]
        if len(t) > _MAX_JOINT_SAMPLES:
            raise _unsupported(
                "arm.joints.t", f"{len(t)} samples", f"the FMUs take {_MAX_JOINT_SAMPLES}"
            )
        out["joint_trajectory"] = "samples"
        out["joint_sample_count"] = len(t)
        out["joint_interpolation"] = str(joints.get("interpolation", "cubic"))
        out.update(_vec("joint_sample_t", t))
        for j in range(3):
            out.update(_vec(f"joint_sample_angle_{j + 1}", [row[j] for row in angles]))
    else:
        raise _unsupported(
            "arm.joints.type", joints["type"], "the FMUs have the paper, fixed and samples joints"
        )
    return out


def _per_joint(field_name: str, value: float | Sequence[float]) -> list[float]:
    """A per-joint drive field (one number for every joint or a list of 3) as 3 finite
    numbers."""
    values = [float(value)] * 3 if isinstance(value, int | float) else [float(v) for v in value]
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise _unsupported(field_name, value, "the FMUs take 3 finite values, one per joint")
    return values


def _arm_model(d: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    """The torque-actuated arm's model both FMUs share (SPEC §11): ``arm_actuation``,
    link inertias and the drives' armature (the plant's physics, the arm controller's
    nominal model)."""
    arm = d["arm"]
    out: dict[str, float | int | bool | str] = {"arm_actuation": "torque"}
    for i, diag in enumerate(arm.get("link_inertias", []), start=1):
        for axis, v in zip(("xx", "yy", "zz"), diag, strict=True):
            out[f"link_inertia_{axis}[{i}]"] = float(v)
    drive = arm.get("drive", {})
    if "armature" in drive:
        out.update(_vec("armature", _per_joint("arm.drive.armature", drive["armature"])))
    return out


def _drives(drive: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    """The plant's joint drives ``[arm.drive]`` (the fields the scenario sets; the FMU's
    defaults are the scenario's)."""
    out: dict[str, float | int | bool | str] = {}
    for key in ("torque_max", "viscous", "coulomb", "limit_stiffness", "limit_damping"):
        if key in drive:
            out.update(_vec(key, _per_joint(f"arm.drive.{key}", drive[key])))
    limits = drive.get("limits")
    if limits is not None:
        out["joint_limits"] = True
        out.update(_vec("limit_lower", [float(lo) for lo, _ in limits]))
        out.update(_vec("limit_upper", [float(hi) for _, hi in limits]))
    return out


def _arm_controller(
    d: Mapping[str, Any], ctrl_vars: Mapping[str, _Var]
) -> dict[str, float | int | bool | str]:
    """The controller FMU's arm controller (SPEC §11): its type and gains
    (``arm.controller``, as ``arm_controller`` and ``arm_<gain>``), and the nominal arm
    it evaluates its model terms on: the plant's arm, joints and payload."""
    arm, payload = d["arm"], d["payload"]
    c = arm.get("controller", {"type": "joint-pd"})
    out = _arm_model(d)
    out["arm_controller"] = str(c["type"]).replace("-", "_")
    out.update(_arm_geometry(arm))
    out["payload_mass"] = float(payload["mass"])
    out["t_grasp"] = float(payload["t_grasp"])
    for key, value in c.items():
        if key == "type":
            continue
        name = f"arm_{key}"
        if name not in ctrl_vars:
            raise _unsupported(f"arm.controller.{key}", value, "no such controller FMU parameter")
        out[name] = value if isinstance(value, bool) else float(value)
    return out


def _controller(
    d: Mapping[str, Any], ctrl_vars: Mapping[str, _Var]
) -> dict[str, float | int | bool | str]:
    c, p, rates = d["controller"], d["plant"], d["rates"]
    links = sum(float(m) for m in d["arm"]["link_masses"])
    # The native loop's nominal model: the plant's total mass, body inertia, gravity.
    mass = float(p["body_mass"]) + links + float(d["payload"]["mass"])
    out: dict[str, float | int | bool | str] = {
        "controller": str(c["type"]),
        "mass": mass,
        "gravity": float(p["gravity"]),
        "outer_period": float(rates["outer_dt"]),
        "inner_period": float(rates["inner_dt"]),
    }
    out.update(_vec("J", p["body_inertia"]))
    for key, value in c.items():
        if key == "type":
            continue
        if isinstance(value, list):
            names = [f"{key}[{i}]" for i in range(1, len(value) + 1)]
            if not all(n in ctrl_vars for n in names):
                raise _unsupported(f"controller.{key}", value, "no such controller FMU parameter")
            out.update(dict(zip(names, (float(v) for v in value), strict=True)))
        elif key in ctrl_vars and ctrl_vars[key].items:
            item = str(value).replace("-", "_")  # kebab-case scenario, snake_case item
            if item not in ctrl_vars[key].items:
                raise _unsupported(
                    f"controller.{key}", value, f"expected one of {', '.join(ctrl_vars[key].items)}"
                )
            out[key] = item
        elif key in ctrl_vars:
            out[key] = value if isinstance(value, bool) else float(value)
        else:
            raise _unsupported(f"controller.{key}", value, "no such controller FMU parameter")
    if _actuated(d):
        out.update(_arm_controller(d, ctrl_vars))
    return out


def _reference(d: Mapping[str, Any]) -> dict[str, float | int | bool | str]:
    tr = d["trajectory"]
    kind = tr["type"]
    out: dict[str, float | int | bool | str] = {}
    names = {
        "paper": "paper",
        "hover": "hover",
        "circle": "circle",
        "helix": "helix",
        "figure-eight": "figure_eight",
        "waypoints": "waypoints",
    }
    if kind not in names:
        raise _unsupported("trajectory.type", kind, f"the reference FMU has {', '.join(names)}")
    out["trajectory"] = names[kind]
    if kind == "hover":
        out.update(_vec("center", tr.get("position", [0.0, 0.0, 0.0])))
    if kind in ("circle", "helix", "figure-eight"):
        out.update(_vec("center", tr["center"]))
        out["omega"] = float(tr["omega"])
    if kind in ("circle", "helix"):
        out["radius"] = float(tr["radius"])
    if kind == "helix":
        out["climb_rate"] = float(tr["climb_rate"])
    if kind == "figure-eight":
        out["a"] = float(tr["a"])
    if kind == "waypoints":
        pts, times = tr["points"], tr["times"]
        if len(pts) > 8:
            raise _unsupported("trajectory.points", len(pts), "the reference FMU has 8 waypoints")
        out["waypoint_count"] = len(pts)
        for i, (pt, t) in enumerate(zip(pts, times, strict=True), start=1):
            out[f"waypoint_x[{i}]"], out[f"waypoint_y[{i}]"] = float(pt[0]), float(pt[1])
            out[f"waypoint_z[{i}]"], out[f"waypoint_t[{i}]"] = float(pt[2]), float(t)
    if kind != "paper":
        out["yaw"] = float(tr.get("yaw", 0.0))
    return out


@dataclass
class _Var:
    name: str
    vr: int
    kind: str  # Real, Integer, Enumeration, Boolean
    causality: str
    items: dict[str, int] = field(default_factory=dict)
    #: The variable's unit ("" for none) and that unit's ``BaseUnit`` attributes as the
    #: model description declares them (``{"kg": "1", "m": "2", "s": "-2"}``).
    unit: str = ""
    base_unit: dict[str, str] = field(default_factory=dict)


def _variables(fmi_version: int, model: str, library: Path) -> dict[str, _Var]:
    root = ET.fromstring(model_description(fmi_version, model, library=library))
    types: dict[str, dict[str, int]] = {}
    type_units: dict[str, str] = {}
    for t in root.iter():
        if t.tag in ("EnumerationType", "SimpleType"):
            types[t.attrib["name"]] = {
                i.attrib["name"]: int(i.attrib["value"]) for i in t.iter("Item")
            }
        if "name" in t.attrib and "unit" in t.attrib:  # an FMI 3 type with a unit
            type_units[t.attrib["name"]] = t.attrib["unit"]
        for el in t:  # an FMI 2 SimpleType's <Real unit="...">
            if t.tag == "SimpleType" and "unit" in el.attrib:
                type_units[t.attrib["name"]] = el.attrib["unit"]
    units: dict[str, dict[str, str]] = {}
    for u in root.iter("Unit"):
        base = u.find("BaseUnit")
        units[u.attrib["name"]] = {} if base is None else dict(base.attrib)
    out: dict[str, _Var] = {}
    mv = root.find("ModelVariables")
    for v in [] if mv is None else list(mv):
        el = v if fmi_version == 3 else v[0]
        kind = {"Float64": "Real", "Int64": "Integer", "Int32": "Integer"}.get(el.tag, el.tag)
        declared = el.attrib.get("declaredType", "")
        items = types.get(declared, {})
        unit = el.attrib.get("unit", type_units.get(declared, ""))
        out[v.attrib["name"]] = _Var(
            v.attrib["name"],
            int(v.attrib["valueReference"]),
            kind,
            v.attrib["causality"],
            items,
            unit,
            units.get(unit, {}) if unit else {},
        )
    return out


def system_parameters(
    scenario: str | os.PathLike[str] | uamkit.Scenario,
    controller: str | None = None,
) -> dict[str, dict[str, float | int | bool | str]]:
    """The FMU parameters that reproduce ``scenario`` (with ``controller`` if given), per
    component: ``{"plant": {...}, "controller": {...}, "reference": {...}}``; choices
    by item name. Raises ValueError naming the scenario field the FMUs cannot represent.
    """
    sc = uamkit.load_scenario(scenario)
    if controller is not None:
        sc = sc.with_controller(controller)
    d = sc.to_dict()
    if d.get("sensors"):
        raise _unsupported("sensors", d["sensors"], "the FMUs see the true state")
    lib = fmu_library()
    ctrl_vars = _variables(2, "controller", lib)
    return {
        "reference": _reference(d),
        "controller": _controller(d, ctrl_vars),
        "plant": _plant(d),
    }


def _fmt(x: float) -> str:
    return repr(float(x))


def _units_xml(prefix: str, used: Mapping[str, Mapping[str, str]], indent: str) -> list[str]:
    """``<{prefix}:Units>`` defining each unit in ``used`` (name → BaseUnit attributes)."""
    if not used:
        return []
    rows = [f"{indent}<{prefix}:Units>"]
    for name, base in used.items():
        attrs = "".join(f" {k}={quoteattr(v)}" for k, v in base.items())
        rows.append(f"{indent}  <ssc:Unit name={quoteattr(name)}><ssc:BaseUnit{attrs}/></ssc:Unit>")
    rows.append(f"{indent}</{prefix}:Units>")
    return rows


def _ssv(
    name: str,
    component: str,
    values: Mapping[str, float | int | bool | str],
    variables: Mapping[str, _Var],
    *,
    enumerations: str = "integer",
) -> str:
    """The parameter set ``name`` of one component: ``values`` by the names the FMU
    declares, each as its FMU kind, reals with their unit (defined under ``ssv:Units``);
    enumerations as ``ssv:Integer`` item values with the item name in a comment
    (``enumerations="integer"``) or as ``ssv:Enumeration`` item names
    (``"enumeration"``)."""
    if enumerations not in ENUMERATIONS:
        raise ValueError(
            f"enumerations = {enumerations!r}: expected one of {', '.join(ENUMERATIONS)}"
        )
    rows = []
    used: dict[str, dict[str, str]] = {}
    for var, value in values.items():
        v = variables.get(var)
        if v is None or v.causality != "parameter":
            raise ValueError(f"{component}.{var} is not a parameter of the {component} FMU")
        if v.items:
            if str(value) not in v.items:
                raise ValueError(
                    f"{component}.{var} = {value!r}: expected one of {', '.join(v.items)}"
                )
            if enumerations == "enumeration":
                el = f"<ssv:Enumeration value={quoteattr(str(value))}/>"
            else:
                el = f'<ssv:Integer value="{v.items[str(value)]}"/><!-- {value} -->'
        elif v.kind == "Boolean":
            el = f'<ssv:Boolean value="{"true" if value else "false"}"/>'
        elif v.kind == "Integer":
            el = f'<ssv:Integer value="{int(value)}"/>'
        else:
            unit = ""
            if v.unit:
                unit = f" unit={quoteattr(v.unit)}"
                used[v.unit] = v.base_unit
            el = f'<ssv:Real value="{_fmt(float(value))}"{unit}/>'
        rows.append(f"    <ssv:Parameter name={quoteattr(var)}>{el}</ssv:Parameter>")
    return "\n".join(
        [
            '<?xml version="1.0" encoding="UTF-8"?>',
            f'<ssv:ParameterSet xmlns:ssv="{_NS["ssv"]}" xmlns:ssc="{_NS["ssc"]}" '
            f'version="1.0" name={quoteattr(name)}>',
            "  <ssv:Parameters>",
            *rows,
            "  </ssv:Parameters>",
            *_units_xml("ssv", used, "  "),
            "</ssv:ParameterSet>",
            "",
        ]
    )


def _ssd(
    name: str,
    description: str,
    variables: Mapping[str, Mapping[str, _Var]],
    start: float,
    stop: float,
    step: float,
    macro: float,
    log: float,
    actuated: bool = False,
) -> str:
    wired: dict[str, set[str]] = {c: set() for c in COMPONENTS}
    for a, ca, b, cb in connections(actuated):
        wired[a].add(ca)
        wired[b].add(cb)
    used: dict[str, dict[str, str]] = {}
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<ssd:SystemStructureDescription xmlns:ssd="{_NS["ssd"]}" xmlns:ssc="{_NS["ssc"]}" '
        f'xmlns:osp="{_NS["osp"]}" version="1.0" name={quoteattr(name)} '
        'generationTool="uamkit">',
        f'  <ssd:System name="{escape(name)}" description={quoteattr(description)}>',
        "    <ssd:Elements>",
    ]
    for comp, model in COMPONENTS.items():
        parts.append(
            f'      <ssd:Component name="{comp}" type="application/x-fmu-sharedlibrary" '
            f'source="resources/{model_identifier(model)}.fmu">'
        )
        parts.append("        <ssd:Connectors>")
        for v in variables[comp].values():
            if v.name in wired[comp]:
                unit = ""
                if v.unit:
                    unit = f" unit={quoteattr(v.unit)}"
                    used[v.unit] = v.base_unit
                parts.append(
                    f'          <ssd:Connector name="{escape(v.name)}" kind="{v.causality}">'
                    f"<ssc:Real{unit}/></ssd:Connector>"
                )
        parts.append("        </ssd:Connectors>")
        parts.append("        <ssd:ParameterBindings>")
        parts.append(f'          <ssd:ParameterBinding source="{ssv_path(comp)}"/>')
        parts.append("        </ssd:ParameterBindings>")
        parts.append("      </ssd:Component>")
    parts.append("    </ssd:Elements>")
    parts.append("    <ssd:Connections>")
    for a, ca, b, cb in connections(actuated):
        parts.append(
            f'      <ssd:Connection startElement="{a}" startConnector="{escape(ca)}" '
            f'endElement="{b}" endConnector="{escape(cb)}"/>'
        )
    parts.append("    </ssd:Connections>")
    parts.append("  </ssd:System>")
    parts += _units_xml("ssd", used, "  ")
    parts.append(f'  <ssd:DefaultExperiment startTime="{_fmt(start)}" stopTime="{_fmt(stop)}">')
    parts.append("    <ssd:Annotations>")
    # libcosim reads the osp prefix literally (no namespace resolution) and takes every
    # child of osp:Algorithm, attributes included, for an algorithm: the namespace is
    # declared on the root element.
    parts.append(f'      <ssc:Annotation type="{OSP_ANNOTATION}">')
    parts.append(
        f'        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{_fmt(step)}"/>'
        "</osp:Algorithm>"
    )
    parts.append("      </ssc:Annotation>")
    parts.append(f'      <ssc:Annotation type="{ANNOTATION}">')
    parts.append(
        f'        <uamkit:CoSimulation xmlns:uamkit="{_NS_ANNOTATION}" '
        f'macroStepSize="{_fmt(macro)}" logInterval="{_fmt(log)}" '
        'master="Gauss-Seidel: outputs without feedthrough, feedthrough components in '
        'order, remaining inputs, then doStep"/>'
    )
    parts.append("      </ssc:Annotation>")
    parts.append("    </ssd:Annotations>")
    parts.append("  </ssd:DefaultExperiment>")
    parts.append("</ssd:SystemStructureDescription>")
    return "\n".join(parts) + "\n"


def write_system(
    scenario: str | os.PathLike[str] | uamkit.Scenario,
    out_dir: str | os.PathLike[str] = ".",
    *,
    controller: str | None = None,
    fmi_version: int = 2,
    library: str | os.PathLike[str] | None = None,
    enumerations: str = "integer",
) -> Path:
    """Writes ``<scenario name>.ssp`` (``-<controller>`` appended when ``controller`` is
    given) into ``out_dir`` and returns its path: the SSD, the reference, controller and
    plant FMUs (FMI ``fmi_version``) under ``resources/`` and one parameter set per
    component, ``resources/<component>.ssv``, named after the system and bound at that
    component. Enumeration parameters are ``ssv:Integer`` item values (the item name in
    an XML comment) or, with ``enumerations="enumeration"``, ``ssv:Enumeration`` item
    names. Raises ValueError for a scenario the FMUs cannot represent (ideal attitude,
    sensors, sampled profiles, ...), naming the field."""
    if enumerations not in ENUMERATIONS:
        raise ValueError(
            f"enumerations = {enumerations!r}: expected one of {', '.join(ENUMERATIONS)}"
        )
    sc = uamkit.load_scenario(scenario)
    if controller is not None:
        sc = sc.with_controller(controller)
    lib = Path(library) if library is not None else fmu_library()
    d = sc.to_dict()
    params = system_parameters(sc)
    variables = {c: _variables(fmi_version, m, lib) for c, m in COMPONENTS.items()}
    rates = d["rates"]
    step, macro, log = float(rates["inner_dt"]), float(rates["outer_dt"]), float(rates["log_dt"])
    name = sc.name + (f"-{controller}" if controller is not None else "")
    ssd = _ssd(
        name, sc.description, variables, 0.0, float(sc.duration), step, macro, log, _actuated(d)
    )
    ssvs = {
        c: _ssv(name, c, params[c], variables[c], enumerations=enumerations) for c in COMPONENTS
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    target = out / f"{name}.ssp"
    tmp = target.with_suffix(".ssp.part")
    with tempfile.TemporaryDirectory() as work:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("SystemStructure.ssd", ssd)
            for comp, text in ssvs.items():
                zf.writestr(ssv_path(comp), text)
            for model in COMPONENTS.values():
                fmu = build_fmu(fmi_version, model, work, library=lib)
                zf.write(fmu, f"resources/{model_identifier(model)}.fmu")
    tmp.replace(target)
    return target


@dataclass
class SystemResult:
    """Values of a co-simulated system at the log times: ``t`` (s) and one column per
    connector (``"plant.X[1]"``, ``"controller.att_ref[2]"``, ...)."""

    t: FloatArray
    columns: dict[str, FloatArray]

    def __getitem__(self, name: str) -> FloatArray:
        return self.columns[name]

    def rmse(self) -> dict[str, FloatArray]:
        """RMSE per axis as the native ``Result.rmse`` computes it: ``position`` of
        ``plant.X - reference.X_d`` (m), ``attitude`` of ``plant.euler -
        controller.att_ref`` (rad), over every log row."""

        def rmse3(a: str, b: str) -> FloatArray:
            e = np.stack([self[f"{a}[{i}]"] - self[f"{b}[{i}]"] for i in (1, 2, 3)], axis=1)
            out: FloatArray = np.sqrt(np.mean(e * e, axis=0))
            return out

        return {
            "position": rmse3("plant.X", "reference.X_d"),
            "attitude": rmse3("plant.euler", "controller.att_ref"),
        }


class _Component:
    """One FMU of the system behind fmpy's low-level slave classes."""

    def __init__(self, name: str, unzipdir: str) -> None:
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = read_model_description(unzipdir)
        self.name = name
        self.fmi3 = md.fmiVersion.startswith("3")
        self.vars = {v.name: v for v in md.modelVariables}
        cls: Any = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu: Any = cls(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.feedthrough = any(u.dependencies for u in md.outputs)
        self.live = False  # instantiated and not yet freed

    def vr(self, names: Sequence[str]) -> list[int]:
        return [self.vars[n].valueReference for n in names]

    def set_parameter(self, name: str, kind: str, text: str) -> None:
        v = self.vars.get(name)
        if v is None:
            raise ValueError(f"the SSV parameter {self.name}.{name} is not a variable of the FMU")
        ref = [v.valueReference]
        if kind == "Real":
            self.set_real(ref, [float(text)])
        elif kind == "Boolean":
            self.fmu.setBoolean(ref, [text.strip().lower() in ("true", "1")])
        else:
            items = (
                {i.name: int(i.value) for i in v.declaredType.items}
                if v.type == "Enumeration"
                else {}
            )
            if kind == "Enumeration":
                if text not in items:
                    raise ValueError(
                        f"{self.name}.{name} = {text!r}: expected one of {', '.join(items)}"
                    )
                value = items[text]
            else:
                value = int(text)
                if items and value not in items.values():
                    choices = ", ".join(f"{i} ({n})" for n, i in items.items())
                    raise ValueError(f"{self.name}.{name} = {value}: expected one of {choices}")
            if self.fmi3:
                self.fmu.setInt64(ref, [value])
            else:
                self.fmu.setInteger(ref, [value])

    def set_real(self, refs: list[int], values: list[float]) -> None:
        if self.fmi3:
            self.fmu.setFloat64(refs, values)
        else:
            self.fmu.setReal(refs, values)

    def get_real(self, refs: list[int]) -> list[float]:
        return list(self.fmu.getFloat64(refs) if self.fmi3 else self.fmu.getReal(refs))


def _bindings(ssp: str, ssd: Any) -> dict[str, list[tuple[str, str, str]]]:
    """The parameters bound at each component, ``(name, kind, value text)``, read as
    libcosim reads them: one ``ssd:ParameterBinding`` per component (an SSV file or
    inline ``ssd:ParameterValues``), names as the FMU declares them. A binding on the
    system, a second binding on a component, a ``prefix`` or a binding with both a
    file and inline values are refused: masters apply them differently (libcosim
    ignores the system's bindings and applies only a component's first set)."""
    system = ssd.system
    if system.parameterBindings:
        raise ValueError(
            f"{ssp}: the system {system.name} binds parameters at the system level "
            "(ssd:System/ssd:ParameterBindings), which libcosim ignores; bind one "
            "parameter set at each component (ssd:Component/ssd:ParameterBindings)"
        )
    out: dict[str, list[tuple[str, str, str]]] = {}
    for el in system.elements:
        out[el.name] = []
        if not el.parameterBindings:
            continue
        where = f"{ssp}: component {el.name}"
        if len(el.parameterBindings) > 1:
            raise ValueError(
                f"{where} has {len(el.parameterBindings)} parameter bindings; "
                "expected one (libcosim applies only the first)"
            )
        (b,) = el.parameterBindings
        if b.prefix:
            raise ValueError(
                f"{where}: ParameterBinding prefix = {b.prefix!r}: expected none "
                "(libcosim ignores it; name the variables as the FMU declares them)"
            )
        if len(b.parameterValues) != 1:
            raise ValueError(
                f"{where}: the ParameterBinding has {len(b.parameterValues)} parameter "
                "sets; expected one, a source file or inline ssd:ParameterValues"
            )
        out[el.name] = [(p.name, p.type, p.value) for p in b.parameterValues[0].parameters]
    return out


def simulate_system(
    ssp: str | os.PathLike[str],
    *,
    stop_time: float | None = None,
    algorithm: str = "gauss-seidel",
) -> SystemResult:
    """Co-simulates a uamkit ``.ssp`` (from :func:`write_system`) from its
    ``DefaultExperiment`` start time to ``stop_time`` (default: its stop time) at the
    ``osp:FixedStepAlgorithm`` step, with the parameter set bound at each component
    and the master ``algorithm`` described in the module docs (``"gauss-seidel"``, the
    native loop's order, or ``"jacobi"``, libcosim's fixed-step order); returns the
    connectors and the plant's ``euler`` at the log times."""
    from fmpy import extract
    from fmpy.ssp.ssd import read_ssd

    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm = {algorithm!r}: expected one of {', '.join(ALGORITHMS)}")
    ssp = str(ssp)
    ssd = read_ssd(ssp, validate=True)
    params = _bindings(ssp, ssd)
    with zipfile.ZipFile(ssp) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    exp = root.find("ssd:DefaultExperiment", _NS)
    if exp is None:
        raise ValueError(f"{ssp}: SystemStructure.ssd has no DefaultExperiment")
    ann = "ssd:Annotations/ssc:Annotation[@type='{}']/{}"
    fixed = exp.find(ann.format(OSP_ANNOTATION, "osp:Algorithm/osp:FixedStepAlgorithm"), _NS)
    if fixed is None:
        raise ValueError(
            f"{ssp}: the DefaultExperiment has no {OSP_ANNOTATION} annotation with an "
            "osp:FixedStepAlgorithm"
        )
    cosim = exp.find(ann.format(ANNOTATION, f"{{{_NS_ANNOTATION}}}CoSimulation"), _NS)
    if cosim is None:
        raise ValueError(f"{ssp}: the DefaultExperiment has no {ANNOTATION} annotation")
    start = float(exp.attrib.get("startTime", "0"))
    stop = float(stop_time if stop_time is not None else exp.attrib["stopTime"])
    h = float(fixed.attrib["baseStepSize"])
    macro = float(cosim.attrib["macroStepSize"])
    log = float(cosim.attrib["logInterval"])
    per_macro = round(macro / h)
    per_log = round(log / h)
    if not (math.isclose(per_macro * h, macro) and math.isclose(per_log * h, log)):
        raise ValueError(f"{ssp}: macroStepSize and logInterval must be multiples of baseStepSize")
    unzip = extract(ssp)
    dirs = [unzip]
    comps: dict[str, _Component] = {}
    try:
        for el in ssd.system.elements:
            dirs.append(extract(os.path.join(unzip, el.source)))
            comps[el.name] = _Component(el.name, dirs[-1])
        for c in comps.values():
            f = c.fmu
            f.instantiate()
            c.live = True
            if c.fmi3:
                f.enterInitializationMode(startTime=start, stopTime=stop)
            else:
                f.setupExperiment(startTime=start, stopTime=stop)
                f.enterInitializationMode()
            for name, kind, value in params[c.name]:
                c.set_parameter(name, kind, value)
            f.exitInitializationMode()
        wires = [
            (x.startElement, x.startConnector, x.endElement, x.endConnector)
            for x in ssd.system.connections
        ]
        return _run(comps, wires, start, stop, h, per_macro, per_log, jacobi=algorithm == "jacobi")
    finally:
        for c in comps.values():
            if c.live:
                c.fmu.freeInstance()
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)


def _run(
    comps: Mapping[str, _Component],
    wires: Sequence[tuple[str, str, str, str]],
    start: float,
    stop: float,
    h: float,
    per_macro: int,
    per_log: int,
    *,
    jacobi: bool = False,
) -> SystemResult:
    # Outputs read from each component (connected ones, plus the plant's euler for the
    # attitude RMSE), and inputs set on each, with where each input comes from.
    outs: dict[str, list[str]] = {n: [] for n in comps}
    ins: dict[str, list[tuple[str, str]]] = {n: [] for n in comps}
    in_names: dict[str, list[str]] = {n: [] for n in comps}
    for a, ca, b, cb in wires:
        if ca not in outs[a]:
            outs[a].append(ca)
        ins[b].append((a, ca))
        in_names[b].append(cb)
    if "plant" in comps:
        outs["plant"] += [n for n in ("euler[1]", "euler[2]", "euler[3]") if n not in outs["plant"]]
    if "controller" in comps:
        outs["controller"] += [f"att_ref[{i}]" for i in (1, 2, 3)]
    out_vr = {n: comps[n].vr(outs[n]) for n in comps}
    in_vr = {n: comps[n].vr(in_names[n]) for n in comps}
    # Feedthrough components in dependency order (a simple topological sort).
    order: list[str] = []
    pending = [n for n in comps if comps[n].feedthrough]
    while pending:
        ready = [
            n
            for n in pending
            if all(a not in pending or a == n for a, _ in ins[n] if comps[a].feedthrough)
        ]
        if not ready:
            raise ValueError(f"an algebraic loop between {', '.join(pending)}")
        order += ready
        pending = [n for n in pending if n not in ready]
    plain = [n for n in comps if not comps[n].feedthrough]
    value: dict[tuple[str, str], float] = {}

    def read(n: str) -> None:
        for name, x in zip(outs[n], comps[n].get_real(out_vr[n]), strict=True):
            value[(n, name)] = x

    def write(n: str) -> None:
        if ins[n]:
            comps[n].set_real(in_vr[n], [value[src] for src in ins[n]])

    n_steps = round((stop - start) / h)
    rows: list[list[float]] = []
    keys = [(n, name) for n in comps for name in outs[n]]
    times: list[float] = []
    for n in range(n_steps + 1):
        k, j = divmod(n, per_macro)
        t = start + k * (per_macro * h) + j * h
        if n == 0 or not jacobi:
            # Gauss-Seidel: this communication point's outputs reach every input (at
            # the start time also for Jacobi: libcosim iterates the initial exchange).
            for name in plain:
                read(name)
            for name in order:
                write(name)
                read(name)
            for name in plain:
                write(name)
        if n % per_log == 0:
            times.append(t)
            rows.append([value[key] for key in keys])
        if n == n_steps:
            break
        k2, j2 = divmod(n + 1, per_macro)
        t_next = start + k2 * (per_macro * h) + j2 * h
        for c in comps.values():
            c.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=t_next - t)
        if jacobi:
            # Jacobi: every output as it stands after the step, then every input; a
            # feedthrough component's outputs were computed from the previous inputs.
            for name in comps:
                read(name)
            for name in comps:
                write(name)
    for c in comps.values():
        c.fmu.terminate()
    data = np.asarray(rows, dtype=np.float64)
    columns = {f"{a}.{b}": data[:, i] for i, (a, b) in enumerate(keys)}
    return SystemResult(t=np.asarray(times, dtype=np.float64), columns=columns)
