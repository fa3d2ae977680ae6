"""Fixtures of the statics tests."""

from __future__ import annotations

import pytest

from handeval.design import HandDesign


@pytest.fixture(scope="session")
def paper_finger(paper_design) -> HandDesign:
    """The paper's finger (Table III, cylinders) alone."""
    return paper_design.single_finger(0)
