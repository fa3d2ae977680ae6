"""Fixtures shared by the field tests."""

import pytest

from field_designs import one_phalanx_design


@pytest.fixture(scope="session")
def one_phalanx():
    return one_phalanx_design()
