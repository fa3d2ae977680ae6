"""Executors: results in task order, the same numbers serially, on processes and on a Dask LocalCluster; faults."""

import common
import faulty
import numpy as np
import pytest

from handeval.study import DaskExecutor, Failure, ProcessExecutor, SerialExecutor, Task, open_study, run_stage
from handeval.study.hashing import cache_key
from handeval.study.store import ResultStore


@pytest.fixture(scope="module")
def serial_field(tmp_path_factory):
    with open_study(tmp_path_factory.mktemp("serial"), name="t", executor=SerialExecutor(), quiet=True) as study:
        return study.finger_field(common.design(), **common.field_kwargs())


def test_dask_local_cluster_gives_the_serial_field_bit_for_bit(serial_field, tmp_path):
    with DaskExecutor(n_workers=2, processes=False) as executor:
        with open_study(tmp_path, name="t", executor=executor, quiet=True) as study:
            field = study.finger_field(common.design(), **common.field_kwargs())
            assert study.summaries[-1].chunks_computed == 8
    assert field.dataset.identical(serial_field.dataset)


def test_local_processes_give_the_serial_field_bit_for_bit(serial_field, tmp_path):
    with ProcessExecutor(2) as executor:
        with open_study(tmp_path, name="t", executor=executor, quiet=True) as study:
            field = study.finger_field(common.design(), **common.field_kwargs())
        stored = {r.key: r.sha256 for r in ResultStore.open(tmp_path).records()}
    assert field.dataset.identical(serial_field.dataset)
    assert len(stored) == 8


def _tasks(modes):
    return [
        Task(key=cache_key("fault-test", index=i, mode=m), fn=faulty.task, arg=(m, i), points=2, label=f"task {i}")
        for i, m in enumerate(modes)
    ]


@pytest.mark.parametrize("make", [SerialExecutor, lambda: DaskExecutor(n_workers=2, processes=False)])
def test_a_task_that_raises_or_returns_nan_is_flagged_and_the_rest_completes(tmp_path, make):
    modes = ["ok", "raise", "ok", "nan", "ok"]
    store = ResultStore.open(tmp_path)
    with make() as executor:
        results, summary = run_stage("faults", _tasks(modes), store=store, executor=executor)
        assert summary.chunks_failed == 1 and summary.chunks_computed == 4
        assert summary.flagged == {"task-error": 2, "nan": 1}
        assert "engine exploded at 1" in summary.failures[0]
        assert results[1] is None
        for i in (0, 2, 4):
            assert (results[i]["force"].values == i).all()
        # The failure is remembered: a rerun computes nothing and reports the same flags.
        again, rerun = run_stage("faults", _tasks(modes), store=store, executor=executor)
        assert rerun.chunks_computed == 0 and rerun.flagged == summary.flagged
        assert all(a is None and b is None or a.identical(b) for a, b in zip(again, results))


def test_a_worker_that_dies_is_retried_then_flagged_and_the_rest_completes(tmp_path):
    store = ResultStore.open(tmp_path)
    with ProcessExecutor(2) as executor:
        results, summary = run_stage("deaths", _tasks(["ok", "die", "ok", "ok"]), store=store, executor=executor)
    assert summary.flagged == {"worker-died": 2} and summary.chunks_computed == 3
    assert [r is None for r in results] == [False, True, False, False]
    assert store.record(_tasks(["ok", "die"])[1].key) is None  # transient: not stored, retried next run


def test_map_yields_in_task_order_and_shared_input_reaches_every_task():
    with DaskExecutor(n_workers=2, processes=False) as executor:
        values = [r["force"].values[0, 0] for r in executor.map(faulty.shared_task, list(range(6)), shared=10.0)]
        assert values == [10.0 + i for i in range(6)]
        outcomes = dict(executor.run(faulty.task, [("ok", 1), ("raise", 2)]))
    assert isinstance(outcomes[1], Failure) and not outcomes[1].transient
    serial = [r["force"].values[0, 0] for r in SerialExecutor().map(faulty.shared_task, [3, 1, 2], shared=1.0)]
    assert serial == [4.0, 2.0, 3.0]
    assert np.isnan(faulty.task(("nan", 0))["force"].values).any()
