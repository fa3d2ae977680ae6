"""``handeval study --cluster``: a tiny study through a real SLURM (one batch job, two Dask workers) equals a serial run.

Needs a running SLURM with a ``compute`` partition: ``.ci/run`` starts a single-node one on the machine
(``.ci/slurm-up``, Debian's slurm-wlm and munge) and stops it afterwards (``.ci/slurm-down``). Without one
this test fails; it never skips.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import common
import pytest

from handeval.cli import run_app

# Where .ci/slurm-up writes its config (the same default as the script).
SLURM_DIR = Path(os.environ.get("HANDEVAL_SLURM_DIR", "/tmp/handeval-slurm"))
HOW_TO_START = "start one with .ci/slurm-up (installs Debian's slurm-wlm and munge) or run .ci/run"

STUDY = """name = "slurm-tiny"
[grid]
finger_spacing = "40 mm"
hand_spacing = "20 mm"
[[series]]
name = "cylinder"
design = "{design}"
object_radii = "40 mm"
[series.vary]
"layout.theta" = "100, 120 deg"
"""

# One batch job of two single-threaded Dask workers on the compute partition.
CLUSTER = """scheduler = "slurm"
jobs = 1
[job]
queue = "compute"
cores = 2
processes = 2
memory = "2GB"
walltime = "00:10:00"
interface = "lo"
log_directory = "{logs}"
"""


def slurm_conf() -> str:
    """The SLURM config to use: $SLURM_CONF, else the one .ci/slurm-up wrote; an assertion names what is missing."""
    conf = os.environ.get("SLURM_CONF") or (str(SLURM_DIR / "slurm.conf") if (SLURM_DIR / "slurm.conf").exists() else "")
    assert shutil.which("sbatch") and shutil.which("sinfo"), f"SLURM's commands (sbatch, sinfo) are not installed: {HOW_TO_START}"
    env = {**os.environ, "SLURM_CONF": conf} if conf else dict(os.environ)
    state = subprocess.run(["sinfo", "-h", "-p", "compute", "-o", "%a %T"], capture_output=True, text=True, env=env,
                           timeout=30)
    assert state.returncode == 0 and state.stdout.startswith("up"), (
        f"no SLURM compute partition is up (sinfo: {(state.stdout + state.stderr).strip()!r}): {HOW_TO_START}"
    )
    return conf


@pytest.mark.timeout(300)
def test_a_study_through_slurm_equals_the_serial_run(tmp_path, monkeypatch):
    conf = slurm_conf()
    if conf:
        monkeypatch.setenv("SLURM_CONF", conf)  # dask-jobqueue calls sbatch, squeue and scancel from this process
    study = tmp_path / "study.toml"
    study.write_text(STUDY.format(design=common.DESIGN_FILE))
    logs = tmp_path / "logs"
    cluster = tmp_path / "slurm.toml"
    cluster.write_text(CLUSTER.format(logs=logs))
    args = ["--tendon-levels", "2", "--quiet"]

    assert run_app(["study", str(study), "-o", str(tmp_path / "serial"), "--workers", "1", *args]) == 0
    assert run_app(["study", str(study), "-o", str(tmp_path / "slurm"), "--cluster", str(cluster), *args]) == 0

    serial = (tmp_path / "serial" / "results.csv").read_text()
    assert (tmp_path / "slurm" / "results.csv").read_text() == serial
    assert len(serial.splitlines()) == 3  # a header and two layouts
    report = (tmp_path / "slurm" / "report.md").read_text()
    # computed on the cluster's workers (its own store), not taken from the serial run's
    assert "Stage `finger fields` (dask" in report and " 0 points simulated" not in report
    # the workers ran in a SLURM batch job: dask-jobqueue's job wrote its log there
    assert any(p.name.startswith("dask-worker") for p in logs.iterdir())
