"""The store: atomic chunks, corruption detected and redone, concurrent writers, gc and its lock."""

import hashlib
import subprocess
import sys
from pathlib import Path

import common
import pytest

from handeval.design.errors import DesignError
from handeval.study import SerialExecutor, StoreBusy, open_study
from handeval.study.store import ResultStore

SCRIPT = Path(__file__).with_name("run_field_study.py")


def _run(store, **kwargs):
    with open_study(store, name="t", executor=SerialExecutor(threads=1), quiet=True) as study:
        field = study.finger_field(common.design(), **common.field_kwargs(), **kwargs)
        return field, study.summaries[-1]


def _chunk_files(store: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(store.glob("chunks/*/*.nc"))}


def test_a_half_written_chunk_is_detected_and_redone(tmp_path):
    field, _ = _run(tmp_path)
    before = _chunk_files(tmp_path)
    victim = sorted(tmp_path.glob("chunks/*/*.nc"))[3]
    victim.write_bytes(victim.read_bytes()[:100])  # truncated, as a crash in mid-write would leave it
    orphan = sorted(tmp_path.glob("chunks/*/*.json"))[5]
    orphan.with_suffix(".nc").unlink()  # data gone, manifest left
    again, summary = _run(tmp_path)
    assert summary.chunks_repaired == 2 and summary.chunks_computed == 2
    assert again.dataset.identical(field.dataset)
    assert _chunk_files(tmp_path) == before


def test_concurrent_writers_do_not_corrupt_the_store(tmp_path):
    runs = [subprocess.Popen([sys.executable, str(SCRIPT), str(tmp_path)], stdout=subprocess.PIPE, text=True)
            for _ in range(2)]
    outputs = [r.communicate(timeout=300)[0] for r in runs]
    assert [r.returncode for r in runs] == [0, 0], outputs
    store = ResultStore.open(tmp_path)
    assert len(store.keys()) == 8
    for key in store.keys():
        assert store.lookup(key) is not None  # every checksum matches
    assert store.stats.repaired == 0
    assert not any((tmp_path / "tmp").iterdir())
    reference = tmp_path.parent / "reference"  # in a fresh process too: same code fingerprint as the writers
    subprocess.run([sys.executable, str(SCRIPT), str(reference)], check=True, capture_output=True, timeout=300)
    # Contents, not names: a key also hashes the source code, which may change between runs in a shared tree.
    assert sorted(_chunk_files(tmp_path).values()) == sorted(_chunk_files(reference).values())


def test_a_store_another_process_is_creating_opens(tmp_path):
    # The moment between another process's folders and its marker (the race the concurrent writers hit).
    for sub in ("chunks", "studies", "tmp"):
        (tmp_path / sub).mkdir()
    store = ResultStore.open(tmp_path)
    assert store.keys() == [] and (tmp_path / "store.json").exists()
    (tmp_path / "figure.png").write_bytes(b"")
    other = tmp_path.parent / "other"
    other.mkdir()
    (other / "chunks").mkdir()
    (other / "figure.png").write_bytes(b"")
    with pytest.raises(DesignError, match="other files"):
        ResultStore.open(other)


def test_gc_keeps_what_a_study_uses_and_refuses_while_one_runs(tmp_path):
    _run(tmp_path)
    store = ResultStore.open(tmp_path)
    kept = set(store.keys())
    stray = "f" * 64
    store.commit(stray, next(iter([store.lookup(k)[1] for k in sorted(kept)[:1]])), stage="old", points=16)
    with store.session():
        with pytest.raises(StoreBusy, match="no study is running"):
            store.gc()
    report = store.gc()
    assert report.removed == [stray] and report.kept == 8
    assert set(store.keys()) == kept
