"""Shared fixtures: paths to the shipped examples; one BLAS kernel for every machine."""

import os
import platform
import sys
from pathlib import Path

# OpenBLAS picks its kernels by CPU (SkylakeX on AVX-512 machines, Haswell on AVX2 ones), and their
# results differ in the last bits. The successor rule breaks geometric ties exactly, so its pinned
# results (tests/region/test_successor_pin.py) hold on one kernel only: they pass with Haswell and
# Zen kernels and fail with SkylakeX's. Pin the kernel that every x86-64 CPU with AVX2 runs, before
# NumPy and SciPy load their OpenBLAS (subprocesses of the tests inherit it).
if platform.machine() in ("x86_64", "AMD64"):
    assert "numpy" not in sys.modules, "numpy was imported before tests/conftest.py could pin OpenBLAS's kernel"
    os.environ.setdefault("OPENBLAS_CORETYPE", "Haswell")

import pytest  # noqa: E402


def pytest_configure(config):
    """Under pytest-xdist, compile the numba kernels once, in the controller, before the workers start.

    Numba caches the compiled kernels (the exact statics ~40 s CPU, the MuJoCo engine's ~10 s) on disk. Without this, on a fresh
    checkout every worker, and every subprocess a test starts before the cache
    exists, compiles it again. A run without xdist compiles it at its first use.
    """
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    from handeval import load_design
    from handeval.field.kernels import prepare_engine_kernels
    from handeval.field.statics_engine import prepare_statics_kernel

    prepare_statics_kernel(load_design(EXAMPLES / "paper_hand.toml"))
    prepare_engine_kernels()

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="session")
def examples_dir() -> Path:
    return EXAMPLES


@pytest.fixture(scope="session")
def paper_design():
    from handeval import load_design

    return load_design(EXAMPLES / "paper_hand.toml")


@pytest.fixture(scope="session")
def browser():
    """One headless system Chromium for the session's page checks (tests/browser_pages.py); fails without it."""
    from browser_pages import Browser

    with Browser() as running:
        yield running
