"""`handeval store ls|info|gc`, the SLURM cluster file, and progress output (rich, plain under CI, quiet)."""

import io

import common
import pytest

from handeval.cli import run_app
from handeval.design.errors import DesignError
from handeval.study import Progress, SerialExecutor, open_study
from handeval.study.cluster import load_cluster, parse_cluster_config, read_cluster_config


def test_store_commands(tmp_path, capsys):
    with open_study(tmp_path / "store", name="cli", executor=SerialExecutor(threads=1), quiet=True) as study:
        kwargs = common.field_kwargs()
        kwargs["points"] = kwargs["points"][:32]
        study.finger_field(common.design(), **kwargs)
    assert run_app(["store", "ls", str(tmp_path)]) == 0  # an output folder holding store/
    listing = capsys.readouterr().out.strip().splitlines()
    assert len(listing) == 2 and "finger field r=40 mm" in listing[0]
    assert run_app(["store", "info", str(tmp_path / "store")]) == 0
    info = capsys.readouterr().out
    assert "2 chunks" in info and "study cli: 2 chunks" in info and "unreferenced chunks (removed by gc): 0" in info
    assert run_app(["store", "gc", str(tmp_path / "store")]) == 0
    assert "removed 0 chunks" in capsys.readouterr().out
    assert run_app(["store", "info", str(tmp_path / "nothing")]) == 2
    assert "expected a handeval store" in capsys.readouterr().err


def test_the_slurm_example_makes_a_job_script(examples_dir):
    config = read_cluster_config(examples_dir / "slurm.toml")
    assert config.scheduler == "slurm" and config.jobs == 4
    cluster = load_cluster(examples_dir / "slurm.toml", scale=False)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for line in ("#SBATCH -p compute", "#SBATCH -A my-project", "#SBATCH -t 02:00:00", "source $HOME/venvs"):
        assert line in script


@pytest.mark.parametrize(
    "data, field",
    [
        ({"scheduler": "lsf", "jobs": 1}, "cluster.scheduler"),
        ({"scheduler": "slurm"}, "cluster.jobs"),
        ({"scheduler": "slurm", "jobs": 2, "job": {"queeue": "x"}}, "cluster.job.queeue"),
        ({"scheduler": "pbs", "jobs": 1, "nodes": 3}, "cluster.nodes"),
    ],
)
def test_bad_cluster_files_name_the_key(data, field):
    with pytest.raises(DesignError) as error:
        parse_cluster_config(data)
    assert error.value.field == field


def test_progress_plain_under_ci_and_quiet(monkeypatch):
    monkeypatch.setenv("CI", "true")
    stream = io.StringIO()
    progress = Progress.from_env(stream=stream)
    assert progress.mode == "plain"
    with progress.stage("fields", 100) as bar:
        bar.advance(40, cached=True)
        bar.advance(60)
    lines = stream.getvalue().splitlines()
    assert lines[0] == "handeval: fields: 100 points to do"
    assert lines[-1].startswith("handeval: fields: 100/100 points (100%)") and "points/s" in lines[-1]
    quiet = io.StringIO()
    with Progress.from_env(quiet=True, stream=quiet).stage("fields", 10) as bar:
        bar.advance(10)
    assert quiet.getvalue() == ""
    monkeypatch.delenv("CI")
    assert Progress.from_env(stream=io.StringIO()).mode == "plain"  # not a terminal
