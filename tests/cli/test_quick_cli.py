"""A quick command line (issue 15): parsing arguments imports nothing heavy (nor NumPy); lazy public names all work.

Structural checks, not timed tests: the time itself is measured by ``bench/cli.py``.
"""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "examples" / "paper_hand.toml")
HEAVY = ("mujoco", "xarray", "matplotlib", "plotly", "scipy", "numba")
# Not heavy by the measure, but a bad argument needs it no more than --help does.
NUMPY = ("numpy",)
# Every package whose public names load on first use (handeval._lazy).
LAZY_PACKAGES = (
    "handeval",
    "handeval.design",
    "handeval.model",
    "handeval.field",
    "handeval.region",
    "handeval.methods",
    "handeval.study",
    "handeval.analysis",
)


def _loaded_after(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; return its result and which HEAVY modules (and NumPy) it imported."""
    script = (
        "import json, sys\n"
        f"{code}\n"
        f"print(json.dumps({{'result': result, 'loaded': [m for m in {HEAVY + NUMPY!r} if m in sys.modules]}}))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_help_imports_no_heavy_module():
    out = _loaded_after("from handeval.cli import run_app\nresult = run_app(['--help'])")
    assert out == {"result": 0, "loaded": []}


def test_import_handeval_imports_no_heavy_module():
    out = _loaded_after("import handeval\nresult = handeval.__version__")
    assert out["loaded"] == [] and out["result"]


@pytest.mark.parametrize(
    "argv",
    [
        ["field", "--help"],
        ["paper", "--help"],
        ["field", PAPER, "--radius", "40", "--grid", "x=0:10:10mm,y=0mm,z=0:10:10mm"],  # no unit
        ["field", PAPER, "--radius", "40mm", "--grid", "x=0mm,y=0mm,z=0mm", "--engine", "exact"],
        ["paper", "--resolution", "bogus"],
        ["compare", PAPER, "--radius", "40mm", "--medium", "oil"],
        ["compare", PAPER, "--radius", "40mm", "--resolution", "bogus"],
        ["study", str(ROOT / "examples" / "paper_analysis2.toml"), "--radii", "40"],  # no unit
        ["planar", PAPER, "--goal", "anywhere"],
        ["render", PAPER, "--pose", "upside-down"],
    ],
    ids=["field-help", "paper-help", "field-radius", "field-engine", "paper-resolution", "compare-medium", "compare-resolution",
         "study-radii", "planar-goal", "render-pose"],
)
def test_arguments_are_parsed_and_rejected_without_heavy_modules(argv):
    out = _loaded_after(f"from handeval.cli import run_app\nresult = run_app({argv!r})")
    assert out["loaded"] == []
    assert out["result"] == (0 if "--help" in argv else 2)


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_every_lazy_name_resolves_to_its_module(package):
    module = importlib.import_module(package)
    exports = module._EXPORTS
    assert set(exports) <= set(module.__all__) and set(exports) <= set(dir(module))
    for name, source in exports.items():
        assert getattr(module, name) is getattr(importlib.import_module(source), name), name
    with pytest.raises(AttributeError):
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize("package", LAZY_PACKAGES)
def test_type_checking_imports_list_the_same_names(package):
    """The ``if TYPE_CHECKING:`` imports (for type checkers) name exactly the lazy names and their modules."""
    module = importlib.import_module(package)
    tree = ast.parse(Path(module.__file__).read_text())
    block = next(node for node in tree.body if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING")
    listed = {alias.asname or alias.name: node.module for node in block.body for alias in node.names}
    assert listed == module._EXPORTS


def test_subpackages_load_on_attribute_access():
    import handeval

    assert handeval.region.Region is handeval.Region
    assert handeval.statics.solve_finger is importlib.import_module("handeval.statics").solve_finger
