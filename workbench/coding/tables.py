"""What the FAP coder needs from the standard's tables, as arrays indexed by FAP number.

From :mod:`workbench.mpeg4` (``faps.csv``: ``quant_step``, intra and predicted ranges,
``mirror``; ``fap_groups.csv``: the ten mask groups). Added here, citing
``shared/reference/mpeg4/fap_file_format.md`` §4 and ``shared/reference/coding/fap_coding.md``:

* ``RANGE_DELTA`` = 60: unit of the 5-bit range fields of an intra header [VIS-CC].
* the inner/outer lip counterparts (FAPs 4..13 <-> 51..60), which Xface and Crystal copy
  into each other (§4.5; fap_coding.md §4) -- used by mask type 2 interpolation.
* the predicted-frame minimum: the table gives only a maximum for P frames; a P symbol is a
  *difference*, signed even for unidirectional FAPs, so the default P range is
  ``[-p_max, p_max]`` (the table's ``pframe_range`` minimum of 0 for open_jaw and the other
  unidirectional FAPs is the value's, not the difference's).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from workbench import mpeg4

#: One unit of a 5-bit range field, in quantised units at fap_quant 1.
RANGE_DELTA = 60
#: Bits of a range field; the value 31 is followed by 16 more bits (see fba.py).
RANGE_BITS = 5

#: Inner-lip FAP -> outer-lip FAP (lower_t_midlip 4 -> lower_t_midlip_o 51, ...).
INNER_TO_OUTER = {k: k + 47 for k in range(4, 14)}


@cache
def groups() -> tuple[tuple[int, ...], ...]:
    """The ten FAP groups' member FAP numbers, in mask order (sizes 2,16,12,8,4,5,3,10,4,4)."""
    return tuple(g.faps for g in mpeg4.fap_groups())


@cache
def group_of() -> np.ndarray:
    """(69,) int: index 0..9 of each FAP's group (-1 at index 0)."""
    out = np.full(69, -1, dtype=np.int64)
    for g, members in enumerate(groups()):
        out[list(members)] = g
    return out


@cache
def quant_steps() -> np.ndarray:
    """(69,) int: ``quant_step`` (QP) of each FAP (index 0 unused, 1)."""
    out = np.ones(69, dtype=np.int64)
    for f in mpeg4.faps():
        out[f.number] = f.quant_step
    return out


@cache
def default_ranges() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(i_min, i_max, p_min, p_max), each (69,) int, in QP units at fap_quant 1.

    ``p_min = -p_max`` (module docstring).
    """
    imin = np.zeros(69, dtype=np.int64)
    imax = np.zeros(69, dtype=np.int64)
    pmax = np.zeros(69, dtype=np.int64)
    for f in mpeg4.faps():
        imin[f.number], imax[f.number] = f.iframe_range
        pmax[f.number] = max(abs(f.pframe_range[0]), abs(f.pframe_range[1]))
    return imin, imax, -pmax, pmax


@cache
def mirrors() -> np.ndarray:
    """(69,) int: the left/right counterpart of each FAP, -1 when none."""
    out = np.full(69, -1, dtype=np.int64)
    for f in mpeg4.faps():
        if f.mirror is not None:
            out[f.number] = f.mirror
    return out


@cache
def lip_counterparts() -> np.ndarray:
    """(69,) int: the inner/outer lip counterpart of each FAP, -1 when none."""
    out = np.full(69, -1, dtype=np.int64)
    for inner, outer in INNER_TO_OUTER.items():
        out[inner] = outer
        out[outer] = inner
    return out


def interpolation_source(fap: int, sent: np.ndarray) -> int | None:
    """The FAP a mask-type-2 decoder copies into unsent FAP ``fap``, or ``None`` (hold).

    Rules, first that applies (fap_file_format.md §4.5): the left/right mirror when it is
    sent (visage ``interpolateLR``); else the inner/outer lip counterpart when sent (Xface,
    Crystal); else that counterpart's mirror when sent. Only FAPs coded in the frame are
    sources (no chains through other interpolated FAPs).

    Parameters
    ----------
    fap
        FAP number 3..68.
    sent
        (69,) bool: the FAPs the frame codes.
    """
    m = int(mirrors()[fap])
    if m > 0 and sent[m]:
        return m
    c = int(lip_counterparts()[fap])
    if c > 0 and sent[c]:
        return c
    if c > 0:
        mc = int(mirrors()[c])
        if mc > 0 and sent[mc]:
            return mc
    return None
