"""`handeval model` and `handeval render`: files written, and every bad input as one line, exit 2, nothing written."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import mujoco
import pytest

from handeval.cli import run_app

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "examples" / "paper_hand.toml"
_spec = importlib.util.spec_from_file_location("bad_cases", ROOT / "tests" / "design" / "bad_cases.py")
bad_cases = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bad_cases)  # type: ignore[union-attr]


def _one_error_line(capsys, *needles):
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("handeval: error: ")
    assert "Traceback" not in captured.err + captured.out
    for needle in needles:
        assert needle in lines[0]
    return lines[0]


def test_model_writes_loadable_mjcf(tmp_path):
    out = tmp_path / "sub" / "hand.xml"
    assert run_app(["model", str(PAPER), "-o", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nq == 9 and model.nu == 3 and model.nmocap == 0
    assert run_app(["model", str(PAPER), "-o", str(tmp_path / "f.xml"), "--finger", "1", "--object-radius", "40mm"]) == 0
    finger = mujoco.MjModel.from_xml_path(str(tmp_path / "f.xml"))
    assert finger.nq == 3 and finger.nmocap == 1 and finger.geom("object_geom").size[0] == pytest.approx(0.04)
    assert run_app(
        ["model", str(PAPER), "-o", str(tmp_path / "free.xml"), "--object-radius", "3 cm", "--free", "--object-position", "0, 0, 150 mm"]
    ) == 0
    free = mujoco.MjModel.from_xml_path(str(tmp_path / "free.xml"))
    assert free.nq == 9 + 7 and free.body("object").pos[2] == pytest.approx(0.15)


def test_render_writes_png(tmp_path, capsys):
    out = tmp_path / "hand.png"
    assert run_app(["render", str(PAPER), "-o", str(out), "--pose", "closed", "--backend", "matplotlib", "--width", "320", "--height", "240"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "matplotlib" in capsys.readouterr().out


@pytest.mark.parametrize("case_id, text, field, phrase, stage", bad_cases.CASES, ids=[c[0] for c in bad_cases.CASES])
@pytest.mark.parametrize("command, suffix", [("model", "xml"), ("render", "png")])
def test_bad_design_on_the_cli(tmp_path, capsys, command, suffix, case_id, text, field, phrase, stage):
    design = tmp_path / "design.toml"
    design.write_text(text)
    out = tmp_path / "out" / f"hand.{suffix}"
    extra = ["--backend", "matplotlib"] if command == "render" else []
    assert run_app([command, str(design), "-o", str(out), *extra]) == 2
    _one_error_line(capsys, field, phrase)
    assert not out.exists() and not out.parent.exists()


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["model", str(PAPER), "--finger", "3"], "--finger"),
        (["model", str(PAPER), "--object-radius", "40"], "--object-radius"),
        (["model", str(PAPER), "--object-radius", "40 N"], "'N' is a unit of force"),
        (["model", str(PAPER), "--object-radius", "-4 cm"], "--object-radius"),
        (["model", str(PAPER), "--object-radius", "4 cm", "--object-position", "0, 0 mm"], "--object-position"),
        (["model", str(PAPER), "--free"], "--object-radius"),
        (["model", "no/such/design.toml"], "design file"),
        (["model", str(PAPER), "--no-such-option"], "--no-such-option"),
        (["render", str(PAPER), "--pose", "open"], "--pose"),
        (["render", str(PAPER), "--backend", "povray"], "--backend"),
        (["render", str(PAPER), "--width", "0"], "--width"),
        (["render", str(PAPER), "--finger", "-1"], "--finger"),
    ],
)
def test_bad_options(tmp_path, capsys, argv, needle):
    out = tmp_path / "out" / "x"
    assert run_app([*argv, "-o", str(out)]) == 2
    _one_error_line(capsys, needle)
    assert not out.parent.exists()


def test_console_script_has_no_traceback(tmp_path):
    """The real entry point, in its own process: one line on stderr, exit code 2."""
    design = tmp_path / "design.toml"
    design.write_text(bad_cases.edit('force = "40 N"', 'force = "40 mm"'))
    done = subprocess.run(
        [sys.executable, "-c", "from handeval.cli import main; main()", "model", str(design), "-o", str(tmp_path / "h.xml")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "handeval: error: actuator.force: got '40 mm', expected a force with a unit ('N', 'kN', 'mN'); 'mm' is a unit of length"
    ]
    assert not (tmp_path / "h.xml").exists()
