"""The workbench's viseme and expression library: FAP 1 and FAP 2 as low-level FAP values.

MPEG-4 names the 15 visemes and 7 expressions but leaves their shapes to the decoder.
The workbench's own shapes live in package data (``data/viseme_faps.csv``,
``data/expression_faps.csv``; their header comments say how the numbers were chosen):
each viseme / expression is a set of low-level FAP values (FAPU, AU for angles) at
full weight. This module only reads and checks them; blending (``viseme_blend``,
expression intensities) is arithmetic of :mod:`workbench.animation.motion`.
"""

from __future__ import annotations

import functools

import numpy as np

from workbench.errors import ParseError
from workbench.mpeg4 import tables

#: Length of a value row: index = FAP number 0..68 (0, 1, 2 unused), like ``FapFrame.values``.
SLOTS = 69

_DATA = "workbench/mpeg4/data/"


def _load(file: str, kind: str, lookup, count: int) -> np.ndarray:
    cols = (kind, "name", "fap", "fap_name", "value")
    table = np.zeros((count, SLOTS))
    seen: set[tuple[int, int]] = set()
    for line, r in tables._read(file, cols):
        where = (_DATA + file, line)
        number = tables._int(r[kind], file, line, f"{kind} number")
        if not 0 <= number < count:
            raise ParseError(*where, f"{kind} number 0..{count - 1}", r[kind])
        rec = lookup(number)
        if r["name"] != rec.name:
            raise ParseError(*where, f"{kind} {number} named {rec.name!r}", r["name"])
        f = tables._int(r["fap"], file, line, "FAP number")
        if not 3 <= f <= 68:
            raise ParseError(*where, "a low-level FAP number 3..68", r["fap"])
        fap = tables.fap(f)
        if r["fap_name"] != fap.name:
            raise ParseError(*where, f"FAP {f} named {fap.name!r}", r["fap_name"])
        try:
            value = float(r["value"])
        except ValueError:
            raise ParseError(*where, "a FAP value (number)", r["value"]) from None
        lo, hi = fap.iframe_range
        if not (np.isfinite(value) and lo <= value <= hi):
            raise ParseError(*where, f"a value of FAP {f} in its I-frame range {lo}..{hi}",
                             r["value"])
        if fap.direction == "U" and value < 0:
            raise ParseError(*where, f"FAP {f} is unidirectional: a value >= 0", r["value"])
        if (number, f) in seen:
            raise ParseError(*where, f"one row per {kind} and FAP", f"FAP {f} again")
        seen.add((number, f))
        table[number, f] = value
    table.setflags(write=False)
    return table


@functools.cache
def viseme_matrix() -> np.ndarray:
    """All visemes as FAP values.

    Returns
    -------
    numpy.ndarray
        (15, 69) float64, read-only: row = viseme number 0..14, column = FAP
        number (columns 0-2 are 0), values in FAPU (AU for angles) for the full
        viseme. Row 0 (sil) is all zero.

    Raises
    ------
    ParseError
        The data file is malformed (names the line).
    """
    return _load("viseme_faps.csv", "viseme", tables.viseme, len(tables.visemes()))


@functools.cache
def expression_matrix() -> np.ndarray:
    """All expressions as FAP values at full intensity (63).

    Returns
    -------
    numpy.ndarray
        (7, 69) float64, read-only: row = expression number 0..6 (0 neutral, all
        zero), column = FAP number, values in FAPU (AU for angles).

    Raises
    ------
    ParseError
        The data file is malformed (names the line).
    """
    return _load("expression_faps.csv", "expression", tables.expression,
                 len(tables.expressions()))


def viseme_faps(key: int | str) -> dict[int, float]:
    """The low-level FAP values of one full viseme.

    Parameters
    ----------
    key
        Viseme number 0..14 or name (``"PP"``, case-insensitive).

    Returns
    -------
    dict
        FAP number -> value (FAPU / AU) for the FAPs the viseme sets (empty for 0).
    """
    row = viseme_matrix()[tables.viseme(key).number]
    return {int(f): float(row[f]) for f in np.flatnonzero(row)}


def expression_faps(key: int | str) -> dict[int, float]:
    """The low-level FAP values of one expression at full intensity (63).

    Parameters
    ----------
    key
        Expression number 0..6 or name (``"joy"``, case-insensitive).

    Returns
    -------
    dict
        FAP number -> value (FAPU / AU) for the FAPs the expression sets.
    """
    row = expression_matrix()[tables.expression(key).number]
    return {int(f): float(row[f]) for f in np.flatnonzero(row)}
