"""The speech package's data files (``workbench/speech/data/*.csv``): a checked CSV reader.

Each file is the project's own table (its header comment says which facts it was built from);
lines starting with ``#`` are comments. A malformed file raises a
:class:`~workbench.errors.ParseError` naming the file and line.
"""

from __future__ import annotations

import csv
import io
from importlib import resources

from workbench.errors import ParseError

#: How the package data files are named in errors.
DATA = "workbench/speech/data/"


def read_rows(name: str, columns: tuple[str, ...]) -> list[tuple[int, dict[str, str]]]:
    """Rows of a data file as ``(1-based line number, {column: text})``.

    Raises
    ------
    ParseError
        The header is not ``columns`` or a row has another number of fields.
    """
    text = resources.files(__package__).joinpath("data", name).read_text(encoding="utf-8")
    numbered = [(n, ln) for n, ln in enumerate(text.splitlines(), 1)
                if ln.strip() and not ln.startswith("#")]
    if not numbered:
        raise ParseError(DATA + name, None, "header " + ",".join(columns), "an empty file")
    rows = list(csv.reader(io.StringIO("\n".join(ln for _, ln in numbered))))
    if tuple(rows[0]) != columns:
        raise ParseError(DATA + name, numbered[0][0], "header " + ",".join(columns),
                         ",".join(rows[0]))
    out = []
    for (line, _), row in zip(numbered[1:], rows[1:], strict=True):
        if len(row) != len(columns):
            raise ParseError(DATA + name, line, f"{len(columns)} fields", ",".join(row))
        out.append((line, dict(zip(columns, row, strict=True))))
    return out


def number(name: str, line: int, text: str, what: str, kind: type = float) -> float:
    """``text`` as a number (``kind`` int or float), or a ParseError naming ``what``."""
    try:
        return kind(text)
    except ValueError:
        raise ParseError(DATA + name, line, what, text) from None
