"""The ``handeval`` command line: a thin layer over the Python API.

Each command lives in its own module in this package and registers itself on
:data:`app`. Bad input (a :class:`~handeval.design.DesignError` or
:class:`UsageError`) prints one line and exits with code 2, without a traceback.
"""

from __future__ import annotations

import sys

from handeval.cli.app import app, run_app

__all__ = ["app", "main", "run_app"]

# Command modules register themselves on `app` when imported.
from handeval.cli import model_cmd as _model_cmd  # noqa: F401,E402
from handeval.cli import field_cmd as _field_cmd  # noqa: F401,E402
from handeval.cli import render_cmd as _render_cmd  # noqa: F401,E402
from handeval.cli import compare_cmd as _compare_cmd  # noqa: F401,E402
from handeval.cli import planar_cmd as _planar_cmd  # noqa: F401,E402
from handeval.cli import paper_cmd as _paper_cmd  # noqa: F401,E402
from handeval.cli import study_cmd as _study_cmd  # noqa: F401,E402
from handeval.cli import store_cmd as _store_cmd  # noqa: F401,E402
from handeval.cli import readings_cmd as _readings_cmd  # noqa: F401,E402
from handeval.cli import optimize_cmd as _optimize_cmd  # noqa: F401,E402


def main() -> None:
    """Console-script entry point."""
    sys.exit(run_app(sys.argv[1:]))
