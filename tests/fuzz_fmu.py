#!/usr/bin/env python3
"""Robustness fuzzer for the uamkit FMU library (FMI 2 and FMI 3 entry points, every
model it serves: plant, controller, trivial, reference).

Random call sequences with random arguments (NaN, inf, zero/negative/huge steps,
steps past the stop time, wrong value references and types, wrong GUIDs/tokens, NULL
pointers where the standard allows a check, foreign FMU-state handles, corrupted
serialized states) are sent straight to the shared library through ctypes. An oracle
tracks the FMI state machine from the returned statuses and checks that

- every status is one the FMU documents (OK, Discard from doStep, Error),
- a call not allowed in the current state returns Error and logs "illegal call sequence",
- unsupported functions return Error and log why,
- every Error is explained through the host's logger,
- a successful doStep advances ``time`` by the step,
- Model Exchange (the plant, FMI 2 and 3): the Event / Continuous-Time Mode machine
  (``EnterEventMode`` only from Continuous-Time Mode, ``NewDiscreteStates`` /
  ``UpdateDiscreteStates`` only in Event Mode, states set only in Continuous-Time Mode,
  no ``doStep``), wrong array lengths and NULL arrays refused with a message, a
  refused ``SetContinuousStates`` changes nothing, reported next event times in the
  future.

A crash kills the process (the CI test runs this in a subprocess). By hand::

    python tests/fuzz_fmu.py --iterations 1000000 --seed 7

Exit status 0 and a summary line when every sequence passed; 1 with the failing
sequence (seed and calls) otherwise.
"""

from __future__ import annotations

import argparse
import ctypes as C
import math
import random
import re
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
MODELS = ("plant", "controller", "trivial", "reference")
INST, N, S, F, T = "Instantiated", "Initialization", "Step", "StepFailed", "Terminated"
E, CT = "Event", "Continuous"
ANY = {INST, N, S, F, T, E, CT}
# The plant's continuous states (13 + 2n, n = 3 joints) and event indicators (rotor
# saturation, joint limits); checked against its model description at start-up.
NX, NZ = 19, 14

NASTY = [0.0, -0.0, 1.0, -1.0, 2.0, 1e-300, -1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf]
STEPS = [0.001, 0.001, 0.01, 0.0037, 0.0105, 0.25, 0.0, -0.001, math.nan, math.inf, 1e12, 1e-12]


class Oracle(Exception):
    pass


LOGGER2 = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)
LOGGER3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks2(C.Structure):
    _fields_ = [
        ("logger", LOGGER2),
        ("allocateMemory", C.c_void_p),
        ("freeMemory", C.c_void_p),
        ("stepFinished", C.c_void_p),
        ("componentEnvironment", C.c_void_p),
    ]


class EventInfo2(C.Structure):
    _fields_ = [
        ("newDiscreteStatesNeeded", C.c_int),
        ("terminateSimulation", C.c_int),
        ("nominalsOfContinuousStatesChanged", C.c_int),
        ("valuesOfContinuousStatesChanged", C.c_int),
        ("nextEventTimeDefined", C.c_int),
        ("nextEventTime", C.c_double),
    ]


def describe(lib: C.CDLL, fmi: int, model: str) -> str:
    f = lib.uamkit_fmu_describe
    f.argtypes = [C.c_int, C.c_int, C.c_char_p, C.c_char_p, C.c_size_t]
    f.restype = C.c_size_t
    n = f(0, fmi, model.encode(), None, 0)
    buf = C.create_string_buffer(n)
    f(0, fmi, model.encode(), buf, n)
    return buf.value.decode()


class Model:
    """Variables and token of one model, read from the library's own XML."""

    def __init__(self, lib: C.CDLL, model: str) -> None:
        self.name = model
        xml = describe(lib, 3, model)
        root = ET.fromstring(xml)
        self.token = root.attrib["instantiationToken"].encode()
        self.vars: list[tuple[int, str, str, str]] = []  # vr, type, causality, name
        for el in root.find("ModelVariables"):  # type: ignore[union-attr]
            self.vars.append(
                (
                    int(el.attrib["valueReference"]),
                    el.tag,
                    el.attrib["causality"],
                    el.attrib["name"],
                )
            )
        self.n = len(self.vars)
        structure = root.find("ModelStructure")
        self.nx = 0 if structure is None else len(structure.findall("ContinuousStateDerivative"))
        self.nz = 0 if structure is None else len(structure.findall("EventIndicator"))

    def of(self, tag: str) -> list[tuple[int, str, str, str]]:
        return [v for v in self.vars if v[1] == tag]


class Log:
    def __init__(self) -> None:
        self.messages: list[tuple[int, str]] = []

    def mark(self) -> int:
        return len(self.messages)

    def since(self, m: int) -> list[str]:
        return [t for _, t in self.messages[m:]]


def vr_array(rng: random.Random, model: Model, tag: str, causalities: set[str] | None = None):
    pool = [v[0] for v in model.of(tag) if causalities is None or v[2] in causalities]
    n = rng.choice([0, 1, 1, 2, 3, 5])
    vrs = []
    for _ in range(n):
        r = rng.random()
        if r < 0.8 and pool:
            vrs.append(rng.choice(pool))
        elif r < 0.9:
            vrs.append(rng.randrange(model.n))  # maybe a wrong type
        else:
            vrs.append(rng.choice([model.n, 9999, 2**32 - 1]))
    return vrs


class Fuzzer:
    def __init__(self, lib_path: str, seed: int) -> None:
        self.lib = C.CDLL(lib_path)
        self.rng = random.Random(seed)
        self.models = {m: Model(self.lib, m) for m in MODELS}
        plant = self.models["plant"]
        if (plant.nx, plant.nz) != (NX, NZ):
            raise Oracle(f"the plant declares {plant.nx} states, {plant.nz} indicators")
        self.log = Log()
        self.logger2 = LOGGER2(self._log2)
        self.logger3 = LOGGER3(self._log3)
        self.calls = 0
        self.stats: dict[str, int] = {}
        self.trace: list[str] = []
        self._declare()

    def _log2(self, env, name, status, category, message) -> None:  # noqa: ANN001
        self.log.messages.append((status, message.decode(errors="replace")))

    def _log3(self, env, status, category, message) -> None:  # noqa: ANN001
        self.log.messages.append((status, message.decode(errors="replace")))

    def _declare(self) -> None:
        L = self.lib
        vp, i, d, sz, cp = C.c_void_p, C.c_int, C.c_double, C.c_size_t, C.c_char_p
        b = C.c_bool
        sig = {
            "fmi2Instantiate": ([cp, i, cp, cp, C.POINTER(Callbacks2), i, i], vp),
            "fmi2SetupExperiment": ([vp, i, d, d, i, d], i),
            "fmi2DoStep": ([vp, d, d, i], i),
            "fmi2SetDebugLogging": ([vp, i, sz, C.POINTER(cp)], i),
            "fmi2GetStatus": ([vp, i, C.POINTER(i)], i),
            "fmi2GetRealStatus": ([vp, i, C.POINTER(d)], i),
            "fmi2GetBooleanStatus": ([vp, i, C.POINTER(i)], i),
            "fmi2GetIntegerStatus": ([vp, i, C.POINTER(i)], i),
            "fmi2GetStringStatus": ([vp, i, C.POINTER(cp)], i),
            "fmi3InstantiateCoSimulation": (
                [cp, cp, cp, b, b, b, b, C.POINTER(C.c_uint32), sz, vp, LOGGER3, vp],
                vp,
            ),
            "fmi3EnterInitializationMode": ([vp, b, d, d, b, d], i),
            "fmi3DoStep": (
                [vp, d, d, b, C.POINTER(b), C.POINTER(b), C.POINTER(b), C.POINTER(d)],
                i,
            ),
            "fmi3SetDebugLogging": ([vp, b, sz, C.POINTER(cp)], i),
        }
        get_set2 = ([vp, vp, sz, vp], i)
        get_set3 = ([vp, vp, sz, vp, sz], i)
        for t in ("Real", "Integer", "Boolean"):
            sig[f"fmi2Get{t}"] = get_set2
            sig[f"fmi2Set{t}"] = get_set2
        for t in ("Float64", "Int32", "Int64", "Boolean"):
            sig[f"fmi3Get{t}"] = get_set3
            sig[f"fmi3Set{t}"] = get_set3
        for pre, st in (("fmi2", "FMUstate"), ("fmi3", "FMUState")):
            sig[f"{pre}Get{st}"] = ([vp, vp], i)
            sig[f"{pre}Set{st}"] = ([vp, vp], i)
            sig[f"{pre}Free{st}"] = ([vp, vp], i)
            sig[f"{pre}Serialized{st}Size"] = ([vp, vp, vp], i)
            sig[f"{pre}Serialize{st}"] = ([vp, vp, vp, sz], i)
        sig["fmi2DeSerializeFMUstate"] = ([vp, vp, sz, vp], i)
        sig["fmi3DeserializeFMUState"] = ([vp, vp, sz, vp], i)
        for name in (
            "fmi2EnterInitializationMode",
            "fmi2ExitInitializationMode",
            "fmi2Terminate",
            "fmi2Reset",
            "fmi2CancelStep",
            "fmi2EnterEventMode",
            "fmi2EnterContinuousTimeMode",
            "fmi3ExitInitializationMode",
            "fmi3Terminate",
            "fmi3Reset",
            "fmi3EnterStepMode",
            "fmi3EnterEventMode",
            "fmi3EnterContinuousTimeMode",
            "fmi3EnterConfigurationMode",
            "fmi3ExitConfigurationMode",
            "fmi3EvaluateDiscreteStates",
        ):
            sig[name] = ([vp], i)
        sig["fmi2SetTime"] = ([vp, d], i)
        sig["fmi3SetTime"] = ([vp, d], i)
        sig["fmi3InstantiateModelExchange"] = ([cp, cp, cp, b, b, vp, LOGGER3], vp)
        sig["fmi2NewDiscreteStates"] = ([vp, vp], i)
        pb = C.POINTER(C.c_uint8)
        sig["fmi3UpdateDiscreteStates"] = ([vp, pb, pb, pb, pb, pb, C.POINTER(d)], i)
        sig["fmi2CompletedIntegratorStep"] = ([vp, i, C.POINTER(i), C.POINTER(i)], i)
        sig["fmi3CompletedIntegratorStep"] = ([vp, b, pb, pb], i)
        for pre, names in (
            (
                "fmi2",
                (
                    "GetDerivatives",
                    "GetEventIndicators",
                    "GetContinuousStates",
                    "SetContinuousStates",
                    "GetNominalsOfContinuousStates",
                ),
            ),
            (
                "fmi3",
                (
                    "GetContinuousStateDerivatives",
                    "GetEventIndicators",
                    "GetContinuousStates",
                    "SetContinuousStates",
                    "GetNominalsOfContinuousStates",
                ),
            ),
        ):
            for n in names:
                sig[pre + n] = ([vp, vp, sz], i)
        sig["fmi3GetNumberOfContinuousStates"] = ([vp, vp], i)
        sig["fmi3GetNumberOfEventIndicators"] = ([vp, vp], i)
        for name, (args, res) in sig.items():
            f = getattr(L, name)
            f.argtypes = args
            f.restype = res
        for name in ("fmi2FreeInstance", "fmi3FreeInstance"):
            getattr(L, name).argtypes = [vp]
            getattr(L, name).restype = None

    # ---- helpers -------------------------------------------------------------

    def call(self, name: str, *args):  # noqa: ANN201
        self.calls += 1
        shown = tuple(a if isinstance(a, (int, float, bytes)) else type(a).__name__ for a in args)
        self.trace.append(name + repr(shown))
        f = getattr(self.lib, name)
        if f.argtypes is None:
            raise RuntimeError(f"{name}: no ctypes signature declared")
        return f(*args)

    def expect(
        self, name: str, st: int, allowed: set[str], phase: str, ok: set[int], mark: int
    ) -> None:
        key = f"{name}:{st}"
        self.stats[key] = self.stats.get(key, 0) + 1
        if st not in (OK, DISCARD, ERROR):
            raise Oracle(f"{name} returned undocumented status {st}")
        if phase not in allowed:
            if st != ERROR:
                raise Oracle(f"{name} in state {phase} returned {st}, expected Error")
            if not any("illegal call sequence" in m for m in self.log.since(mark)):
                raise Oracle(f"{name} in state {phase}: no 'illegal call sequence' message")
            return
        if st not in ok:
            raise Oracle(f"{name} in state {phase} returned {st}, expected one of {sorted(ok)}")
        if st == ERROR and not self.log.since(mark):
            raise Oracle(f"{name} returned Error without a log message")

    def sensing_on(self, c: int, model: Model, v3: bool) -> bool:
        """Whether the plant's `sensor_profile` is not `off` (1)."""
        vrs = [v[0] for v in model.vars if v[3] == "sensor_profile"]
        if not vrs:
            return False
        vr = (C.c_uint32 * 1)(vrs[0])
        if v3:
            out64 = (C.c_int64 * 1)(0)
            st = self.call("fmi3GetInt64", c, vr, 1, out64, 1)
            return st == OK and out64[0] != 1
        out32 = (C.c_int32 * 1)(0)
        st = self.call("fmi2GetInteger", c, vr, 1, out32)
        return st == OK and out32[0] != 1

    def maybe_actuate(self, c: int, model: Model, v3: bool) -> None:
        """With probability 0.4, makes a fresh plant or controller instance a
        torque-actuated one (SPEC §11): ``arm_actuation = torque`` and, for the plant,
        thrust at O (the actuated plant refuses the thrust line through the CoG) and half
        of the time soft joint limits; the random calls then run its 13 + 2n states,
        joint torques, encoders and joint-limit indicators."""
        rng = self.rng
        if model.name not in ("plant", "controller") or rng.random() >= 0.4:
            return
        ints = {"arm_actuation": 2}
        if model.name == "plant":
            ints["thrust_line"] = 2
        names = {v[3]: v[0] for v in model.vars}
        for name, value in ints.items():
            vr = (C.c_uint32 * 1)(names[name])
            if v3:
                st = self.call("fmi3SetInt64", c, vr, 1, (C.c_int64 * 1)(value), 1)
            else:
                st = self.call("fmi2SetInteger", c, vr, 1, (C.c_int * 1)(value))
            if st != OK:
                raise Oracle(f"setting {name} = {value} on a fresh instance returned {st}")
        if model.name == "plant" and rng.random() < 0.5:
            vr = (C.c_uint32 * 1)(names["joint_limits"])
            fn = "fmi3SetBoolean" if v3 else "fmi2SetBoolean"
            args = (c, vr, 1, (C.c_bool * 1)(True), 1) if v3 else (c, vr, 1, (C.c_int * 1)(1))
            if self.call(fn, *args) != OK:
                raise Oracle(f"{fn}(joint_limits) on a fresh instance failed")
        key = f"actuated {model.name}"
        self.stats[key] = self.stats.get(key, 0) + 1

    def values(self, n: int, kind: str):
        rng = self.rng
        if kind == "real":
            arr = (C.c_double * max(n, 1))(
                *[rng.choice(NASTY + [rng.gauss(0, 3)]) for _ in range(n)]
            )
        elif kind == "int":
            arr = (C.c_int * max(n, 1))(
                *[rng.choice([0, 1, 2, 3, -1, 2**31 - 1]) for _ in range(n)]
            )
        elif kind == "int32":
            arr = (C.c_int32 * max(n, 1))(*[rng.choice([0, 1, 2, 3, -1]) for _ in range(n)])
        elif kind == "int64":
            arr = (C.c_int64 * max(n, 1))(
                *[rng.choice([0, 1, 2, 3, 4, 5, -1, 2**62]) for _ in range(n)]
            )
        else:
            arr = (C.c_bool * max(n, 1))(*[rng.random() < 0.5 for _ in range(n)])
        return arr

    # ---- one sequence ----------------------------------------------------------

    def sequence(self) -> None:
        self.trace = []
        r = self.rng.random()
        if r < 0.2:
            self.sequence_me(self.rng.random() < 0.5)
        elif r < 0.6:
            self.sequence2()
        else:
            self.sequence3()

    def pick_model(self) -> tuple[Model, bytes | None, bool]:
        rng = self.rng
        model = self.models[rng.choice(MODELS)]
        r = rng.random()
        if r < 0.9:
            return model, model.token, True
        if r < 0.95:
            return model, b"{12345678-0000-0000-0000-000000000000}", False
        if r < 0.98:
            return model, b"", False
        return model, None, False

    def common_ops(
        self, c: int, model: Model, phase: str, v3: bool, st_time: list[float], states: list[int]
    ):
        """One random get/set/state operation; returns the new phase."""
        rng = self.rng
        pre = "fmi3" if v3 else "fmi2"
        get_allowed = ({INST} if v3 else set()) | {N, S, F, T}
        set_allowed = {INST, N, S}
        mark = self.log.mark()
        op = rng.randrange(9)
        if op <= 1:  # get reals
            tag = "Float64" if v3 else "Float64"
            vrs = vr_array(rng, model, tag)
            n = len(vrs)
            vr_arr = (C.c_uint32 * max(n, 1))(*vrs) if rng.random() > 0.05 else None
            out = (C.c_double * max(n, 1))()
            f = f"{pre}GetFloat64" if v3 else "fmi2GetReal"
            args = (c, vr_arr, n, out, n) if v3 else (c, vr_arr, n, out)
            st = self.call(f, *args)
            self.expect(f, st, get_allowed, phase, {OK, ERROR}, mark)
            return phase
        if op <= 3:  # set reals
            vrs = vr_array(rng, model, "Float64", {"input", "parameter"})
            n = len(vrs)
            vr_arr = (C.c_uint32 * max(n, 1))(*vrs)
            vals = self.values(n, "real") if rng.random() > 0.05 else None
            f = f"{pre}SetFloat64" if v3 else "fmi2SetReal"
            args = (c, vr_arr, n, vals, n) if v3 else (c, vr_arr, n, vals)
            st = self.call(f, *args)
            self.expect(f, st, set_allowed, phase, {OK, ERROR}, mark)
            return phase
        if op == 4:  # enumerations (FMI 3: Int64; no Int32 variables) / booleans
            tag = rng.choice(
                ["Enumeration", "Boolean", "Int32"] if v3 else ["Enumeration", "Boolean"]
            )
            vrs = vr_array(rng, model, "Enumeration" if tag == "Int32" else tag)
            n = len(vrs)
            vr_arr = (C.c_uint32 * max(n, 1))(*vrs)
            if v3:
                kind = {"Enumeration": "int64", "Int32": "int32", "Boolean": "bool"}[tag]
                fn_type = "Int64" if tag == "Enumeration" else tag
                f = f"fmi3{'Set' if rng.random() < 0.5 else 'Get'}{fn_type}"
                vals = self.values(n, kind)
                st = self.call(f, c, vr_arr, n, vals, n)
                if tag == "Int32" and n > 0 and st != ERROR:
                    raise Oracle(f"{f} on a model without Int32 variables returned {st}")
            else:
                verb = "Set" if rng.random() < 0.5 else "Get"
                f = f"fmi2{verb}{'Integer' if tag == 'Enumeration' else 'Boolean'}"
                vals = self.values(n, "int")
                st = self.call(f, c, vr_arr, n, vals)
            self.expect(f, st, set_allowed if "Set" in f else get_allowed, phase, {OK, ERROR}, mark)
            return phase
        if op == 5:  # FMU state: get / set / free / serialize round trip
            stp = C.c_void_p(None)
            st = self.call(f"{pre}Get{'FMUState' if v3 else 'FMUstate'}", c, C.byref(stp))
            if st == ERROR and self.sensing_on(c, model, v3):
                # The plant refuses FMU states with its sensors on (docs/fmu.md).
                if not any("not supported with sensing on" in m for m in self.log.since(mark)):
                    raise Oracle("GetFMUstate with sensing on: no 'not supported' message")
                self.stats["GetFMUstate:refused(sensing)"] = (
                    self.stats.get("GetFMUstate:refused(sensing)", 0) + 1
                )
                return phase
            self.expect("GetFMUstate", st, ANY, phase, {OK}, mark)
            states.append(stp.value or 0)
            size = C.c_size_t(0)
            sname = "fmi3SerializedFMUStateSize" if v3 else "fmi2SerializedFMUstateSize"
            st = self.call(sname, c, C.c_void_p(stp.value), C.byref(size))
            self.expect(sname, st, ANY, phase, {OK}, mark)
            buf = (C.c_uint8 * size.value)()
            ser = "fmi3SerializeFMUState" if v3 else "fmi2SerializeFMUstate"
            st = self.call(ser, c, C.c_void_p(stp.value), buf, size.value)
            self.expect(ser, st, ANY, phase, {OK}, mark)
            data = bytearray(buf)
            corrupt = rng.random() < 0.4 and len(data) > 0
            if corrupt:
                data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
            back = (C.c_uint8 * len(data)).from_buffer(data)
            new = C.c_void_p(None)
            de = "fmi3DeserializeFMUState" if v3 else "fmi2DeSerializeFMUstate"
            mark = self.log.mark()
            st = self.call(de, c, back, len(data), C.byref(new))
            self.expect(de, st, ANY, phase, {ERROR} if corrupt else {OK}, mark)
            if new.value:
                states.append(new.value)
            # set a random known (or foreign) state
            handle = rng.choice(states + [12345678, 0]) if states else 0
            setn = "fmi3SetFMUState" if v3 else "fmi2SetFMUstate"
            mark = self.log.mark()
            st = self.call(setn, c, C.c_void_p(handle))
            known = handle in states and handle != 0
            self.expect(setn, st, ANY, phase, {OK} if known else {ERROR}, mark)
            return None if (known and st == OK) else phase  # phase restored from the state
        if op == 6:  # free a state (sometimes a foreign one)
            if states and rng.random() < 0.8:
                h = states.pop(rng.randrange(len(states)))
                known = h != 0
            else:
                h, known = 87654321, False
            p = C.c_void_p(h)
            fn = "fmi3FreeFMUState" if v3 else "fmi2FreeFMUstate"
            st = self.call(fn, c, C.byref(p))
            self.expect(fn, st, ANY, phase, {OK} if known or h == 0 else {ERROR}, mark)
            return phase
        if op == 7:  # debug logging with good or bad categories
            cats = rng.choice([[], [b"logEvents"], [b"logAll"], [b"bogus"], [None]])
            arr = (C.c_char_p * max(len(cats), 1))(*cats)
            fn = f"{pre}SetDebugLogging"
            st = self.call(fn, c, rng.random() < 0.5, len(cats), arr)
            bad = cats and cats[0] in (b"bogus", None)
            self.expect(fn, st, ANY, phase, {ERROR} if bad else {OK}, mark)
            return phase
        # unsupported functions always return Error and say why
        name = rng.choice(
            [
                "fmi3EnterEventMode",
                "fmi3EnterConfigurationMode",
                "fmi3EvaluateDiscreteStates",
                "fmi3GetNumberOfContinuousStates",
                "fmi3ExitConfigurationMode",
            ]
            if v3
            else [
                "fmi2EnterEventMode",
                "fmi2EnterContinuousTimeMode",
                "fmi2SetTime",
                "fmi2GetDerivatives",
                "fmi2CancelStep",
            ]
        )
        f = getattr(self.lib, name)
        f.restype = C.c_int
        if name == "fmi2SetTime":
            st = self.call(name, c, 0.0)
        elif name == "fmi2GetDerivatives":
            st = self.call(name, c, None, C.c_size_t(0))
        elif name == "fmi3GetNumberOfContinuousStates":
            st = self.call(name, c, None)
        else:
            st = self.call(name, c)
        if st != ERROR or not self.log.since(mark):
            raise Oracle(f"{name} returned {st} (expected Error with a message)")
        return phase

    def read_phase_time(self, c: int, model: Model, v3: bool) -> float:
        vr = (C.c_uint32 * 1)(0)
        out = (C.c_double * 1)()
        if v3:
            self.lib.fmi3GetFloat64(c, vr, C.c_size_t(1), out, C.c_size_t(1))
        else:
            self.lib.fmi2GetReal(c, vr, C.c_size_t(1), out)
        return out[0]

    def infer_phase(self, c: int, v3: bool) -> str:
        """After setFMUstate the state machine state is the saved one: probe it."""
        # terminate is allowed in Step / StepFailed; doStep only in Step. Probe with
        # calls that do not change anything when refused.
        mark = self.log.mark()
        pre = "fmi3" if v3 else "fmi2"
        f = getattr(self.lib, f"{pre}ExitInitializationMode")
        f.argtypes = [C.c_void_p]
        f.restype = C.c_int
        # ExitInitializationMode is allowed only in Initialization Mode; it may also
        # fail on invalid parameters (then it stays there).
        st = f(c)
        msgs = self.log.since(mark)
        if st == OK:
            return S
        if not any("illegal call sequence" in m for m in msgs):
            return N
        m = re.search(r"the instance is in state ([A-Za-z ]+), the call", " ".join(msgs))
        name = m.group(1) if m else ""
        return {
            "Instantiated": INST,
            "Step Complete": S,
            "Step Mode": S,
            "Step Failed": F,
            "Step Discarded": F,
            "Terminated": T,
        }.get(name, T)

    def sequence2(self) -> None:
        rng, L = self.rng, self.lib
        model, guid, valid = self.pick_model()
        cb = Callbacks2(self.logger2, None, None, None, None)
        name = b"fuzz" if rng.random() > 0.02 else None
        mark = self.log.mark()
        fmu_type = 1 if rng.random() > 0.03 else 0
        c = self.call(
            "fmi2Instantiate",
            name,
            fmu_type,
            guid,
            None,
            C.byref(cb),
            0,
            rng.random() < 0.5,
        )
        if fmu_type == 0 and c and valid and name is not None:
            # Model Exchange (the plant only; its sequences in `sequence_me`)
            if model.name != "plant":
                raise Oracle(f"fmi2Instantiate gave {model.name} a Model Exchange instance")
            L.fmi2FreeInstance(c)
            return
        if not (valid and name is not None) or not c:
            if c and not (valid and name is not None):
                raise Oracle("fmi2Instantiate accepted a wrong GUID or name")
            if not c and valid and name is not None and not self.log.since(mark):
                raise Oracle("fmi2Instantiate failed silently")
            if c:
                L.fmi2FreeInstance(c)
            return
        phase: str | None = INST
        states: list[int] = []
        t_now = [0.0]
        stop = None
        c = C.c_void_p(c)
        self.maybe_actuate(c, model, False)
        for _ in range(rng.randrange(1, 40)):
            if phase is None:
                phase = self.infer_phase(c, False)
            mark = self.log.mark()
            r = rng.random()
            if r < 0.08:
                start = rng.choice([0.0, 0.0, 1.0, -1.0, math.nan])
                stop_def = rng.random() < 0.5
                stop_t = rng.choice([1.0, 10.0, 0.5, math.nan])
                st = self.call("fmi2SetupExperiment", c, 0, 0.0, start, stop_def, stop_t)
                good = math.isfinite(start) and (
                    not stop_def or (math.isfinite(stop_t) and stop_t >= start)
                )
                self.expect(
                    "fmi2SetupExperiment", st, {INST}, phase, {OK} if good else {ERROR}, mark
                )
                if st == OK:
                    t_now[0] = start
                    stop = stop_t if stop_def else None
            elif r < 0.16:
                st = self.call("fmi2EnterInitializationMode", c)
                self.expect("fmi2EnterInitializationMode", st, {INST}, phase, {OK}, mark)
                if st == OK:
                    phase = N
            elif r < 0.26:
                st = self.call("fmi2ExitInitializationMode", c)
                self.expect("fmi2ExitInitializationMode", st, {N}, phase, {OK, ERROR}, mark)
                if st == OK:
                    phase = S
            elif r < 0.5:
                t = (
                    t_now[0]
                    if rng.random() < 0.85
                    else rng.choice([t_now[0] + 1.0, -5.0, math.nan])
                )
                h = rng.choice(STEPS)
                st = self.call("fmi2DoStep", c, t, h, 1)
                self.expect("fmi2DoStep", st, {S}, phase, {OK, DISCARD, ERROR}, mark)
                if st == OK:
                    now = self.read_phase_time(c, model, False)
                    if abs(now - (t + h)) > 1e-9 * max(1.0, abs(t + h)):
                        raise Oracle(f"doStep OK but time {now} != {t + h}")
                    t_now[0] = now
                    if stop is not None and t + h > stop + 1e-6:
                        raise Oracle("doStep past the stop time returned OK")
                elif st == DISCARD:
                    phase = F
                    t_now[0] = self.read_phase_time(c, model, False)
            elif r < 0.55:
                st = self.call("fmi2Terminate", c)
                self.expect("fmi2Terminate", st, {S, F}, phase, {OK}, mark)
                if st == OK:
                    phase = T
            elif r < 0.58:
                st = self.call("fmi2Reset", c)
                self.expect("fmi2Reset", st, ANY, phase, {OK}, mark)
                phase, t_now[0], stop = INST, 0.0, None
            elif r < 0.62:
                kind = rng.choice([0, 1, 2, 3, 7])
                val = C.c_int(0)
                dv = C.c_double(0.0)
                fn, arg, ok_kind = rng.choice(
                    [
                        ("fmi2GetStatus", C.byref(val), 0),
                        ("fmi2GetRealStatus", C.byref(dv), 2),
                        ("fmi2GetBooleanStatus", C.byref(val), 3),
                        ("fmi2GetIntegerStatus", C.byref(val), -1),
                    ]
                )
                if rng.random() < 0.05:
                    arg = None
                st = self.call(fn, c, kind, arg)
                good = kind == ok_kind and arg is not None
                self.expect(fn, st, {S, F, T}, phase, {OK} if good else {ERROR}, mark)
            elif r < 0.64:
                st = self.call("fmi2CancelStep", C.c_void_p(None))  # NULL instance
                if st != ERROR:
                    raise Oracle("a NULL instance did not give Error")
            else:
                phase = self.common_ops(c, model, phase, False, t_now, states)
                if phase is None:
                    t_now[0] = self.read_phase_time(c, model, False)
                    phase = self.infer_phase(c, False)
                    if phase == S:
                        t_now[0] = self.read_phase_time(c, model, False)
                    stop = None
        L.fmi2FreeInstance(c)

    def sequence3(self) -> None:
        rng, L = self.rng, self.lib
        model, token, valid = self.pick_model()
        event_mode = rng.random() < 0.03
        mark = self.log.mark()
        c = self.call(
            "fmi3InstantiateCoSimulation",
            b"fuzz3",
            token,
            None,
            False,
            rng.random() < 0.5,
            event_mode,
            False,
            None,
            0,
            None,
            self.logger3,
            None,
        )
        if not valid or event_mode or not c:
            if c and (not valid or event_mode):
                raise Oracle("fmi3InstantiateCoSimulation accepted a wrong token or event mode")
            if not c and not self.log.since(mark):
                raise Oracle("fmi3InstantiateCoSimulation failed silently")
            if c:
                L.fmi3FreeInstance(c)
            return
        phase: str | None = INST
        states: list[int] = []
        t_now = [0.0]
        stop = None
        c = C.c_void_p(c)
        self.maybe_actuate(c, model, True)
        for _ in range(rng.randrange(1, 40)):
            if phase is None:
                phase = self.infer_phase(c, True)
                if phase == S:
                    t_now[0] = self.read_phase_time(c, model, True)
            mark = self.log.mark()
            r = rng.random()
            if r < 0.12:
                start = rng.choice([0.0, 0.0, 2.0, math.inf])
                stop_def = rng.random() < 0.5
                stop_t = rng.choice([1.0, 10.0, -1.0])
                st = self.call(
                    "fmi3EnterInitializationMode", c, False, 0.0, start, stop_def, stop_t
                )
                good = math.isfinite(start) and (not stop_def or stop_t >= start)
                self.expect(
                    "fmi3EnterInitializationMode",
                    st,
                    {INST},
                    phase,
                    {OK} if good else {ERROR},
                    mark,
                )
                if st == OK:
                    phase, t_now[0] = N, start
                    stop = stop_t if stop_def else None
            elif r < 0.22:
                f = L.fmi3ExitInitializationMode
                f.restype = C.c_int
                st = self.call("fmi3ExitInitializationMode", c)
                self.expect("fmi3ExitInitializationMode", st, {N}, phase, {OK, ERROR}, mark)
                if st == OK:
                    phase = S
            elif r < 0.5:
                t = t_now[0] if rng.random() < 0.85 else rng.choice([t_now[0] - 1.0, math.nan])
                h = rng.choice(STEPS)
                e, term, early, last = C.c_bool(), C.c_bool(), C.c_bool(), C.c_double()
                ptrs = [C.byref(e), C.byref(term), C.byref(early), C.byref(last)]
                null = rng.random() < 0.03
                if null:
                    ptrs[rng.randrange(4)] = None
                st = self.call("fmi3DoStep", c, t, h, False, *ptrs)
                self.expect("fmi3DoStep", st, {S}, phase, {OK, DISCARD, ERROR}, mark)
                if null and phase == S and st != ERROR:
                    raise Oracle("fmi3DoStep with a NULL output pointer did not give Error")
                if st == OK:
                    if abs(last.value - (t + h)) > 1e-9 * max(1.0, abs(t + h)) or term.value:
                        raise Oracle(f"doStep OK but lastSuccessfulTime {last.value} != {t + h}")
                    t_now[0] = last.value
                    if stop is not None and t + h > stop + 1e-6:
                        raise Oracle("doStep past the stop time returned OK")
                elif st == DISCARD:
                    if not term.value:
                        raise Oracle("Discard without terminateSimulation")
                    phase, t_now[0] = F, last.value
            elif r < 0.55:
                f = L.fmi3Terminate
                f.restype = C.c_int
                st = self.call("fmi3Terminate", c)
                self.expect("fmi3Terminate", st, {S, F}, phase, {OK}, mark)
                if st == OK:
                    phase = T
            elif r < 0.58:
                f = L.fmi3Reset
                f.restype = C.c_int
                st = self.call("fmi3Reset", c)
                self.expect("fmi3Reset", st, ANY, phase, {OK}, mark)
                phase, t_now[0], stop = INST, 0.0, None
            elif r < 0.61:
                f = L.fmi3EnterStepMode
                f.restype = C.c_int
                st = self.call("fmi3EnterStepMode", c)
                if st != ERROR:
                    raise Oracle("fmi3EnterStepMode without event mode did not give Error")
            else:
                phase = self.common_ops(c, model, phase, True, t_now, states)
                if phase is None:
                    stop = None
        L.fmi3FreeInstance(c)

    # ---- Model Exchange (the plant) -----------------------------------------------

    def _me_instantiate(self, v3: bool) -> int | None:
        """A plant instance for Model Exchange (or a refused one: wrong token, another
        model): None when refused (checked to be refused with a message)."""
        rng = self.rng
        model, token, valid = self.pick_model()
        mark = self.log.mark()
        if v3:
            c = self.call(
                "fmi3InstantiateModelExchange",
                b"fuzzme",
                token,
                None,
                False,
                rng.random() < 0.5,
                None,
                self.logger3,
            )
        else:
            cb = Callbacks2(self.logger2, None, None, None, None)
            self._me_cb = cb
            c = self.call(
                "fmi2Instantiate", b"fuzzme", 0, token, None, C.byref(cb), 0, rng.random() < 0.5
            )
        expected = valid and model.name == "plant"
        if bool(c) != expected:
            raise Oracle(
                f"Model Exchange instantiation of {model.name} (token valid: {valid}) gave {c}"
            )
        if not c:
            if not self.log.since(mark):
                raise Oracle("Model Exchange instantiation refused silently")
            return None
        return c

    def _me_array(self, n_ok: int) -> tuple[object, int, bool]:
        """A host array for a getter/setter of `n_ok` values: (array or None, n, good)."""
        rng = self.rng
        r = rng.random()
        if r < 0.8:
            n = n_ok
        elif r < 0.9:
            n = rng.choice([0, 1, n_ok - 1, n_ok + 1, 1000])
        else:
            return None, n_ok, False
        m = max(n, n_ok, 1)
        if rng.random() < 0.7:  # a plausible state (a unit quaternion at 6..9)
            vals = [rng.gauss(0, 0.5) for _ in range(m)]
            vals[6:10] = [1.0, 0.0, 0.0, 0.0][: max(0, min(4, m - 6))]
        else:
            vals = [rng.choice(NASTY + [rng.gauss(0, 0.5)]) for _ in range(m)]
        arr = (C.c_double * m)(*vals)
        return arr, n, n == n_ok

    def sequence_me(self, v3: bool) -> None:
        """A random Model Exchange call sequence on the plant (FMI 2 or 3)."""
        rng = self.rng
        c = self._me_instantiate(v3)
        if c is None:
            return
        c = C.c_void_p(c)
        self.maybe_actuate(c, self.models["plant"], v3)
        pre = "fmi3" if v3 else "fmi2"
        get_in = {N, E, CT, T}
        phase = INST
        t_now = 0.0
        names_deriv = "GetContinuousStateDerivatives" if v3 else "GetDerivatives"
        # half of the calls are legal in the current state (the branches below start at
        # these values of r), so that the sequences reach Continuous-Time Mode
        legal = {
            INST: [0.0, 0.89, 0.91],
            N: [0.1, 0.62, 0.91],
            E: [0.26, 0.34, 0.42, 0.62, 0.85],
            CT: [0.18, 0.42, 0.52, 0.62, 0.76, 0.91],
            T: [0.62, 0.89],
        }
        for _ in range(rng.randrange(1, 60)):
            mark = self.log.mark()
            r = rng.random()
            if rng.random() < 0.5:
                r = rng.choice(legal[phase]) + 0.001
            if r < 0.1:
                start = rng.choice([0.0, 0.0, 0.0, 1.0, math.nan])
                if v3:
                    fn = "fmi3EnterInitializationMode"
                    st = self.call(fn, c, False, 0.0, start, False, 0.0)
                else:
                    fn = "fmi2SetupExperiment"
                    st = self.call(fn, c, 0, 0.0, start, 0, 0.0)
                    if st == OK:
                        mark = self.log.mark()
                        fn = "fmi2EnterInitializationMode"
                        st = self.call(fn, c)
                good = math.isfinite(start)
                self.expect(fn, st, {INST}, phase, {OK} if good else {ERROR}, mark)
                if st == OK:
                    phase, t_now = N, start
            elif r < 0.18:
                fn = f"{pre}ExitInitializationMode"
                st = self.call(fn, c)
                self.expect(fn, st, {N}, phase, {OK, ERROR}, mark)
                if st == OK:
                    phase = E
            elif r < 0.26:
                fn = f"{pre}EnterEventMode"
                st = self.call(fn, c)
                self.expect(fn, st, {CT}, phase, {OK}, mark)
                if st == OK:
                    phase = E
            elif r < 0.34:
                null = rng.random() < 0.05
                nxt = C.c_double(-1.0)
                if v3:
                    fl = [C.c_uint8(9) for _ in range(5)]
                    ptrs = [C.byref(x) for x in fl]
                    if null:
                        ptrs[rng.randrange(5)] = None
                    fn = "fmi3UpdateDiscreteStates"
                    st = self.call(fn, c, *ptrs, C.byref(nxt))
                    defined = fl[4].value
                else:
                    info = EventInfo2()
                    fn = "fmi2NewDiscreteStates"
                    st = self.call(fn, c, None if null else C.byref(info))
                    defined = info.nextEventTimeDefined
                    nxt = C.c_double(info.nextEventTime)
                self.expect(fn, st, {E}, phase, {ERROR} if null else {OK}, mark)
                if st == OK and defined and not nxt.value > t_now - 1e-9 * max(1.0, abs(t_now)):
                    raise Oracle(f"{fn}: next event time {nxt.value} before the time {t_now}")
            elif r < 0.42:
                fn = f"{pre}EnterContinuousTimeMode"
                st = self.call(fn, c)
                self.expect(fn, st, {E}, phase, {OK}, mark)
                if st == OK:
                    phase = CT
            elif r < 0.52:
                t = rng.choice(
                    [t_now + rng.random() * 0.01, t_now, math.nan, math.inf, t_now + 3.0]
                )
                fn = f"{pre}SetTime"
                st = self.call(fn, c, t)
                self.expect(fn, st, {E, CT}, phase, {OK} if math.isfinite(t) else {ERROR}, mark)
                if st == OK:
                    t_now = t
            elif r < 0.62:
                arr, n, good = self._me_array(NX)
                before = (C.c_double * NX)()
                readable = phase in get_in
                if readable:
                    self.call(f"{pre}GetContinuousStates", c, before, NX)
                mark = self.log.mark()
                fn = f"{pre}SetContinuousStates"
                st = self.call(fn, c, arr, n)
                finite = arr is not None and all(math.isfinite(arr[i]) for i in range(n))
                self.expect(fn, st, {CT}, phase, {OK} if good and finite else {ERROR}, mark)
                if st == ERROR and readable:
                    after = (C.c_double * NX)()
                    self.call(f"{pre}GetContinuousStates", c, after, NX)
                    if list(after) != list(before):
                        raise Oracle(f"a refused {fn} changed the states")
            elif r < 0.76:
                what, n_ok = rng.choice(
                    [
                        ("GetContinuousStates", NX),
                        (names_deriv, NX),
                        ("GetNominalsOfContinuousStates", NX),
                        ("GetEventIndicators", NZ),
                    ]
                )
                arr, n, good = self._me_array(n_ok)
                fn = pre + what
                st = self.call(fn, c, arr, n)
                # (with start values that a random set made invalid the model cannot be
                # built before the end of initialization: Error with a message)
                self.expect(fn, st, get_in, phase, {OK, ERROR} if good else {ERROR}, mark)
            elif r < 0.82:
                e, term = (C.c_uint8(9), C.c_uint8(9)) if v3 else (C.c_int(9), C.c_int(9))
                fn = f"{pre}CompletedIntegratorStep"
                null = rng.random() < 0.05
                st = self.call(fn, c, True, None if null else C.byref(e), C.byref(term))
                self.expect(fn, st, {CT}, phase, {ERROR} if null else {OK}, mark)
                if st == OK and e.value != 0:
                    raise Oracle(f"{fn} asked for an event (the plant has no step events)")
            elif r < 0.85:
                if v3:
                    ptrs = [C.byref(C.c_bool()) for _ in range(3)] + [C.byref(C.c_double())]
                    st = self.call("fmi3DoStep", c, t_now, 0.001, False, *ptrs)
                else:
                    st = self.call("fmi2DoStep", c, t_now, 0.001, 1)
                if st != ERROR or not self.log.since(mark):
                    raise Oracle("doStep on a Model Exchange instance did not give Error")
            elif r < 0.89:
                fn = f"{pre}Terminate"
                st = self.call(fn, c)
                self.expect(fn, st, {S, F, E, CT}, phase, {OK}, mark)
                if st == OK:
                    phase = T
            elif r < 0.91:
                fn = f"{pre}Reset"
                st = self.call(fn, c)
                self.expect(fn, st, ANY, phase, {OK}, mark)
                phase, t_now = INST, 0.0
            else:  # inputs and parameters, as every interface
                vrs = vr_array(rng, self.models["plant"], "Float64", {"input", "parameter"})
                n = len(vrs)
                vr_arr = (C.c_uint32 * max(n, 1))(*vrs)
                vals = self.values(n, "real")
                fn = f"{pre}SetFloat64" if v3 else "fmi2SetReal"
                args = (c, vr_arr, n, vals, n) if v3 else (c, vr_arr, n, vals)
                st = self.call(fn, c, *args[1:])
                self.expect(fn, st, {INST, N, E, CT}, phase, {OK, ERROR}, mark)
        getattr(self.lib, f"{pre}FreeInstance")(c)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--iterations", type=int, default=2000, help="number of call sequences")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--library", default=None, help="libuamkit_fmu.so (default: uamkit.fmu.fmu_library())"
    )
    ap.add_argument("--verbose", action="store_true", help="print status counts per function")
    ap.add_argument("--time-limit", type=float, default=None, help="stop after this many seconds")
    a = ap.parse_args(argv)
    lib = a.library
    if lib is None:
        try:
            from uamkit.fmu import fmu_library

            lib = str(fmu_library(build=False))
        except ImportError:  # uamkit not installed: a source checkout's release build
            lib = str(Path(__file__).resolve().parents[1] / "target/release/libuamkit_fmu.so")
    fz = Fuzzer(lib, a.seed)
    t0 = time.monotonic()
    done = 0
    for k in range(a.iterations):
        try:
            fz.sequence()
        except Oracle as e:
            print(f"FAILED sequence {k} (seed {a.seed}): {e}", file=sys.stderr)
            print("calls:\n  " + "\n  ".join(fz.trace[-60:]), file=sys.stderr)
            print("log:\n  " + "\n  ".join(t for _, t in fz.log.messages[-10:]), file=sys.stderr)
            return 1
        done += 1
        if len(fz.log.messages) > 10000:
            fz.log.messages.clear()
        if a.time_limit is not None and time.monotonic() - t0 > a.time_limit:
            break
    if a.verbose:
        for k in sorted(fz.stats):
            print(f"  {k}: {fz.stats[k]}")
    print(f"fuzz: {done} sequences, {fz.calls} calls, 0 failures ({time.monotonic() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
