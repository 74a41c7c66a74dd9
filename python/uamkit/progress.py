"""The progress bars of the front ends (``uamkit run``, ``study``, ``sweep``, ``tune``,
``reproduce``, ``animate``): one style for all, on stderr."""

from __future__ import annotations

import sys

from tqdm import tqdm

__all__ = ["progress_bar"]


def progress_bar(
    total: int, desc: str, unit: str, enabled: bool, *, initial: int = 0, leave: bool = False
) -> tqdm:
    """A bar of ``total`` ``unit`` s named ``desc`` on stderr, starting at ``initial``;
    drawn only when ``enabled`` (``--progress``), and cleared when done unless ``leave``."""
    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit=unit,
        file=sys.stderr,
        disable=not enabled,
        leave=leave,
    )
