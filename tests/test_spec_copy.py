"""docs/SPEC.md is an exact copy of the project's specification (shared/SPEC.md)."""

import pytest

from tests.helpers import ROOT

SHARED = ROOT.parent / "shared" / "SPEC.md"


@pytest.mark.skipif(not SHARED.exists(), reason="shared/SPEC.md is not beside this checkout")
def test_docs_spec_is_an_exact_copy() -> None:
    assert (ROOT / "docs" / "SPEC.md").read_bytes() == SHARED.read_bytes(), (
        "docs/SPEC.md differs from shared/SPEC.md: copy it again"
    )
