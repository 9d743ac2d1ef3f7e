"""Syntax of the FBA object stream (ISO/IEC 14496-2, frame-based FAP coding).

Stream layout (``shared/reference/mpeg4/fap_file_format.md`` §4; the reference codec's
field order)::

    00 00 01 BA                       fba_object_start_code
    00 00 01 B2  "facewb-name:" NAME  user data: the sequence name (UTF-8)
    per intra frame:
      00 00 01 B2  "facewb-frame:" N  user data: the intra frame's frame number (decimal)
      00 00 01 BB                     fba_object_plane_start_code
        intra frame, then the P frames up to the next intra frame, bit after bit
        next_start_code padding (0, then 1s to the byte boundary)
    00 00 01 B1                       end of sequence

    frame        := is_intra(1) fba_object_mask(2)=01 [intra: frame-rate, time-code]
                    skip_frames(1) [chunks of 4 bits, 15 = +15 and continue]
                    [intra: intra FAP header] blocks
    frame-rate   := is_frame_rate(1) [frame_rate(8) seconds(4) frequency_offset(1)]
    time-code    := is_time_code(1) [hours(5) minutes(6) marker(1) seconds(6)]
    intra header := fap_quant(5) 10 x {marker(1) fap_mask_type(2) [group mask: 1 bit per
                    FAP when the type is 1 or 2]} gender(1) coding_type(1)=0
                    is_i_new_max(1) is_i_new_min(1) is_p_new_max(1) is_p_new_min(1)
                    per flag set, groups 2..10: per FAP {marker(1) before the 1st, 5th, 9th
                    FAP of the group; range(5) when the FAP is sent}
    blocks       := [viseme: select1 select2 blend (arithmetic coded) flush viseme_def(1)]
                    [expression: select1 intensity1 select2 intensity2 flush init_face(1)
                    expression_def(1)] [FAPs 3..68 sent, ascending (arithmetic coded) flush]

All payload bits are stuffed (a 1 after 22 zeros, :mod:`workbench.coding.bits`). Choices
where the sources are silent or disagree, each tested in ``tests/unit/test_coding*.py``:

* Frame numbers: ``skip_frames`` carries the gap to the previous frame (the first frame's
  number is its skip); the user data before each intra frame repeats the absolute number
  so that a decoder resynchronising at that frame knows it (MPEG-4 decoders ignore user
  data). The reference codec carries no frame numbers.
* Range fields: the 5-bit value counts units of 60; the standard caps it at 31 (1860). Here
  31 is an escape followed by 16 bits ``v - 31``, so that out-of-table values (the
  eyeball values of 4-6 rad in Crystal's ``interpolation_emot.fap``) still code. An
  announced minimum is ``-60 v``.
* Alphabets: ``[-ceil(|min| / fap_quant), ceil(max / fap_quant)]`` levels (the reference
  uses integer division, which can leave the rounded level of a value at the range's edge
  outside the alphabet); at fap_quant 0 the step is 1 FAPU and the alphabet is
  ``[min x QP, max x QP]``.
* The encoder announces ranges that cover every reconstructed value of the segment, so a
  decoder rejects a frame whose value leaves them (a corrupt stream).
* viseme_blend and the expression intensities use the step fap_quant (1 at 0); their level
  range is ``0..(63 + fap_quant // 2) // fap_quant``; a reconstruction above 63 is shown as 63.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.coding import tables
from workbench.coding.arith import Models
from workbench.coding.bits import BitReader, BitWriter
from workbench.coding.tables import RANGE_BITS, RANGE_DELTA

#: Largest fap_quant (5 bits).
MAX_QUANT = 31
#: Mask types of a FAP group (fap_file_format.md §4.1).
MASK_NONE, MASK_HOLD, MASK_INTERPOLATE, MASK_ALL = 0, 1, 2, 3
#: Range kinds in the order of their flags.
RANGE_KINDS = ("i_max", "i_min", "p_max", "p_min")
#: Value of a 5-bit range field that announces a 16-bit extension.
RANGE_ESCAPE = 31
VISEME_FIELDS = ("viseme_select1", "viseme_select2", "viseme_blend")
EXPRESSION_FIELDS = ("expression_select1", "expression_intensity1", "expression_select2",
                     "expression_intensity2")
#: Largest viseme / expression number.
MAX_SELECT = {"viseme": 14, "expression": 6}
MAX_LEVEL = 63


class SyntaxFault(Exception):
    """A field that cannot be what it claims (raised inside the reader, located by the caller)."""

    def __init__(self, expected: str, found: str) -> None:
        super().__init__(expected)
        self.expected = expected
        self.found = found


@dataclass(frozen=True, eq=False)
class IntraHeader:
    """Everything an intra frame announces for itself and the P frames after it.

    Attributes
    ----------
    fap_quant
        0..31 (0: no quantisation, step 1 FAPU).
    mask_types
        Ten group mask types 0..3.
    sent
        (69,) bool: FAPs coded in every frame of the segment (1 = viseme, 2 = expression).
    ranges
        ``{kind: (69,) int}`` for the range kinds announced (:data:`RANGE_KINDS`), in units
        of :data:`RANGE_DELTA`; kinds not announced use the table.
    fps
        Frame rate when announced.
    time_code
        (hours, minutes, seconds) when announced.
    gender
        The gender bit (1 male, 0 female).
    """

    fap_quant: int
    mask_types: tuple[int, ...]
    sent: np.ndarray
    ranges: dict[str, np.ndarray] = field(default_factory=dict)
    fps: float | None = None
    time_code: tuple[int, int, int] | None = None
    gender: int = 0

    @property
    def interpolated(self) -> dict[int, int]:
        """Unsent FAPs of mask-type-2 groups -> the sent FAP the decoder copies (§4.5)."""
        out = {}
        for g, members in enumerate(tables.groups()):
            if self.mask_types[g] != MASK_INTERPOLATE:
                continue
            for k in members:
                if k >= 3 and not self.sent[k]:
                    s = tables.interpolation_source(k, self.sent)
                    if s is not None:
                        out[k] = s
        return out


# -- frame rate and time code ------------------------------------------------------------


def frame_rate_fields(fps: float) -> tuple[int, int, int]:
    """``(frame_rate, seconds, frequency_offset)`` for a rate: fps = (rate + seconds/16),
    times 1000/1001 when the offset is 1. Raises ``ValueError`` when none represents it."""
    for offset, scale in ((0, 1.0), (1, 1001 / 1000)):
        x = fps * scale * 16
        if abs(x - round(x)) < 1e-6 and 16 <= round(x) < 256 * 16:
            r = int(round(x))
            return r // 16, r % 16, offset
    raise ValueError(f"frame rate {fps} fps is not (n + k/16) or (n + k/16) x 1000/1001 "
                     "with n in 1..255")


def fps_of(rate: int, seconds: int, offset: int) -> float:
    """The frame rate the three fields announce."""
    fps = rate + seconds / 16
    return fps * 1000 / 1001 if offset else fps


def time_code_of(number: int, fps: float) -> tuple[int, int, int]:
    """(hours mod 32, minutes, seconds) of frame ``number`` at ``fps``."""
    s = int(number / fps)
    return (s // 3600) % 32, (s // 60) % 60, s % 60


# -- columns: what a frame codes, in order --------------------------------------------


@dataclass(frozen=True, eq=False)
class Layout:
    """The coded quantities of a segment: one column per symbol of a frame.

    Attributes
    ----------
    names
        Column names (``"viseme_blend"``, ``"FAP 3"``...).
    faps
        FAP number of each column (1 and 2 for the viseme / expression fields).
    step
        Quantisation step of each column (FAPU, or field units).
    i_lo, i_hi, p_lo, p_hi
        Intra and predicted alphabets in levels.
    blk_cols, blk_raw
        Boundaries of the three blocks' columns and raw bits (viseme, expression, FAPs).
    low
        FAP numbers of the low-level columns (the last ones).
    """

    names: tuple[str, ...]
    faps: np.ndarray
    step: np.ndarray
    i_lo: np.ndarray
    i_hi: np.ndarray
    p_lo: np.ndarray
    p_hi: np.ndarray
    blk_cols: np.ndarray
    blk_raw: np.ndarray
    low: np.ndarray

    @property
    def n_raw(self) -> int:
        return int(self.blk_raw[-1])

    def models(self, kind: str) -> Models:
        """Fresh (uniform) models for the intra (``"i"``) or predicted (``"p"``) alphabets."""
        lo, hi = (self.i_lo, self.i_hi) if kind == "i" else (self.p_lo, self.p_hi)
        return Models(hi - lo + 1)


def level_range(q: int) -> int:
    """Largest level of viseme_blend / an expression intensity at fap_quant ``q``."""
    return MAX_LEVEL if q == 0 else (MAX_LEVEL + q // 2) // q


def _alphabet(lo_units: np.ndarray, hi_units: np.ndarray, qp: np.ndarray,
              q: int) -> tuple[np.ndarray, np.ndarray]:
    # Ceiling of the magnitudes (module docstring: "Alphabets").
    if q == 0:
        return lo_units * qp, hi_units * qp
    return -((-lo_units + q - 1) // q), (hi_units + q - 1) // q


def layout(h: IntraHeader) -> Layout:
    """The columns, steps and alphabets an intra header sets up."""
    q = h.fap_quant
    lv = level_range(q)
    qs = max(q, 1)
    # (name, fap, step, intra high level); high-level fields are 0..hi in I, +/-hi in P.
    high: list[tuple[str, int, float, int]] = []
    if h.sent[1]:
        high += [(n, 1, s, hi) for n, s, hi in zip(VISEME_FIELDS, (1, 1, qs), (14, 14, lv),
                                                     strict=True)]
    nv = len(high)
    if h.sent[2]:
        high += [(n, 2, s, hi) for n, s, hi in zip(EXPRESSION_FIELDS, (1, qs, 1, qs),
                                                     (6, lv, 6, lv), strict=True)]
    ne = len(high) - nv
    low = (np.flatnonzero(h.sent[3:]) + 3).astype(np.int64)
    qp = tables.quant_steps()[low]
    imin, imax, pmin, pmax = (r[low] for r in tables.default_ranges())
    units = {"i_max": imax, "i_min": imin, "p_max": pmax, "p_min": pmin}
    for kind, v in h.ranges.items():
        units[kind] = (-1 if kind.endswith("min") else 1) * RANGE_DELTA * v[low]
    ilo, ihi = _alphabet(units["i_min"], units["i_max"], qp, q)
    plo, phi = _alphabet(units["p_min"], units["p_max"], qp, q)
    hi_levels = np.array([c[3] for c in high], dtype=np.int64)
    cat = np.concatenate
    n_raw_v = 1 if h.sent[1] else 0
    n_raw = n_raw_v + (2 if h.sent[2] else 0)
    return Layout(
        names=tuple([c[0] for c in high] + [f"FAP {k}" for k in low]),
        faps=cat([np.array([c[1] for c in high], dtype=np.int64), low]),
        step=cat([np.array([c[2] for c in high], dtype=np.float64),
                  (qp * qs).astype(np.float64) if q else np.ones(len(low))]),
        i_lo=cat([np.zeros(len(high), dtype=np.int64), ilo]),
        i_hi=cat([hi_levels, ihi]),
        p_lo=cat([-hi_levels, plo]),
        p_hi=cat([hi_levels, phi]),
        blk_cols=np.array([0, nv, nv + ne, len(high) + len(low)], dtype=np.int64),
        blk_raw=np.array([0, n_raw_v, n_raw, n_raw], dtype=np.int64),
        low=low,
    )


def ranges_covering(low: np.ndarray, levels: np.ndarray, residuals: np.ndarray,
                    q: int) -> dict[str, np.ndarray]:
    """The smallest range fields whose alphabets hold the given levels.

    Parameters
    ----------
    low
        FAP numbers of the low-level columns.
    levels
        (frames, len(low)) reconstructed levels of the segment (the intra alphabet must hold
        all of them, so that a decoder can reject values that leave it).
    residuals
        (frames - 1, len(low)) P symbols.
    q
        fap_quant.

    Returns
    -------
    dict
        ``{kind: (69,) int}`` range fields, units of 60.
    """
    qp = tables.quant_steps()[low]
    out = {}

    def units(x: np.ndarray) -> np.ndarray:
        x = np.maximum(x, 0)
        if q == 0:
            return -(-x // (RANGE_DELTA * qp))
        return -(-(x * q) // RANGE_DELTA)

    for kind, data, sign in (("i_max", levels, 1), ("i_min", levels, -1),
                             ("p_max", residuals, 1), ("p_min", residuals, -1)):
        v = np.zeros(69, dtype=np.int64)
        if len(data):
            v[low] = units((sign * data).max(axis=0))
        out[kind] = v
    return out


# -- intra header ------------------------------------------------------------------------


def _put_range(w: BitWriter, v: int) -> None:
    if v < RANGE_ESCAPE:
        w.put(v, RANGE_BITS)
        return
    if v - RANGE_ESCAPE >= 1 << 16:
        raise ValueError(f"range {v} x {RANGE_DELTA} is beyond the escape's 16 bits")
    w.put(RANGE_ESCAPE, RANGE_BITS)
    w.put(v - RANGE_ESCAPE, 16)


def _get_range(r: BitReader) -> int:
    v = r.get(RANGE_BITS)
    return v if v < RANGE_ESCAPE else RANGE_ESCAPE + r.get(16)


def _marker(r: BitReader, what: str) -> None:
    if r.get(1) != 1:
        raise SyntaxFault(f"marker bit 1 ({what})", "0")


def write_intra_header(w: BitWriter, h: IntraHeader, skip: int) -> None:
    """Everything of an intra frame before its blocks (``is_intra`` included)."""
    w.put(1, 1)
    w.put(1, 2)  # fba_object_mask: FAPs
    if h.fps is not None:
        rate, sec, off = frame_rate_fields(h.fps)
        w.put(1, 1), w.put(rate, 8), w.put(sec, 4), w.put(off, 1)
    else:
        w.put(0, 1)
    if h.time_code is not None:
        hh, mm, ss = h.time_code
        w.put(1, 1), w.put(hh, 5), w.put(mm, 6), w.put(1, 1), w.put(ss, 6)
    else:
        w.put(0, 1)
    write_skip(w, skip)
    w.put(h.fap_quant, 5)
    for g, members in enumerate(tables.groups()):
        w.put(1, 1)
        t = h.mask_types[g]
        w.put(t, 2)
        if t in (MASK_HOLD, MASK_INTERPOLATE):
            for k in members:
                w.put(int(h.sent[k]), 1)
    w.put(h.gender, 1)
    w.put(0, 1)  # coding_type: predictive
    for kind in RANGE_KINDS:
        w.put(int(kind in h.ranges), 1)
    for kind in RANGE_KINDS:
        if kind not in h.ranges:
            continue
        for members in tables.groups()[1:]:
            for j, k in enumerate(members):
                if j % 4 == 0:
                    w.put(1, 1)
                if h.sent[k]:
                    _put_range(w, int(h.ranges[kind][k]))


def write_skip(w: BitWriter, skip: int) -> None:
    """``skip_frames`` and its 4-bit chunks."""
    if skip == 0:
        w.put(0, 1)
        return
    w.put(1, 1)
    while True:
        c = min(skip, 15)
        w.put(c, 4)
        skip -= c
        if c < 15:
            return


def read_skip(r: BitReader) -> int:
    """Inverse of :func:`write_skip`."""
    if not r.get(1):
        return 0
    total = 0
    while True:
        c = r.get(4)
        total += c
        if c < 15:
            return total
        if total > 1 << 24:
            raise SyntaxFault("a skip_frames chain of fewer than 2**24 frames", "a longer one")


def read_intra_header(r: BitReader) -> tuple[IntraHeader, int]:
    """Parse an intra frame up to its blocks; returns the header and ``skip_frames``.

    Raises :class:`SyntaxFault` for impossible fields and :class:`EOFError` at the end of
    the bits.
    """
    if r.get(1) != 1:
        raise SyntaxFault("is_intra 1", "0")
    mask = r.get(2)
    if mask != 1:
        raise SyntaxFault("fba_object_mask 01 (FAPs)", format(mask, "02b"))
    fps = None
    if r.get(1):
        rate, sec, off = r.get(8), r.get(4), r.get(1)
        if rate == 0:
            raise SyntaxFault("a frame rate of at least 1", "0")
        fps = fps_of(rate, sec, off)
    time_code = None
    if r.get(1):
        hh, mm = r.get(5), r.get(6)
        _marker(r, "time code")
        ss = r.get(6)
        if mm > 59 or ss > 59:
            raise SyntaxFault("a time code with minutes and seconds below 60",
                              f"{hh}:{mm}:{ss}")
        time_code = (hh, mm, ss)
    skip = read_skip(r)
    q = r.get(5)
    sent_list = [False] * 69
    types = []
    for g, members in enumerate(tables.groups()):
        _marker(r, f"FAP group {g + 1}")
        t = r.get(2)
        types.append(t)
        if t in (MASK_HOLD, MASK_INTERPOLATE):
            for k, bit in zip(members, format(r.get(len(members)), f"0{len(members)}b"),
                              strict=True):
                sent_list[k] = bit == "1"
        elif t == MASK_ALL:
            for k in members:
                sent_list[k] = True
    sent = np.array(sent_list)
    gender = r.get(1)
    if r.get(1):
        raise SyntaxFault("coding_type 0 (predictive; DCT segment coding is not supported)",
                          "1")
    flags = [r.get(1) for _ in RANGE_KINDS]
    ranges = {}
    for kind, flag in zip(RANGE_KINDS, flags, strict=True):
        if not flag:
            continue
        v = [0] * 69
        for gi, members in enumerate(tables.groups()[1:], start=2):
            for j, k in enumerate(members):
                if j % 4 == 0:
                    _marker(r, f"{kind} ranges of group {gi}")
                if sent_list[k]:
                    v[k] = _get_range(r)
        ranges[kind] = np.array(v, dtype=np.int64)
    h = IntraHeader(q, tuple(types), sent, ranges, fps, time_code, gender)
    return h, skip


def mask_types_for(sent: np.ndarray, interpolate: np.ndarray | None = None) -> tuple[int, ...]:
    """Group mask types for a set of sent FAPs: 0 none, 3 all, else 1 (or 2 for the groups
    flagged in ``interpolate``, a (10,) bool)."""
    out = []
    for g, members in enumerate(tables.groups()):
        s = sent[list(members)]
        if not s.any():
            out.append(MASK_NONE)
        elif s.all():
            out.append(MASK_ALL)
        elif interpolate is not None and interpolate[g]:
            out.append(MASK_INTERPOLATE)
        else:
            out.append(MASK_HOLD)
    return tuple(out)


def check_quant(q: int) -> int:
    """``q`` as an int in 0..31, else ``ValueError``."""
    if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or not 0 <= q <= MAX_QUANT:
        raise ValueError(f"fap_quant must be an integer in 0..{MAX_QUANT}, got {q!r}")
    return int(q)


def bits_to_kbit_s(bits: float, n_frames: int, fps: float) -> float:
    """Bit rate in kbit/s of ``bits`` spread over ``n_frames`` at ``fps``."""
    return 0.0 if n_frames == 0 else bits * fps / n_frames / 1000.0

