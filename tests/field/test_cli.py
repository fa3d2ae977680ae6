"""`handeval field` and `handeval field-plot`: files written, --check, and bad input as one line, exit 2."""

from pathlib import Path

import numpy as np
import pytest

from handeval import load_field
from handeval.cli import run_app

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "examples" / "paper_hand.toml")


def test_field_grid_check_and_plot(tmp_path, capsys):
    out = tmp_path / "f.nc"
    code = run_app(
        [
            "field", PAPER, "--radius", "40mm", "--grid", "x=40:100:20mm,y=0mm,z=40:120:20mm",
            "--finger", "0", "--levels", "3", "-o", str(out), "--check", "4",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "wrote" in text and "engine statics" in text and "check: 4 points x 3 levels" in text
    assert "median 0.000%" in text  # the default engine (the exact statics) re-solved by handeval.statics
    field = load_field(out)
    assert field.attrs["field_engine"] == "statics"
    assert field.n_points == 4 * 5 and field.n_levels == 3
    png = tmp_path / "f.png"
    assert run_app(["field-plot", str(out), "-o", str(png), "--axis", "y"]) == 0
    assert png.stat().st_size > 1000


def test_field_points_file(tmp_path):
    points = tmp_path / "p.npy"
    np.save(points, np.array([[0.06, 0.0, 0.08], [0.5, 0.0, 0.1]]))
    out = tmp_path / "f.nc"
    assert run_app(["field", PAPER, "--radius", "4cm", "--points", str(points), "--finger", "0", "-o", str(out), "--quiet",
                    "--engine", "mujoco"]) == 0
    ds = load_field(out).dataset
    assert ds.sizes["point"] == 2 and (ds["status"].values[1] == 2).all() and ds.attrs["field_engine"] == "mujoco"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--radius", "40", "--grid", "x=0mm,y=0mm,z=0mm"], "--radius"),
        (["--radius", "40mm"], "--grid"),
        (["--radius", "40mm", "--grid", "x=0:1:0mm,y=0mm,z=0mm"], "grid.x"),
        (["--radius", "40mm", "--grid", "x=0mm,y=0mm"], "grid"),
        (["--radius", "40mm", "--grid", "x=0mm,y=0mm,z=0mm", "--check", "3"], "--check"),
        (["--radius", "40mm", "--points", "nowhere.npy"], "nowhere.npy"),
        (["--radius", "40mm", "--grid", "x=0mm,y=0mm,z=0mm", "--engine", "exact"], "--engine"),
        (["--radius", "40mm", "--grid", "x=0mm,y=0mm,z=0mm", "--engine", "statics"], "--engine"),  # a whole hand
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, args, needle):
    out = tmp_path / "f.nc"
    assert run_app(["field", PAPER, *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("handeval: error: ") and needle in err[0]
    assert not out.exists()
