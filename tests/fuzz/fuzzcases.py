"""Seeded mutations of real files, and the check every fuzzed read must pass.

A case is ``(seed file, case number)``; its random generator is seeded from both, so a
failure names everything needed to replay it (:func:`mutate` with the same numbers).
``FACEWB_FUZZ_CASES`` sets the number of cases per seed file (default 6, ``make fuzz``
runs 200).
"""

from __future__ import annotations

import os
import random
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench.errors import WorkbenchError

#: Cases per seed file (big seed files run a sixth of them, at least one).
CASES = int(os.environ.get("FACEWB_FUZZ_CASES", "6"))

#: Numbers a hostile file would put in place of a value.
HOSTILE_NUMBERS = (
    "nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e999", "3e38", "1e-320", "0x1F",
    "99999999999999999999999999999", "1" * 40, "1_000", "1e", ".", "-", "+-1", "\x00",
    "1234" * 8 + "x", "\x1f", "１２",
)


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _flip(data: bytes, rng: random.Random) -> bytes:
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        if b:
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
    return bytes(b)


def _truncate(data: bytes, rng: random.Random) -> bytes:
    return data[:rng.randrange(len(data) + 1)]


def _hostile_number(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    words = lines[i].split(b" ")
    j = rng.randrange(len(words))
    words[j] = rng.choice(HOSTILE_NUMBERS).encode()
    lines[i] = b" ".join(words)
    return b"\n".join(lines)


def _duplicate_line(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return b"\n".join(lines)


def _delete_line(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    del lines[rng.randrange(len(lines))]
    return b"\n".join(lines)


def _garbage(data: bytes, rng: random.Random) -> bytes:
    at = rng.randrange(len(data) + 1)
    junk = bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
    return data[:at] + junk + data[at:]


def _long_line(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    at = rng.randrange(len(lines) + 1)
    piece = rng.choice((b"1234 ", b"9", b"x", b"1.5e3 "))
    lines.insert(at, piece * rng.choice((1000, 20000)))
    return b"\n".join(lines)


#: name -> mutation of a file's bytes.
MUTATIONS: dict[str, Callable[[bytes, random.Random], bytes]] = {
    "flip": _flip,
    "truncate": _truncate,
    "hostile-number": _hostile_number,
    "duplicate-line": _duplicate_line,
    "delete-line": _delete_line,
    "garbage": _garbage,
    "long-line": _long_line,
}


def mutate(data: bytes, seed_name: str, case: int) -> tuple[bytes, list[str]]:
    """``data`` with 1-3 mutations chosen by ``(seed_name, case)``; also their names."""
    rng = random.Random(zlib.crc32(seed_name.encode()) * 1_000_003 + case)
    applied = []
    for _ in range(rng.randint(1, 3)):
        name = rng.choice(sorted(MUTATIONS))
        data = MUTATIONS[name](data, rng)
        applied.append(name)
    return data, applied


def check_model(model) -> None:
    """A model that was read must be usable: finite coordinates, faces inside their part."""
    for part in model.parts.values():
        assert np.isfinite(part.vertices).all(), part.name
        if part.n_faces:
            assert part.faces.min() >= 0 and part.faces.max() < part.n_vertices, part.name


def check_points(points) -> None:
    """Feature points that were read have finite positions and non-negative vertices."""
    for fp in points.values():
        if fp.position is not None:
            assert np.isfinite(np.asarray(fp.position, dtype=float)).all(), fp.id
        if fp.vertex is not None:
            assert fp.vertex >= 0, fp.id


def run_case(path: Path, read: Callable[[Path], object], check: Callable[[object], None]) -> str:
    """Read one fuzzed file: ``"ok"`` or ``"refused"``; anything else raises AssertionError.

    A refusal must be a :class:`WorkbenchError` whose message names the file.
    """
    try:
        result = read(path)
    except WorkbenchError as exc:
        assert path.name in str(exc), f"error does not name the file: {exc}"
        return "refused"
    check(result)
    return "ok"
