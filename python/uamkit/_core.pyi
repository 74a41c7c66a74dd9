"""Type stubs of the Rust extension ``uamkit._core`` (pyo3)."""

import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar, final

import numpy as np
from numpy.typing import NDArray
from typing_extensions import disjoint_base

# The exception classes are defined in Python (uamkit.errors) and re-exported here.
from uamkit.errors import ControllerError as ControllerError
from uamkit.errors import DivergenceError as DivergenceError
from uamkit.errors import NumericalError as NumericalError
from uamkit.errors import ScenarioError as ScenarioError
from uamkit.errors import UamkitError as UamkitError

_F = NDArray[np.float64]
_Vec = Sequence[float] | _F
_T = TypeVar("_T", bound="NativeController")

__version__: str

__all__ = [
    "arm_points",
    "builtin_scenarios",
    "controller_names",
    "reference",
    "scenario_schema",
    "RefPoint",
    "Scenario",
    "NativeController",
    "Plant",
    "Fleet",
    "Sensors",
    "to_toml_literal",
    "columns",
    "replay",
    "run_batch",
    "simulate",
    "gain_metadata",
    "euler_from_quat",
    "quat_from_euler",
    "UamkitError",
    "ScenarioError",
    "DivergenceError",
    "ControllerError",
    "NumericalError",
    "__version__",
]

@final
class Scenario:
    @staticmethod
    def from_toml(text: str) -> Scenario: ...
    @staticmethod
    def from_path(path: str | os.PathLike[str]) -> Scenario: ...
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Scenario: ...
    def to_dict(self) -> dict[str, Any]: ...
    @staticmethod
    def builtin(name: str) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def duration(self) -> float: ...
    @property
    def controller(self) -> str: ...
    def to_toml(self) -> str: ...
    def with_override(self, key: str, value: str) -> Scenario: ...
    def with_controller(self, name: str) -> Scenario: ...
    def with_overrides(
        self,
        controller: str | NativeController | None = None,
        overrides: list[tuple[str, str]] = ...,
    ) -> Scenario: ...
    def with_override_values(
        self,
        controller: str | NativeController | None = None,
        overrides: Sequence[tuple[str, Any]] = ...,
    ) -> Scenario: ...

@final
class RefPoint:
    def __new__(
        cls, pos: _Vec, vel: _Vec | None = None, acc: _Vec | None = None, yaw: float = 0.0
    ) -> RefPoint: ...
    @property
    def pos(self) -> _F: ...
    @property
    def vel(self) -> _F: ...
    @property
    def acc(self) -> _F: ...
    @property
    def yaw(self) -> float: ...

@disjoint_base
class NativeController:
    def __new__(cls: type[_T], kind: str, scenario: Scenario | None = None, **gains: Any) -> _T: ...
    @property
    def name(self) -> str: ...
    @property
    def mass(self) -> float: ...
    def reset(self) -> None: ...
    def outer(
        self, t: float, state: _Vec, reference: RefPoint, dt: float = 0.01
    ) -> tuple[float, _F, _F]: ...
    def inner(self, t: float, state: _Vec, dt: float = 0.001) -> _F: ...
    def estimates(self) -> tuple[_F, _F]: ...
    def config_toml(self) -> str: ...

@final
class Plant:
    def __new__(cls, scenario: Scenario | None = None, **params: Any) -> Plant: ...
    def reset(self, state: _Vec | None = None, t: float | None = None) -> None: ...
    def step(
        self,
        u: _Vec,
        dt: float,
        f_ext: _Vec | None = None,
        tau_ext: _Vec | None = None,
        attitude: _Vec | None = None,
        tau_joint: _Vec | None = None,
    ) -> _F: ...
    def derivative(
        self,
        u: _Vec,
        f_ext: _Vec | None = None,
        tau_ext: _Vec | None = None,
        tau_joint: _Vec | None = None,
    ) -> _F: ...
    @property
    def state(self) -> _F: ...
    @property
    def joints(self) -> int: ...
    def joint_torques(self) -> tuple[_F, _F]: ...
    def mass_matrix(self) -> _F: ...
    @property
    def t(self) -> float: ...
    @property
    def ideal_attitude(self) -> bool: ...
    @property
    def euler(self) -> _F: ...
    @property
    def mass(self) -> float: ...
    @property
    def cog(self) -> _F: ...
    def momentum(self) -> tuple[_F, _F]: ...

@final
class Sensors:
    """SPEC §10 sensing for a user-written loop (the closed loop's own streams)."""

    def __new__(cls, scenario: Scenario, estimator: Any = None) -> Sensors: ...
    @property
    def dt(self) -> float: ...
    def biases(self) -> tuple[_F, _F]: ...
    def measure_state(self, t: float, state: _Vec, acceleration: _Vec) -> dict[str, Any]: ...
    def measure(
        self,
        plant: Plant,
        u: _Vec,
        f_ext: _Vec | None = None,
        tau_ext: _Vec | None = None,
    ) -> dict[str, Any]: ...

def builtin_scenarios() -> list[str]: ...
def controller_names() -> list[str]: ...
def scenario_schema() -> str: ...
def reference(scenario: Scenario, t: float) -> RefPoint: ...
def arm_points(scenario: Scenario, t: float, theta: _Vec | None = None) -> _F: ...
def to_toml_literal(value: Any) -> str: ...

# Tuning metadata (rust/uamkit-control/src/tuning.rs): one dict per gain with name, unit,
# kind ("float" | "vector3" | "switch" | "choice"), low, high, scale ("log" | "linear"), tuned,
# choices (the options of a choice, else empty).
def gain_metadata(controller: str) -> list[dict[str, Any]]: ...
def simulate(
    scenario: Scenario,
    controller: Any = None,
    record_inputs: bool = False,
    reference: Callable[[float], RefPoint] | None = None,
    disturbance: Callable[[float, _F], tuple[_Vec, _Vec]] | None = None,
    arm_controller: Any = None,
) -> dict[str, Any]: ...
def run_batch(
    scenarios: Sequence[Scenario],
    workers: int | None = None,
    return_errors: bool = False,
    summary_only: bool = False,
    indices: list[int] | None = None,
) -> list[Any]: ...
def columns() -> list[dict[str, Any]]: ...
def replay(
    scenario: Scenario,
    t: _Vec,
    u: _Vec,
    t_end: float,
    rtol: float | None = None,
    atol: float | None = None,
) -> tuple[_F, int]: ...
def euler_from_quat(q: _Vec) -> _F: ...
def quat_from_euler(euler: _Vec) -> _F: ...

# uamkit.envs (rust/uamkit-py/src/envs.rs): N vehicles of one task, stepped in one call.
@final
class Fleet:
    def __new__(
        cls,
        scenario: Scenario,
        num_envs: int,
        *,
        action: str,
        control_dt: float,
        duration: float,
        target: tuple[float, float, float] | None,
        target_yaw: float,
        torque_max: tuple[float, float, float],
        rate_max: tuple[float, float, float],
        bounds: tuple[float, float, float],
        max_distance: float,
        max_tilt: float,
        weights: tuple[float, float, float, float, float, float],
    ) -> Fleet: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def max_steps(self) -> int: ...
    @property
    def initial_state(self) -> _F: ...
    def state(self, i: int) -> _F: ...
    def time(self, i: int) -> float: ...
    def done(self, i: int) -> bool: ...
    def hover_thrust(self, i: int) -> float: ...
    def reset(
        self,
        i: int,
        obs: _F,
        scenario: Scenario | None = None,
        state: list[float] | None = None,
        seed: int | None = None,
    ) -> None: ...
    def step(
        self,
        actions: _F,
        obs: _F,
        reward: _F,
        terminated: NDArray[np.bool_],
        truncated: NDArray[np.bool_],
    ) -> None: ...
    def observe(self, i: int, t: float, state: list[float], obs: _F) -> None: ...
    def command(
        self, i: int, action: list[float]
    ) -> tuple[str, float, tuple[float, float, float]]: ...
    def rate_torque(self, i: int, rates: _Vec, omega: _Vec) -> tuple[float, float, float]: ...
