"""The one error of tuning input: :class:`TuneError`."""

from __future__ import annotations

from typing import Any

from uamkit.errors import UamkitError

__all__ = ["TuneError"]


class TuneError(UamkitError):
    """Bad tuning input (an unknown gain, a bad range, a bad objective field, a folder
    that holds another tuning study): one line naming the field, the value and the
    accepted range. The CLI exits 2."""

    def __reduce__(self) -> tuple[Any, ...]:
        return (TuneError, self.args)
