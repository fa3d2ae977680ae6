"""Kill -9 in the middle of a study, run it again: complete, nothing lost or computed twice, bit-identical."""

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SCRIPT = Path(__file__).with_name("run_field_study.py")
N_CHUNKS = 8


def _files(store: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(store.glob("chunks/*/*.nc"))}


def _run(store: Path) -> tuple[int, set[str]]:
    out = subprocess.run([sys.executable, str(SCRIPT), str(store)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    count, keys = out.stdout.split()[0], out.stdout.split()[1] if len(out.stdout.split()) > 1 else ""
    return int(count), set(filter(None, keys.split(",")))


def test_kill_at_a_random_chunk_then_resume(tmp_path):
    rng = np.random.default_rng(int.from_bytes(os.urandom(4), "little"))
    kill_after = int(rng.integers(1, N_CHUNKS - 1))  # committed chunks before the kill: 1 .. 6
    store = tmp_path / "killed"
    victim = subprocess.Popen([sys.executable, str(SCRIPT), str(store)], start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while len(list(store.glob("chunks/*/*.json"))) < kill_after:
        assert victim.poll() is None, victim.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    os.killpg(victim.pid, signal.SIGKILL)
    victim.wait()
    assert victim.returncode == -signal.SIGKILL
    survived = {p.stem for p in store.glob("chunks/*/*.json")}
    assert kill_after <= len(survived) < N_CHUNKS, f"killed after {len(survived)} chunks, too late to test"

    computed, keys = _run(store)
    assert keys.isdisjoint(survived)  # nothing stored before the kill is computed again
    assert keys | survived == {p.stem for p in store.glob("chunks/*/*.json")}
    assert len(keys | survived) == N_CHUNKS

    reference = tmp_path / "uninterrupted"
    _run(reference)
    # bit-identical stored results (compared by content: keys also hash the source, edited in a shared tree)
    assert sorted(_files(store).values()) == sorted(_files(reference).values())
    assert not any((store / "tmp").iterdir())
