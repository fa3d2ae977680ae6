"""Compile (or load from numba's cache) every compiled part of the MuJoCo settle engine, once per process.

The engine's per-call checks (:mod:`~handeval.field.call_checks`), its pass-through
test (:mod:`~handeval.field.link_chains`), the extrapolation's pre-test
(:mod:`~handeval.field.extrapolation`), the limit-cycle test
(:mod:`~handeval.field.cycles`) and the whole hand's capsule test
(:mod:`~handeval.field.capsule_distance`) are numba functions cached on disk
(``__pycache__`` beside each module, or numba's user cache directory; ``NUMBA_CACHE_DIR``
overrides both). A fresh installation compiles them at their first use, about 10 s
of CPU in all. A study calls :func:`prepare_engine_kernels` in its parent process
before its workers start (:attr:`handeval.study.Task.prepare`), so that the workers
load the cache instead of each compiling them; the test suite calls it once in
pytest-xdist's controller. Each call below uses the argument types the engine
passes (float64 and int64 arrays, C order), so no later call compiles again.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import njit

# The decorators of the engine's kernels. An entry point is called from Python and cached on disk; a helper is
# compiled only into the entry points that call it (no Python or C wrapper of its own, no cache file). NumPy's error
# model: a division by zero gives inf or nan, as the NumPy expressions each kernel replaced did.
_HELPER_OPTIONS: dict[str, Any] = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}  # options numba's stubs omit
compiled_helper = njit(nogil=True, error_model="numpy", **_HELPER_OPTIONS)
compiled_entry = njit(cache=True, nogil=True, error_model="numpy")

_READY = False


def prepare_engine_kernels() -> None:
    """Compile or load the settle engine's numba kernels in this process (once)."""
    global _READY
    if _READY:
        return
    from handeval.field.call_checks import _call_summary
    from handeval.field.capsule_distance import _within
    from handeval.field.cycles import _repeats
    from handeval.field.extrapolation import _prescreen
    from handeval.field.link_chains import _crossed, _moves

    none = np.full((1, 1), -1, dtype=np.int64)
    _call_summary(np.zeros((1, 2, 10)), np.zeros((1, 2, 1)), np.zeros((1, 2, 1)), np.zeros((1, 1)), np.zeros(1),
                  np.zeros(1), 1, np.zeros(8, dtype=np.int64))
    _crossed(np.zeros((1, 3)), np.zeros((1, 1)), np.zeros((1, 1, 1)), np.eye(3)[None], np.zeros((1, 3)), none,
             np.zeros((1, 1)), np.zeros(1))
    _moves(np.zeros((1, 1)), none, np.zeros((1, 1)))
    _prescreen(np.zeros((1, 4, 1)))
    _repeats(np.zeros((1, 1, 2)), np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros((1, 2)), 1)
    _within(np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)), np.zeros((1, 1, 3)),
            np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros((1, 1)))
    _READY = True
