"""Atomic file writes: write a temporary file beside the target, then ``os.replace`` it.

A reader (or a crash) never sees a half-written result: either the old file or the complete
new one is at ``path``. The temporary file lives in the target's folder (so that
``os.replace`` is a rename on one file system), is named ``.<name>.<random>.tmp``, is flushed
to disk (``fsync``) before the rename, the folder is fsynced after it, and the temporary is
removed when the writer raises. A process killed outright (SIGKILL) can leave a temporary
behind: ``msvi run`` removes them from its output folder when it next starts there
(:class:`msvi.safety.OutputFolder`). The new file gets the usual
permissions ``0o666 & ~umask`` (not the ``0o600`` of :func:`tempfile.mkstemp`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["atomic_path", "atomic_open", "atomic_write"]


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _read_umask()  # read once: os.umask is process-wide, changing it later races threads


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on normal exit it replaces ``path``.

    Whatever the body writes to the yielded path becomes ``path`` atomically when the body
    returns. If the body raises, the temporary file is removed and ``path`` (old contents or
    absent) is left untouched. Missing parent folders are created.
    """
    path = Path(path)
    if path.name in ("", ".", ".."):
        raise ValueError(f"not a file path: {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"the writer removed its temporary file {tmp} before the "
                                    f"replace of {path}")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.filename is None:
            exc.filename = str(path)     # say which output failed (a full disk: ENOSPC)
        raise
    _fsync_folder(path.parent)


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable: fsync the folder that holds it (where the system allows)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """``open`` for writing (mode ``"w"``, ``"wt"`` or ``"wb"``) whose result
    appears at ``path`` atomically when the ``with`` block ends without an exception."""
    if mode not in ("w", "wb", "wt"):
        raise ValueError(f"atomic_open supports the modes 'w', 'wt' and 'wb', got mode={mode!r}")
    if "b" not in mode:
        kwargs.setdefault("encoding", "utf-8")
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


def atomic_write(path: str | os.PathLike, writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp)`` to write a temporary file, then move it to ``path`` atomically.

    ``writer`` receives the temporary :class:`~pathlib.Path` (in ``path``'s folder) and must
    write the complete file there. Returns ``Path(path)``. If ``writer`` raises, nothing is
    left behind and an existing ``path`` keeps its old contents.
    """
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)
