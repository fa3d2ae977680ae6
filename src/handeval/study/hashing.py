"""Content-addressed cache keys: a SHA-256 of exactly what determines a result.

A key is the hash of a canonical JSON encoding of named parts. The encoding is
exact: floats are written with ``repr`` (shortest round-trip form), arrays by
dtype, shape and the SHA-256 of their C-ordered little-endian bytes, and frozen
dataclasses (designs, engine settings) field by field with their type name.
Every key also carries the versions of handeval and MuJoCo and a fingerprint of
the source code of the packages that compute results, so a code change never
serves a stale result.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from handeval.design.errors import DesignError

# Packages whose source determines stored results; edited code gives new keys.
COMPUTING_PACKAGES: tuple[str, ...] = ("design", "model", "statics", "field", "region", "study")

# Bumped when the meaning of a stored chunk changes without a code change elsewhere.
KEY_SCHEMA = 1


def canonical(value: Any) -> Any:
    """``value`` as JSON-ready data that two equal inputs always encode identically.

    Parameters
    ----------
    value : dataclass, numpy array, mapping, sequence, str, int, float, bool or None
        NaN and infinite floats are refused: they cannot be a key.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
        return {"__type__": type(value).__name__, **fields}
    if isinstance(value, np.ndarray):
        array = np.ascontiguousarray(value)
        if array.dtype.kind == "O":
            raise DesignError("cache key", repr(value)[:60], "a numeric array, not an object array")
        little = array.astype(array.dtype.newbyteorder("<"), copy=False)
        return {
            "__array__": little.dtype.str,
            "shape": list(array.shape),
            "sha256": hashlib.sha256(little.tobytes()).hexdigest(),
        }
    if isinstance(value, (np.generic,)):
        return canonical(value.item())
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise DesignError("cache key", value, "finite numbers only")
        return {"__float__": repr(value)}
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    raise DesignError("cache key", type(value).__name__, "dataclasses, arrays, numbers, strings and containers")


def code_fingerprint() -> str:
    """SHA-256 over the source files of :data:`COMPUTING_PACKAGES` (paths and contents)."""
    return package_fingerprint(COMPUTING_PACKAGES)


@functools.lru_cache(maxsize=4)
def package_fingerprint(packages: tuple[str, ...]) -> str:
    """SHA-256 over the source files of the handeval subpackages ``packages`` (paths and contents), e.g.
    ``("methods",)`` for a stored result that runs method 1, whose code is not in :data:`COMPUTING_PACKAGES`."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()


def versions() -> dict[str, str]:
    """The versions every key includes: handeval, MuJoCo, the code fingerprint and the key schema."""
    import mujoco

    from handeval._version import __version__

    return {
        "handeval": __version__,
        "mujoco": mujoco.__version__,
        "code": code_fingerprint(),
        "schema": str(KEY_SCHEMA),
    }


def cache_key(kind: str, **parts: Any) -> str:
    """The cache key (64 hex digits) of a result of ``kind`` determined by ``parts``.

    Parameters
    ----------
    kind : str
        What the result is, e.g. ``"finger-field-chunk"``; results of different
        kinds never share a key.
    **parts
        Exactly what determines the result (see :func:`canonical` for what may
        be passed). Leave out what does not (thread counts, batch sizes, the
        executor): adding it would only lose cache hits.
    """
    document = {"kind": kind, "versions": versions(), "parts": canonical(parts)}
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()
