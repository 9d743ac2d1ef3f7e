"""Reading a text file the way every reader needs it: errors name the file and line."""

from __future__ import annotations

import gzip
import re
import stat
from pathlib import Path

from workbench.errors import ParseError, WorkbenchError

#: The comment/info tag under which the project's writers keep what a format cannot say
#: (part names, roles, pivots, units), read back by the same format's reader.
META_TAG = "facewb-meta"
#: A decimal number's pattern: each text matches in exactly one way (no ``\d+\.?\d*``,
#: whose digits split many ways), so lines of them match in linear time.
NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
#: A decimal number as the text formats write it (``float()`` alone would take "1_0", " 1").
FLOAT = re.compile(NUMBER)
#: A non-finite number's spelling, refused by the readers with the line named.
NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.I)


def shorten(text: str, limit: int = 40) -> str:
    """``text`` cut to ``limit`` characters with "..." (a file's text echoed into a note)."""
    return text if len(text) <= limit else text[:limit - 3] + "..."


def read_bytes(path: Path) -> bytes:
    """The file's bytes; a device, pipe or folder is refused (``/dev/zero`` never ends).

    Raises
    ------
    WorkbenchError
        Naming the file: missing, not a regular file, or unreadable.
    """
    path = Path(path)
    try:
        if not stat.S_ISREG(path.stat().st_mode):
            raise WorkbenchError(f"{path}: not a regular file (a device, pipe or folder is "
                                 "not read)")
        return path.read_bytes()
    except FileNotFoundError:
        raise WorkbenchError(f"{path}: no such file") from None
    except OSError as e:
        raise WorkbenchError(f"{path}: cannot read ({e.strerror})") from None


def read_text(path: Path, *, latin1_fallback: bool = False, gzipped: bool = False) -> str:
    """The file's text: UTF-8 (a byte-order mark dropped), newlines as ``"\\n"``.

    Parameters
    ----------
    path
        The file.
    latin1_fallback
        Decode as Latin-1 when the bytes are not UTF-8 (OBJ comments and group
        names often are; the numbers are ASCII either way). Otherwise such a
        file is a :class:`~workbench.errors.ParseError` naming the line.
    gzipped
        Accept gzip-compressed content (VRML ``.wrz`` / ``.wrl.gz``).
    """
    data = read_bytes(path)
    if gzipped and data[:2] == b"\x1f\x8b":
        try:
            data = gzip.decompress(data)
        except (OSError, EOFError) as e:
            raise ParseError(path, None, "a complete gzip stream", str(e)) from None
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        if not latin1_fallback:
            line = data.count(b"\n", 0, e.start) + 1
            raise ParseError(path, line, "UTF-8 text", f"byte 0x{data[e.start]:02x}") from None
        text = data.decode("latin-1")
    return text.replace("\r\n", "\n").replace("\r", "\n")
