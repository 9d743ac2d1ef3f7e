"""Writing files so that a reader never sees half of one.

Every writer in the workbench goes through :func:`atomic_write`: the data goes
to a temporary file in the destination directory, which is renamed over the
target only when writing finished without an exception and no stop signal
came (:mod:`workbench.interrupts`).

A run killed outright (SIGKILL, a power cut) cannot remove its temporary
file. Each writer therefore holds an advisory lock (``flock``) on its
temporary file while it writes; the kernel drops the lock when the process
dies, and the next write to the same target removes the unlocked
temporaries of earlier runs (:func:`remove_stale`). A temporary still locked
belongs to a run in progress and is left alone.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from workbench import interrupts
from workbench.errors import WorkbenchError

try:  # POSIX; elsewhere temporaries are not locked and stale ones are not removed
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

# tempfile.mkstemp's random part: 8 characters of this alphabet.
_RANDOM = r"[a-z0-9_]{8}"


def _cannot_write(path: Path, exc: OSError) -> WorkbenchError:
    """The error for ``path`` itself, not for the hidden temporary file beside it."""
    return WorkbenchError(f"{path}: cannot write it ({exc.strerror or exc})")


def _lock(fd: int) -> bool:
    """Take the lock on ``fd`` without waiting; False when another process holds it."""
    if fcntl is None:  # pragma: no cover
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


def remove_stale(folder: Path, prefix: str, suffix: str) -> list[Path]:
    """Remove the temporaries ``prefix + 8 random characters + suffix`` no process writes.

    Parameters
    ----------
    folder
        The target's folder.
    prefix, suffix
        The names :func:`atomic_write` / :func:`atomic_path` give a target's
        temporaries.

    Returns
    -------
    list of Path
        The files (and folders, see :func:`temporary_folder`) removed: their
        writers died without cleaning up.
    """
    if fcntl is None:  # pragma: no cover
        return []
    pattern = re.compile(re.escape(prefix) + _RANDOM + re.escape(suffix))
    removed = []
    try:
        names = [e.name for e in os.scandir(folder) if pattern.fullmatch(e.name)]
    except OSError:
        return []
    for name in names:
        stale = folder / name
        try:
            fd = os.open(stale, os.O_RDONLY | os.O_NOFOLLOW)
        except OSError:
            continue  # gone already, or not a file we can open
        try:
            if _lock(fd) and not os.path.islink(stale):
                if os.path.isdir(stale):
                    shutil.rmtree(stale)
                else:
                    os.unlink(stale)
                removed.append(stale)
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed


@contextlib.contextmanager
def temporary_folder(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A new, locked, empty folder beside ``path`` for outputs that are many files.

    The folder (``.NAME.XXXXXXXX``) is removed at the end whatever happens (move its
    files into place, or rename it over ``path``, before the block ends); the unlocked
    folders of earlier runs killed outright are removed first, as for
    :func:`atomic_path`. Used for the PNG frames of ``facewb animate -o FOLDER``.
    """
    path = Path(path)
    prefix = f".{path.name}."
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(path.parent, prefix, "")
        tmp = Path(tempfile.mkdtemp(prefix=prefix, dir=path.parent))
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    lock_fd = os.open(tmp, os.O_RDONLY)
    _lock(lock_fd)
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        os.close(lock_fd)


def _temporary(path: Path, prefix: str, suffix: str) -> tuple[int, str, int]:
    """A new locked temporary beside ``path``: (fd, name, lock fd), stale ones removed first."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(21, "it is a folder")
        remove_stale(path.parent, prefix, suffix)
        fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    except OSError as exc:
        raise _cannot_write(path, exc) from None
    # A second descriptor of the same open file keeps the lock until the rename,
    # whoever closes the first one.
    lock_fd = os.dup(fd)
    _lock(lock_fd)
    return fd, tmp, lock_fd


def _replace(tmp: str | Path, path: Path) -> None:
    interrupts.check()  # a stop signal swallowed on the way must not replace the target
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
    fd, tmp, lock_fd = _temporary(path, f".{path.name}.", ".part")
    try:
        os.chmod(tmp, _umask_mode())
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
    finally:
        os.close(lock_fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = "") -> Iterator[Path]:
    """Give a temporary path next to ``path`` for tools that write by file name.

    The temporary file is renamed to ``path`` on success and removed on
    failure (used for images and videos written by VTK or ffmpeg).
    """
    path = Path(path)
    fd, tmp, lock_fd = _temporary(path, f".{path.stem}.", suffix or path.suffix)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        os.chmod(tmp, _umask_mode())
        yield tmp_path
        if not tmp_path.exists() or tmp_path.stat().st_size == 0:
            raise OSError(f"nothing was written to {path}")
        _replace(tmp_path, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise
    finally:
        os.close(lock_fd)
