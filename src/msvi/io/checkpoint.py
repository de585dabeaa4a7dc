"""Checkpoints of long time-stepping runs: a :class:`~msvi.lie.MarchState` in one ``.npz``.

The file holds the march state (every level computed so far and the march's carried
momentum) and the TOML text of the configuration that produced it, so that a resumed run
can refuse a checkpoint of another configuration. It is written atomically (a crash leaves
the previous checkpoint intact) and read back without pickles. A SHA-256 checksum of every
array (name, dtype, shape and bytes) is stored beside them as ``checksum``, and the SHA-256
of the whole file as its zip archive comment (its last 76 bytes); a file that is truncated,
empty, not a checkpoint, or altered by as little as one byte is refused on reading with a
``ValueError`` that says why. The state of a rectangle
march (:class:`~msvi.lie.rectangle_marching.RectangleMarchState`) is marked by its array
``cell = "rectangle"`` and read back as one, with its quadrature.
"""

from __future__ import annotations

import hashlib
import io
import os
from pathlib import Path

import numpy as np

from ..lie.marching import MarchState
from ..lie.rectangle_marching import RectangleMarchState
from .atomic import atomic_path

__all__ = ["write_checkpoint", "read_checkpoint"]


def write_checkpoint(path: str | os.PathLike, state: MarchState, config_toml: str,
                     version: str) -> Path:
    """Write ``state`` and the configuration text to ``path`` (atomic)."""
    path = Path(path)
    arrays = {"config_toml": np.asarray(config_toml), "msvi_version": np.asarray(version),
              **state.arrays()}
    arrays["checksum"] = np.asarray(checksum(arrays))
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(_sealed(buffer.getvalue()))
            fh.flush()
    return path


_SEAL = b"msvi-sha256:"
_SEAL_SIZE = len(_SEAL) + 64


def _sealed(data: bytes) -> bytes:
    """The zip archive ``data`` with the SHA-256 of all its other bytes as its archive
    comment (the last bytes of the file), so that any altered byte is detected."""
    if data[-22:-18] != b"PK\x05\x06" or data[-2:] != b"\0\0":
        raise ValueError("unexpected zip layout from numpy.savez")
    head = data[:-2] + _SEAL_SIZE.to_bytes(2, "little")
    return head + _SEAL + hashlib.sha256(head).hexdigest().encode()


def _unsealed(raw: bytes, path: Path) -> bytes:
    """``raw`` checked against its seal (see :func:`_sealed`)."""
    if len(raw) < 22 + _SEAL_SIZE:
        raise ValueError(f"cannot read the checkpoint {path}: {len(raw)} bytes, empty or "
                         f"truncated")
    head, seal = raw[:-_SEAL_SIZE], raw[-_SEAL_SIZE:]
    if not seal.startswith(_SEAL):
        raise ValueError(f"cannot read the checkpoint {path}: no msvi seal at its end "
                         f"(truncated, or not written by this msvi)")
    if hashlib.sha256(head).hexdigest().encode() != seal[len(_SEAL):]:
        raise ValueError(f"{path}: the file's checksum does not match (it was altered or "
                         f"damaged)")
    return raw

def checksum(arrays: dict) -> str:
    """SHA-256 (hex) of the arrays but ``checksum``: names in order, dtypes, shapes, bytes."""
    h = hashlib.sha256()
    for name in sorted(k for k in arrays if k != "checksum"):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def read_checkpoint(path: str | os.PathLike) -> tuple[MarchState, str]:
    """``(state, config_toml)`` of a checkpoint written by :func:`write_checkpoint`: a
    :class:`RectangleMarchState` when the file holds ``cell = "rectangle"``, else a
    :class:`MarchState`."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read the checkpoint {path}: {exc.strerror or exc}") from None
    raw = _unsealed(raw, path)
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except Exception as exc:   # zipfile.BadZipFile, EOFError, OSError, ValueError, ...
        raise ValueError(f"cannot read the checkpoint {path}: {type(exc).__name__}: "
                         f"{exc or 'empty or truncated'}") from None
    if "config_toml" not in arrays:
        raise ValueError(f"{path} is not an msvi checkpoint (no configuration inside)")
    if "checksum" not in arrays:
        raise ValueError(f"{path} has no checksum (not written by this msvi)")
    if str(arrays["checksum"]) != checksum(arrays):
        raise ValueError(f"{path}: the checksum of its arrays does not match (the file was "
                         f"altered or damaged)")
    kind = RectangleMarchState if "cell" in arrays else MarchState
    try:
        state = kind.from_arrays(arrays)
    except Exception as exc:
        raise ValueError(f"{path}: {type(exc).__name__}: {exc}") from None
    return state, str(arrays["config_toml"])
