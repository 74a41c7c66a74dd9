"""The TOML reader: the standard library's ``tomllib`` (Python 3.11+) or its backport
``tomli`` (Python 3.10), as ``from uamkit._toml import tomllib``."""

from __future__ import annotations

import sys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["tomllib"]
