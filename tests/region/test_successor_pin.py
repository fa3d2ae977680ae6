"""The successor rule's results are pinned: speed work must not change a single successor.

The stored arrays come from the implementation of commit 7c3ef91 (see
successor_pin.py, which computed them); the test recomputes every case with the
current code and requires exact equality.
"""

from __future__ import annotations

import numpy as np
import pytest
from successor_pin import CASES, DATA, case_region


@pytest.mark.parametrize("name", list(CASES))
def test_successors_equal_the_pinned_implementation(name):
    reg, digest = case_region(name)
    with np.load(DATA) as data:
        assert digest == str(data[f"{name}/inputs_sha256"]), "the case's inputs changed: the pin no longer applies"
        np.testing.assert_array_equal(reg.successor, data[f"{name}/successor"])
        np.testing.assert_array_equal(reg.exits, data[f"{name}/exits"])
        np.testing.assert_array_equal(reg.held, data[f"{name}/held"])
