"""uamkit — simulation and control of an unmanned aerial manipulator (UAM).

A quadrotor carrying a 3-joint arm (Craig DH chain) and a grasped payload, with the
paper's proposed robust controller, its baseline "[23]" (our reconstruction, SPEC §5b:
the paper gives no equations for it), SE(3) and cascaded PID controllers. The physics
and the closed loop run in Rust (``uamkit._core``); this package is the Python face.

Conventions (SPEC §1): SI units; world frame ENU with z up; body frame x forward,
y left, z up, origin at the rotor-plane centre; quaternions ``[w, x, y, z]`` body to
world; Euler angles ZYX ``[phi, theta, psi]``. A plant state is the 13-vector
``[X (3), V (3), q (4), Omega (3)]``.

>>> import uamkit
>>> r = uamkit.simulate("hover", duration=1.0)
>>> r.x.shape
(101, 3)
"""

from __future__ import annotations

from uamkit import _core
from uamkit._core import (
    NativeController,
    Plant,
    RefPoint,
    Scenario,
    Sensors,
    arm_points,
    euler_from_quat,
    quat_from_euler,
    reference,
)
from uamkit.api import (
    ArmControllerProtocol,
    Baseline,
    ControllerProtocol,
    Pid,
    Proposed,
    Replay,
    Se3,
    controllers,
    load_scenario,
    replay,
    run_batch,
    scenario_schema,
    scenarios,
    simulate,
)
from uamkit.api import BatchController as BatchController
from uamkit.api import BatchItem as BatchItem
from uamkit.api import ScenarioLike as ScenarioLike
from uamkit.errors import (
    ControllerError,
    DivergenceError,
    NumericalError,
    ScenarioError,
    UamkitError,
)
from uamkit.log_columns import columns, component_names
from uamkit.result import FloatArray as FloatArray
from uamkit.result import Result

__version__: str = _core.__version__

__all__ = [
    "ArmControllerProtocol",
    "Baseline",
    "ControllerError",
    "ControllerProtocol",
    "DivergenceError",
    "NativeController",
    "NumericalError",
    "Pid",
    "Plant",
    "Proposed",
    "RefPoint",
    "Replay",
    "Result",
    "Scenario",
    "ScenarioError",
    "Se3",
    "Sensors",
    "UamkitError",
    "arm_points",
    "columns",
    "component_names",
    "controllers",
    "euler_from_quat",
    "load_scenario",
    "quat_from_euler",
    "reference",
    "replay",
    "run_batch",
    "scenario_schema",
    "scenarios",
    "simulate",
]
