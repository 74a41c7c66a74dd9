"""The exceptions raised by uamkit, with their numbers and names as attributes.

Every uamkit error derives from :class:`UamkitError`. The Rust extension raises these
very classes (it imports this module), so ``str(e)`` is the one-line message and the
attributes hold the same facts as data: no parsing of messages needed.

They pickle with their attributes (``pickle.loads(pickle.dumps(e))``), so they cross
process boundaries (``multiprocessing``, Dask) intact.

>>> import uamkit
>>> try:
...     uamkit.load_scenario("hover").with_override("plant.body_mass", "-1")
... except uamkit.ScenarioError as e:
...     print(e.field, e.value, e.expected, sep=" | ")
plant.body_mass | -1 | ...

Constructing one by hand takes the message and, by keyword, the attributes (all
default to ``None``):

>>> e = uamkit.DivergenceError("diverged", time=1.5, variable="omega[1]")
>>> (str(e), e.time, e.variable, e.value)
('diverged', 1.5, 'omega[1]', None)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ControllerError",
    "DivergenceError",
    "NumericalError",
    "ScenarioError",
    "UamkitError",
]


class UamkitError(Exception):
    """Base class of every uamkit error."""


class ScenarioError(UamkitError):
    """An invalid, unknown or unparsable scenario field or name.

    Attributes, by kind of error (``None`` where a kind has nothing to say):

    - an invalid value (``invalid value for `field`: value (expected ...)``):
      ``field`` the dotted path of the field (``"plant.body_mass"``), ``value`` the
      given value as text (a number, a vector ``"[1, 2]"`` or a word), ``expected`` the
      accepted range or set in words;
    - an unknown name (``unknown controller `x` (known: ...)``): ``field`` what kind of
      name was looked up (``"scenario"``, ``"controller"``, ``"scenario key"``),
      ``value`` the name given, ``expected`` the known names, comma-separated;
    - a file that cannot be read: ``value`` the path; ``field`` and ``expected`` None;
    - TOML that does not parse: all three None (the message says where).
    """

    field: str | None
    value: str | None
    expected: str | None

    def __init__(
        self,
        *args: object,
        field: str | None = None,
        value: str | None = None,
        expected: str | None = None,
    ) -> None:
        super().__init__(*args)
        self.field = field
        self.value = value
        self.expected = expected


class DivergenceError(UamkitError):
    """The simulation diverged: a state component became non-finite or left its bound.

    Attributes (``None`` only when constructed by hand without them):

    - ``time``: simulation time at which the diverged state was found, s;
    - ``variable``: the offending state component, ``"X[i]"``, ``"V[i]"``,
      ``"q[w|x|y|z]"`` or ``"omega[i]"``;
    - ``value``: its value (m, m/s, 1 or rad/s), possibly ``inf`` or ``nan``;
    - ``bound``: the bound it broke (``abs(value) > bound``, or non-finite);
    - ``state``: the full state at that time, ``[X (3), V (3), q (w, x, y, z),
      Omega (3)]`` as a numpy array of shape (13,); ``variable`` is one of its entries;
    - ``result``: from :func:`uamkit.simulate`, the run's :class:`uamkit.Result` up to
      the divergence (every log row before it), else ``None``. It stays behind when the
      error is pickled (it holds the scenario object).
    """

    time: float | None
    variable: str | None
    value: float | None
    bound: float | None
    state: NDArray[np.float64] | None
    result: Any

    def __init__(
        self,
        *args: object,
        time: float | None = None,
        variable: str | None = None,
        value: float | None = None,
        bound: float | None = None,
        state: NDArray[np.float64] | None = None,
    ) -> None:
        super().__init__(*args)
        self.time = time
        self.variable = variable
        self.value = value
        self.bound = bound
        self.state = state
        self.result = None

    def __reduce__(self) -> tuple[Any, ...]:
        state = {k: v for k, v in self.__dict__.items() if k != "result"}
        return (type(self), self.args, state)


class ControllerError(UamkitError):
    """A controller failed or returned a bad command.

    ``time``: simulation time of the failing update, s; ``None`` when the controller
    was rejected before the run started (e.g. an object without ``outer``/``inner``).
    For a Python controller the original exception is chained as ``__cause__``.
    """

    time: float | None

    def __init__(self, *args: object, time: float | None = None) -> None:
        super().__init__(*args)
        self.time = time


class NumericalError(UamkitError):
    """A numerical failure (singular matrix, step underflow)."""
