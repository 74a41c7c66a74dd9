"""The examples in the package's docstrings run as tests."""

from __future__ import annotations

import doctest

import uamkit
import uamkit.sweep


def test_package_docstring_examples() -> None:
    result = doctest.testmod(uamkit, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


def test_sweep_docstring_examples() -> None:
    result = doctest.testmod(uamkit.sweep, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted >= 2 and result.failed == 0


def test_output_and_claims_docstring_examples() -> None:
    import uamkit.claims
    import uamkit.output

    for module, least in ((uamkit.output, 4), (uamkit.claims, 1)):
        result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
        assert result.attempted >= least and result.failed == 0, module.__name__
