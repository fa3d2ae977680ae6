"""Study tasks for the fault tests: a real single-point field, or a raise, a NaN, a dying worker."""

from __future__ import annotations

import os
import signal

import numpy as np
import xarray as xr


def task(arg):
    """``arg = (mode, value)``: "ok" returns a small dataset of ``value``; "raise", "nan", "die" misbehave."""
    mode, value = arg
    if mode == "raise":
        raise RuntimeError(f"engine exploded at {value}")
    if mode == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    data = np.full((2, 3), float(value))
    if mode == "nan":
        data[1, 2] = np.nan
    return xr.Dataset({"force": (("point", "axis"), data)})


def shared_task(shared, arg):
    """Adds the stage's shared input to ``value``."""
    return xr.Dataset({"force": (("point", "axis"), np.full((2, 3), float(arg) + float(shared)))})
