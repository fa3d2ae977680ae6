"""Shared fixtures: paths to the shipped examples."""

from pathlib import Path

import pytest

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
