"""Writing files so that a reader never sees half of one.

Every writer in the workbench goes through :func:`atomic_write`: the data goes
to a temporary file in the destination directory, which is renamed over the
target only when writing finished without an exception.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from workbench.errors import WorkbenchError


def _cannot_write(path: Path, exc: OSError) -> WorkbenchError:
    """The error for ``path`` itself, not for the hidden temporary file beside it."""
    return WorkbenchError(f"{path}: cannot write it ({exc.strerror or exc})")


def _temporary(path: Path, prefix: str, suffix: str) -> tuple[int, str]:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(21, "it is a folder")
        return tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def _replace(tmp: str | Path, path: Path) -> None:
    try:
        os.replace(tmp, path)
    except OSError as exc:
        raise _cannot_write(path, exc) from None


def _umask_mode() -> int:
    # mkstemp creates files readable by the owner only; a finished output file
    # should get the permissions a plain open() would give it.
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_write(
    path: str | os.PathLike[str], mode: str = "w", encoding: str | None = "utf-8", newline=None
) -> Iterator[IO]:
    """Open a temporary file next to ``path``; rename it to ``path`` on success.

    Parameters
    ----------
    path
        Final destination.
    mode
        ``"w"`` (text) or ``"wb"`` (binary).
    encoding, newline
        As for :func:`open`, text mode only.

    Examples
    --------
    >>> with atomic_write("out.txt") as fh:  # doctest: +SKIP
    ...     fh.write("complete or nothing")
    """
    if mode not in ("w", "wb"):
        raise ValueError("atomic_write supports modes 'w' and 'wb'")
    path = Path(path)
    fd, tmp = _temporary(path, f".{path.name}.", ".part")
    os.chmod(tmp, _umask_mode())
    try:
        if "b" in mode:
            fh = os.fdopen(fd, mode)
        else:
            fh = os.fdopen(fd, mode, encoding=encoding, newline=newline)
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        _replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Give a temporary path next to ``path`` for tools that write by file name.

    The temporary file is renamed to ``path`` on success and removed on
    failure (used for images and videos written by VTK or ffmpeg).
    """
    path = Path(path)
    fd, tmp = _temporary(path, f".{path.stem}.", suffix or path.suffix)
    os.close(fd)
    os.chmod(tmp, _umask_mode())
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if not tmp_path.exists() or tmp_path.stat().st_size == 0:
            raise OSError(f"nothing was written to {path}")
        _replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise
