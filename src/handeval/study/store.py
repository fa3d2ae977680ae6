"""The result store: one directory of content-addressed chunks, written atomically.

Layout (``docs/studies.md`` documents it for users)::

    DIR/
      store.json                 {"format": "handeval-store", "version": 1}
      .lock                      fcntl lock: studies hold it shared, gc exclusive
      .commit.lock               fcntl lock held while one chunk is committed
      chunks/ab/<key>.nc         a result: an xarray Dataset as netCDF-4 (h5netcdf)
      chunks/ab/<key>.json       its manifest, written last: key, stage, label,
                                 sha256 and size of the .nc, points, flags; or a
                                 recorded failure (no .nc)
      studies/<name>.json        the keys a study uses (the roots for gc)
      tmp/                       files being written (pid and host in the name)

A chunk is committed by writing ``tmp/*.nc``, fsync, rename into ``chunks/``,
then the same for its manifest. A chunk counts as stored only when its
manifest exists and the SHA-256 of its ``.nc`` matches; anything else (a
kill between the two renames, a truncated file) is detected on read, removed
and computed again.

Concurrency: any number of studies may write into one store at once. Each
holds a shared lock on ``.lock`` for its whole run; commits are serialised by
``.commit.lock``, and a chunk already committed by another study is kept (the
two are identical: a chunk is a pure function of its key). ``gc`` needs the
exclusive lock and refuses while a study runs.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import shutil
import socket
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

from handeval.design.errors import DesignError

STORE_FORMAT = "handeval-store"
STORE_VERSION = 1
MARKER = "store.json"
# What a store directory holds before its marker is written: another process may be creating the
# same store at this moment (its folders exist, its marker not yet), so these are not "other files".
# "store" is an output folder's store, opened instead.
_LAYOUT = frozenset({"chunks", "studies", "tmp", ".lock", ".commit.lock", "store"})


class StoreBusy(DesignError):
    """The store is locked by a running study (``gc`` needs it alone); the CLI prints one line, exit 2."""

    def __init__(self, root: Path):
        super().__init__("store", str(root), "a store no study is running in (one is; try again when it has finished)")


@dataclass(frozen=True)
class ChunkRecord:
    """A committed chunk's manifest.

    Attributes
    ----------
    key : str
        The cache key (64 hex digits).
    stage, label : str
        Which stage wrote it and a human-readable description.
    points : int
        How many points (simulations) the chunk holds.
    flags : dict of str to int
        Flagged points by reason (see :func:`handeval.study.stage.count_flags`).
    sha256 : str or None
        Of the ``.nc`` file; None for a recorded failure.
    size : int
        Bytes of the ``.nc`` file.
    failure : str or None
        For a task that raised: its error, one line. The chunk has no data.
    created : float
        Unix time of the commit.
    """

    key: str
    stage: str
    label: str
    points: int
    flags: dict[str, int]
    sha256: str | None
    size: int
    failure: str | None = None
    created: float = 0.0

    def to_json(self) -> str:
        return json.dumps(self.__dict__, sort_keys=True, indent=1)

    @classmethod
    def from_json(cls, text: str) -> "ChunkRecord":
        data = json.loads(text)
        return cls(**data)


def _fsync_write(path: Path, data: bytes) -> None:
    with open(path, "wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def dataset_bytes(dataset: Any) -> bytes:
    """A Dataset as netCDF-4 bytes (h5netcdf); deterministic: same data, same bytes."""
    buffer = io.BytesIO()
    dataset.to_netcdf(buffer, engine="h5netcdf")
    return buffer.getvalue()


def dataset_from_bytes(data: bytes) -> Any:
    """Load (fully, into memory) a Dataset written by :func:`dataset_bytes`."""
    import xarray as xr

    return xr.load_dataset(io.BytesIO(data), engine="h5netcdf")


def _check_key(key: str) -> None:
    if len(key) != 64 or any(c not in "0123456789abcdef" for c in key):
        raise DesignError("key", key, "a cache key of 64 lower-case hex digits")


@dataclass
class StoreStats:
    """What one process did to a store (counters, for tests and reports)."""

    committed: int = 0
    already_present: int = 0
    repaired: int = 0
    loaded: int = 0


class ResultStore:
    """A content-addressed store of result chunks in one directory.

    Use :meth:`open` (creates the directory) or :meth:`locate` (an existing
    store, or an output folder holding one under ``store/``).
    """

    def __init__(self, root: Path):
        self.root = Path(root)
        self.stats = StoreStats()
        self._session_lock: Any = None

    # --- opening --------------------------------------------------------------
    @classmethod
    def open(cls, root: str | os.PathLike[str]) -> "ResultStore":
        """Open the store at ``root``, creating it (and its parents) if needed."""
        path = Path(root)
        if path.exists() and not path.is_dir():
            raise DesignError("store", str(path), "a directory")
        marker = path / MARKER
        if path.is_dir() and not marker.exists():
            if (path / "store" / MARKER).exists():
                return cls.open(path / "store")
            if any(p.name not in _LAYOUT for p in path.iterdir()):
                raise DesignError("store", str(path), "an empty directory or a handeval store (it has other files)")
        for sub in ("chunks", "studies", "tmp"):
            (path / sub).mkdir(parents=True, exist_ok=True)
        if not marker.exists():
            tmp = path / "tmp" / f"{MARKER}.{os.getpid()}.{uuid.uuid4().hex}"
            _fsync_write(tmp, json.dumps({"format": STORE_FORMAT, "version": STORE_VERSION}).encode())
            os.replace(tmp, marker)
        cls._check_marker(marker)
        return cls(path)

    @classmethod
    def locate(cls, root: str | os.PathLike[str]) -> "ResultStore":
        """An existing store at ``root`` or at ``root/store``; :class:`DesignError` if there is none."""
        path = Path(root)
        for candidate in (path, path / "store"):
            if (candidate / MARKER).exists():
                cls._check_marker(candidate / MARKER)
                return cls(candidate)
        raise DesignError("store", str(path), f"a handeval store (a directory with {MARKER})")

    @staticmethod
    def _check_marker(marker: Path) -> None:
        try:
            data = json.loads(marker.read_text())
        except (OSError, ValueError) as error:
            raise DesignError("store", str(marker), f"a readable {MARKER} ({error})") from None
        if data.get("format") != STORE_FORMAT or data.get("version") != STORE_VERSION:
            raise DesignError("store", str(marker.parent), f"a {STORE_FORMAT} version {STORE_VERSION}")

    # --- locks ----------------------------------------------------------------
    @contextlib.contextmanager
    def _flock(self, name: str, mode: int, *, blocking: bool = True) -> Iterator[None]:
        with open(self.root / name, "a+") as handle:
            try:
                fcntl.flock(handle.fileno(), mode | (0 if blocking else fcntl.LOCK_NB))
            except BlockingIOError:
                raise StoreBusy(self.root) from None
            try:
                yield
            finally:
                fcntl.flock(handle.fileno(), fcntl.LOCK_UN)

    @contextlib.contextmanager
    def session(self) -> Iterator["ResultStore"]:
        """Hold the shared study lock: concurrent studies may write, ``gc`` must wait."""
        with self._flock(".lock", fcntl.LOCK_SH):
            self._clean_tmp()
            yield self

    @contextlib.contextmanager
    def exclusive(self) -> Iterator["ResultStore"]:
        """Hold the exclusive lock (for gc); :class:`StoreBusy` if a study is running."""
        with self._flock(".lock", fcntl.LOCK_EX, blocking=False):
            yield self

    # --- paths ----------------------------------------------------------------
    def _chunk_paths(self, key: str) -> tuple[Path, Path]:
        _check_key(key)
        folder = self.root / "chunks" / key[:2]
        return folder / f"{key}.nc", folder / f"{key}.json"

    def _tmp(self, suffix: str) -> Path:
        return self.root / "tmp" / f"{os.getpid()}.{_host()}.{uuid.uuid4().hex}{suffix}"

    def _clean_tmp(self) -> None:
        """Remove temporary files left by processes of this host that no longer exist."""
        for path in (self.root / "tmp").iterdir():
            parts = path.name.split(".")
            if len(parts) < 3 or not parts[0].isdigit() or parts[1] != _host():
                continue
            pid = int(parts[0])
            if pid != os.getpid() and not _pid_alive(pid):
                path.unlink(missing_ok=True)

    # --- reading --------------------------------------------------------------
    def record(self, key: str) -> ChunkRecord | None:
        """The manifest of ``key``, or None if it is not committed (or unreadable)."""
        _, manifest = self._chunk_paths(key)
        try:
            return ChunkRecord.from_json(manifest.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError):
            return None

    def lookup(self, key: str) -> tuple[ChunkRecord, Any] | None:
        """The record and Dataset (None for a recorded failure) of ``key``, if validly stored.

        A chunk whose data is missing, or whose checksum does not match its
        manifest, is removed (counted in :attr:`stats` ``.repaired``) and None
        is returned, so that it is computed again.
        """
        data_path, manifest = self._chunk_paths(key)
        record = self.record(key)
        if record is None:
            if manifest.exists() or data_path.exists():
                self._discard(key)
            return None
        if record.failure is not None:
            return record, None
        try:
            data = data_path.read_bytes()
        except FileNotFoundError:
            data = b""
        if hashlib.sha256(data).hexdigest() != record.sha256:
            self._discard(key)
            return None
        self.stats.loaded += 1
        return record, dataset_from_bytes(data)

    def _discard(self, key: str) -> None:
        data_path, manifest = self._chunk_paths(key)
        with self._flock(".commit.lock", fcntl.LOCK_EX):
            if self._valid_unlocked(key):
                return  # another writer committed it meanwhile
            manifest.unlink(missing_ok=True)
            data_path.unlink(missing_ok=True)
            self.stats.repaired += 1

    def _valid_unlocked(self, key: str) -> bool:
        data_path, _ = self._chunk_paths(key)
        record = self.record(key)
        if record is None:
            return False
        if record.failure is not None:
            return True
        try:
            return hashlib.sha256(data_path.read_bytes()).hexdigest() == record.sha256
        except FileNotFoundError:
            return False

    def keys(self) -> list[str]:
        """Keys with a manifest, sorted (validity is checked on :meth:`lookup`)."""
        return sorted(p.stem for p in (self.root / "chunks").glob("*/*.json"))

    def records(self) -> list[ChunkRecord]:
        out = []
        for key in self.keys():
            record = self.record(key)
            if record is not None:
                out.append(record)
        return out

    # --- writing --------------------------------------------------------------
    def commit(
        self,
        key: str,
        dataset: Any | None,
        *,
        stage: str,
        label: str = "",
        points: int = 0,
        flags: dict[str, int] | None = None,
        failure: str | None = None,
    ) -> ChunkRecord:
        """Store ``dataset`` (a Dataset or its netCDF bytes; or a ``failure``) under ``key`` atomically.

        Returns the chunk's record.

        If the key is already validly committed (by another study), that copy
        is kept and its record returned.
        """
        data_path, manifest = self._chunk_paths(key)
        if dataset is None:
            data = b""
        elif isinstance(dataset, bytes):
            data = dataset
        else:
            data = dataset_bytes(dataset)
        record = ChunkRecord(
            key=key,
            stage=stage,
            label=label,
            points=int(points),
            flags={k: int(v) for k, v in sorted((flags or {}).items())},
            sha256=None if failure is not None else hashlib.sha256(data).hexdigest(),
            size=len(data) if failure is None else 0,
            failure=failure,
            created=time.time(),
        )
        tmp_data = self._tmp(".nc")
        tmp_manifest = self._tmp(".json")
        if failure is None:
            _fsync_write(tmp_data, data)
        _fsync_write(tmp_manifest, record.to_json().encode())
        data_path.parent.mkdir(parents=True, exist_ok=True)
        with self._flock(".commit.lock", fcntl.LOCK_EX):
            if self._valid_unlocked(key):
                tmp_data.unlink(missing_ok=True)
                tmp_manifest.unlink(missing_ok=True)
                self.stats.already_present += 1
                existing = self.record(key)
                assert existing is not None
                return existing
            manifest.unlink(missing_ok=True)  # a stale manifest must never describe new data
            if failure is None:
                os.replace(tmp_data, data_path)
            else:
                data_path.unlink(missing_ok=True)
            os.replace(tmp_manifest, manifest)
            _fsync_dir(manifest.parent)
        self.stats.committed += 1
        return record

    # --- studies (gc roots) ------------------------------------------------------
    def set_study_keys(self, study: str, keys: list[str], *, meta: dict[str, Any] | None = None) -> None:
        """Record the keys study ``study`` uses (replacing its earlier record); gc keeps them."""
        name = _study_file_name(study)
        document = {"study": study, "keys": sorted(set(keys)), "updated": time.time(), **(meta or {})}
        tmp = self._tmp(".json")
        _fsync_write(tmp, json.dumps(document, indent=1).encode())
        os.replace(tmp, self.root / "studies" / name)

    def studies(self) -> dict[str, dict[str, Any]]:
        out = {}
        for path in sorted((self.root / "studies").glob("*.json")):
            try:
                document = json.loads(path.read_text())
            except (OSError, ValueError):
                continue
            out[document.get("study", path.stem)] = document
        return out

    def gc(self, *, failures: bool = False, dry_run: bool = False) -> "GcReport":
        """Remove chunks no study refers to, broken chunks and stale temporary files.

        Parameters
        ----------
        failures : bool
            Also remove recorded failures, so that the next run retries them.
        dry_run : bool
            Only report what would be removed.

        Raises :class:`StoreBusy` while a study holds the store.
        """
        report = GcReport()
        with self.exclusive():
            referenced: set[str] = set()
            for document in self.studies().values():
                referenced.update(document.get("keys", []))
            for path in (self.root / "tmp").iterdir():
                report.tmp_files += 1
                if not dry_run:
                    path.unlink(missing_ok=True)
            folders = sorted(p for p in (self.root / "chunks").iterdir() if p.is_dir())
            for folder in folders:
                stems = {p.stem for p in folder.iterdir() if p.suffix in (".nc", ".json")}
                for key in sorted(stems):
                    record = self.record(key)
                    broken = record is None or not self._valid_unlocked(key)
                    failed = record is not None and record.failure is not None
                    unreferenced = key not in referenced
                    if broken or unreferenced or (failures and failed):
                        size = sum(p.stat().st_size for p in self._chunk_paths(key) if p.exists())
                        report.removed.append(key)
                        report.bytes += size
                        if not dry_run:
                            for p in self._chunk_paths(key):
                                p.unlink(missing_ok=True)
                    else:
                        report.kept += 1
                if not dry_run and folder.exists() and not any(folder.iterdir()):
                    folder.rmdir()
        return report

    def total_bytes(self) -> int:
        return sum(p.stat().st_size for p in (self.root / "chunks").glob("*/*") if p.is_file())

    def copy_chunk(self, key: str, destination: Path) -> None:
        """Copy one chunk's netCDF file out of the store (for inspection)."""
        data_path, _ = self._chunk_paths(key)
        shutil.copyfile(data_path, destination)


@dataclass
class GcReport:
    """What :meth:`ResultStore.gc` removed (or would remove)."""

    removed: list[str] = field(default_factory=list)
    kept: int = 0
    bytes: int = 0
    tmp_files: int = 0


def _study_file_name(study: str) -> str:
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in study).strip(".")
    if not safe:
        raise DesignError("study", study, "a study name with at least one letter or digit")
    digest = hashlib.sha256(study.encode()).hexdigest()[:8]
    return f"{safe}-{digest}.json"


def _host() -> str:
    return "".join(c if c.isalnum() else "-" for c in socket.gethostname()) or "host"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
