"""FAP frames -> the FBA object stream (frame-based predictive coding).

The encoder cuts the frames into *segments*, each an intra frame and the P frames that
predict from it: a new segment starts at the first frame, wherever the set of coded FAPs
changes (the reference encoder does the same: a mask change forces an intra frame) and,
with ``intra_every = N``, at least every N frames (resynchronisation points).

Masks: by default each frame codes exactly the FAPs its ``.fap`` mask sets, so decoding
gives the same frames back (same numbers, masks, records; values within half a step).
With ``auto_mask`` the encoder codes the frames after the hold rule and drops what the
decoder can rebuild: a FAP that stays within half a step of the value the decoder holds
(mask type 1, e.g. a FAP that never moves), and a FAP equal in every frame to the one a
mask-type-2 decoder copies into it, to within half its step in every frame (its left/right
mirror or inner/outer lip counterpart, :func:`workbench.coding.tables.interpolation_source`;
the copy is the counterpart's reconstruction, so the bound is exact). Decoded frames then
animate like the input (their held values are within half a step) but carry other masks.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workbench.animation.fap import FapFrame, FapSequence, hold_values, iter_held
from workbench.coding import tables
from workbench.coding.arith import encode_block
from workbench.coding.bits import (
    OBJECT_START,
    PLANE_START,
    SEQUENCE_END,
    USER_DATA,
    BitWriter,
    pack_payload,
    start_code,
)
from workbench.coding.fba import (
    IntraHeader,
    Layout,
    check_quant,
    frame_rate_fields,
    layout,
    mask_types_for,
    ranges_covering,
    time_code_of,
    write_intra_header,
)
from workbench.coding.pframes import encode_p_run, quantise_predict
from workbench.errors import WorkbenchError

NAME_TAG = b"facewb-name:"
FRAME_TAG = b"facewb-frame:"


class EncodeError(WorkbenchError):
    """The frames or options cannot be coded (no frame rate, bad fap_quant...)."""


@dataclass(frozen=True)
class EncodeOptions:
    """What a user controls.

    Attributes
    ----------
    quant
        fap_quant 0..31 (0: no quantisation, step 1 FAPU; else step = QP x fap_quant).
    intra_every
        Start an intra frame at least every this many frames (0: only where needed).
    auto_mask
        Drop FAPs the decoder can hold or interpolate (module docstring).
    fps
        Frame rate for a stream whose header has none (a ``.fap`` file without header);
        ignored otherwise.
    """

    quant: int = 1
    intra_every: int = 0
    auto_mask: bool = False
    fps: float | None = None


@dataclass(frozen=True, eq=False)
class CodedSegment:
    """One intra frame and its P frames, coded.

    Attributes
    ----------
    first
        Index (in the input) of the intra frame.
    number
        Its frame number.
    header
        The intra header.
    bits
        Logical payload bits (before stuffing and padding).
    starts
        Frame ``first + i`` occupies ``bits[starts[i]:starts[i + 1]]``.
    """

    first: int
    number: int
    header: IntraHeader
    bits: np.ndarray
    starts: np.ndarray

    def payload(self) -> bytes:
        """User data with the frame number, the plane start code and the stuffed payload."""
        return (start_code(USER_DATA) + FRAME_TAG + str(self.number).encode("ascii")
                + start_code(PLANE_START) + pack_payload(self.bits))

    def frame_message(self, i: int) -> bytes:
        """Frame ``i`` of the segment as a self-contained message (live streaming): the
        intra frame with its start codes, a P frame as its stuffed, padded bits."""
        bits = self.bits[self.starts[i]:self.starts[i + 1]]
        if i == 0:
            return (start_code(USER_DATA) + FRAME_TAG + str(self.number).encode("ascii")
                    + start_code(PLANE_START) + pack_payload(bits))
        return pack_payload(bits)


@dataclass(frozen=True, eq=False)
class Encoded:
    """A coded stream and what it cost.

    Attributes
    ----------
    data
        The stream bytes (what a ``.fba`` file holds).
    name, fps
        Sequence name and frame rate.
    numbers
        Frame numbers coded.
    frame_bits
        Bits of each frame; an intra frame carries its segment's start codes, user data,
        stuffing and padding, the first and last frames the stream's start and end codes.
        They sum to ``8 * len(data)``.
    intra
        Which frames are intra frames.
    segments
        The coded segments (for per-frame messages).
    """

    data: bytes
    name: str
    fps: float
    numbers: np.ndarray
    frame_bits: np.ndarray
    intra: np.ndarray
    segments: tuple[CodedSegment, ...]

    @property
    def n_frames(self) -> int:
        return len(self.numbers)

    @property
    def kbit_s(self) -> float:
        """Bit rate at the stream's frame rate, kbit/s (8 x bytes over n_frames / fps)."""
        return 0.0 if not self.n_frames else 8 * len(self.data) * self.fps / self.n_frames / 1e3

    def header_message(self) -> bytes:
        """The stream's opening (object start code and name) for live streaming."""
        return stream_opening(self.name)

    def messages(self) -> list[bytes]:
        """One self-contained message per frame (the first also opens the stream)."""
        out = []
        for seg in self.segments:
            for i in range(len(seg.starts) - 1):
                out.append(seg.frame_message(i))
        if out:
            out[0] = self.header_message() + out[0]
        return out


def stream_opening(name: str) -> bytes:
    """``fba_object_start_code`` and the user data naming the sequence."""
    text = name.encode("utf-8").replace(b"\x00", b"")
    return start_code(OBJECT_START) + start_code(USER_DATA) + NAME_TAG + text


# -- the frames as arrays ------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Frames:
    numbers: np.ndarray  # (F,)
    values: np.ndarray  # (F, 69)
    mask: np.ndarray  # (F, 69) bool
    viseme: np.ndarray  # (F, 4)
    expression: np.ndarray  # (F, 6)


def _arrays(frames: Sequence[FapFrame]) -> _Frames:
    n = len(frames)
    vis = np.zeros((n, 4))
    exp = np.zeros((n, 6))
    for i, f in enumerate(frames):
        if f.viseme is not None:
            vis[i] = f.viseme.fields()
        if f.expression is not None:
            exp[i] = f.expression.fields()
    return _Frames(
        np.array([f.number for f in frames], dtype=np.int64),
        np.stack([f.values for f in frames]) if n else np.zeros((0, 69)),
        np.stack([f.mask for f in frames]) if n else np.zeros((0, 69), dtype=bool),
        vis, exp)


def _held_arrays(frames: Sequence[FapFrame]) -> _Frames:
    held = list(iter_held(frames))
    a = _arrays(held)
    return _Frames(a.numbers, hold_values(frames), a.mask, a.viseme, a.expression)


# -- masks -----------------------------------------------------------------------------------


def auto_mask(x: np.ndarray, held: np.ndarray, step: np.ndarray, high: np.ndarray,
              pinned: set[int]) -> tuple[np.ndarray, tuple[int, ...]]:
    """The FAPs a segment must send, and its group mask types, under ``auto_mask``.

    Parameters
    ----------
    x
        (frames, 69) values after the hold rule, FAPU.
    held
        (69,) the values the decoder holds before the segment (its reconstruction).
    step
        (69,) quantisation step of each FAP, FAPU (1 at fap_quant 0).
    high
        (69,) bool: FAPs 1 / 2 present (only those two entries are read).
    pinned
        FAPs that serve as interpolation sources (updated: the sources used here are added).

    Returns
    -------
    (numpy.ndarray, tuple)
        (69,) bool sent mask and the ten mask types.
    """
    hold_ok = (np.abs(x - held) <= step / 2).all(axis=0)
    sent = ~hold_ok
    sent[:3] = False
    sent[1:3] = high[1:3]
    interp = np.zeros(10, dtype=bool)
    # What the decoder will hold for each FAP if it is sent (each column is quantised and
    # predicted on its own): a copy of it is good enough for FAP k within half k's step.
    _, rec = quantise_predict(np.ascontiguousarray(x), np.maximum(step, 1.0))

    def same(k: int, s: int) -> bool:
        return bool((np.abs(x[:, k] - rec[:, s]) <= step[k] / 2).all())

    for g, members in enumerate(tables.groups()):
        if g == 0:
            continue
        trial = sent.copy()
        used: set[int] = set()
        for k in members:
            if not trial[k] or k in pinned or k in used:
                continue
            trial[k] = False
            s = tables.interpolation_source(k, trial)
            if s is not None and same(k, s):
                used.add(s)
            else:
                trial[k] = True
        if np.array_equal(trial[list(members)], sent[list(members)]):
            continue
        ok = True
        for k in members:
            if trial[k]:
                continue
            s = tables.interpolation_source(k, trial)
            if s is None:
                ok = ok and bool(hold_ok[k])
            else:
                ok = ok and same(k, s)
                used.add(s)
        if ok:
            sent = trial
            interp[g] = True
            pinned |= used
    return sent, mask_types_for(sent, interp)


# -- segments -----------------------------------------------------------------------------


def _segment_starts(mask: np.ndarray, intra_every: int) -> list[int]:
    starts = [0]
    for i in range(1, len(mask)):
        if not np.array_equal(mask[i], mask[i - 1]) or (
                intra_every and i - starts[-1] >= intra_every):
            starts.append(i)
    return starts


def _columns(lay: Layout, fr: _Frames, a: int, b: int) -> tuple[np.ndarray, np.ndarray]:
    """(frames, columns) values and (frames, raw) flag bits of frames a..b-1."""
    parts = []
    raw = []
    nv = lay.blk_cols[1] - lay.blk_cols[0]
    ne = lay.blk_cols[2] - lay.blk_cols[1]
    if nv:
        parts.append(fr.viseme[a:b, :3])
        raw.append(fr.viseme[a:b, 3:4])
    if ne:
        parts.append(fr.expression[a:b, :4])
        raw.append(fr.expression[a:b, 4:6])
    parts.append(fr.values[a:b][:, lay.low])
    x = np.concatenate(parts, axis=1) if parts else np.zeros((b - a, 0))
    r = np.concatenate(raw, axis=1) if raw else np.zeros((b - a, 0))
    return np.ascontiguousarray(x), np.ascontiguousarray(r.astype(np.uint8))


def _code_segment(h0: IntraHeader, fr: _Frames, a: int, b: int, skips: np.ndarray,
                  fps: float) -> tuple[CodedSegment, np.ndarray, Layout]:
    lay0 = layout(h0)
    x, raw = _columns(lay0, fr, a, b)
    sym, rec = quantise_predict(x, lay0.step)
    nh = int(lay0.blk_cols[2])
    levels = np.rint(rec[:, nh:] / lay0.step[nh:]).astype(np.int64)
    ranges = ranges_covering(lay0.low, levels, sym[1:, nh:], h0.fap_quant)
    number = int(fr.numbers[a])
    h = IntraHeader(h0.fap_quant, h0.mask_types, h0.sent, ranges, fps,
                    time_code_of(number, fps), h0.gender)
    lay = layout(h)
    lo = np.vstack([lay.i_lo[None], np.repeat(lay.p_lo[None], len(sym) - 1, axis=0)])
    hi = np.vstack([lay.i_hi[None], np.repeat(lay.p_hi[None], len(sym) - 1, axis=0)])
    if ((sym < lo) | (sym > hi)).any():
        t, c = np.argwhere((sym < lo) | (sym > hi))[0]
        raise EncodeError(f"frame {fr.numbers[a + t]}: {lay.names[c]} level {sym[t, c]} is "
                          f"outside its alphabet {lo[t, c]}..{hi[t, c]}")
    index = np.ascontiguousarray(sym - lo)
    cols = np.arange(len(lay.names), dtype=np.int64)
    w = BitWriter()
    write_intra_header(w, h, int(skips[a]))
    mi = lay.models("i")
    per_symbol = 40 + int(max(mi.shift.max(initial=0), lay.models("p").shift.max(initial=0)))
    w.reserve((len(cols) * per_symbol + lay.n_raw + 16 + 4 * (skips[a:b].max() // 15 + 2))
              * (b - a) + 64)
    for blk in range(3):
        c0, c1 = lay.blk_cols[blk], lay.blk_cols[blk + 1]
        if c1 > c0:
            w.pos = encode_block(w.buf, w.pos, index[0, c0:c1], cols[c0:c1], mi.cum, mi.off,
                                 mi.n, mi.shift)
        for r in range(lay.blk_raw[blk], lay.blk_raw[blk + 1]):
            w.buf[w.pos] = raw[0, r]
            w.pos += 1
    mp = lay.models("p")
    p_starts = encode_p_run(w.buf, w.pos, np.ascontiguousarray(skips[a + 1:b]), index[1:],
                            raw[1:], cols, lay.blk_cols, lay.blk_raw, mp.cum, mp.off, mp.n,
                            mp.shift)
    w.pos = int(p_starts[-1])
    starts = np.concatenate([[0], p_starts]).astype(np.int64)
    seg = CodedSegment(a, number, h, w.bits().copy(), starts)
    return seg, rec, lay


def encode(seq: FapSequence, options: EncodeOptions = EncodeOptions()) -> Encoded:
    """Code a FAP sequence.

    Parameters
    ----------
    seq
        Header (its ``fps`` is required; the name is carried) and frames.
    options
        fap_quant, intra period, masks.

    Returns
    -------
    Encoded

    Raises
    ------
    EncodeError
        No frame rate, a rate the frame header cannot express, bad options, frame numbers
        that do not increase, or values beyond even the extended ranges.
    """
    try:
        q = check_quant(options.quant)
    except ValueError as exc:
        raise EncodeError(str(exc)) from None
    if options.intra_every < 0:
        raise EncodeError(f"intra_every must be >= 0, got {options.intra_every}")
    fps = seq.header.fps if seq.header.fps is not None else options.fps
    if fps is None:
        raise EncodeError("cannot code a FAP stream without a frame rate: the file has no "
                          "header; give one (--fps)")
    try:
        frame_rate_fields(fps)
    except ValueError as exc:
        raise EncodeError(str(exc)) from None
    frames = list(seq.frames)
    fr = _held_arrays(frames) if options.auto_mask else _arrays(frames)
    numbers = fr.numbers
    skips = np.diff(np.concatenate([[-1], numbers])) - 1
    if (skips < 0).any():
        i = int(np.flatnonzero(skips < 0)[0])
        raise EncodeError(f"frame numbers must increase (frame {numbers[i]} after "
                          f"{numbers[i - 1]})")
    qp = tables.quant_steps().astype(np.float64)
    step69 = qp * q if q else np.ones(69)
    if options.auto_mask:
        seg_mask = fr.mask[:, :3]  # only the presence of FAP 1/2 changes the held mask
    else:
        seg_mask = fr.mask
    starts = _segment_starts(seg_mask, options.intra_every) if len(frames) else []
    held = np.zeros(69)
    pinned: set[int] = set()
    segments = []
    for si, a in enumerate(starts):
        b = starts[si + 1] if si + 1 < len(starts) else len(frames)
        if options.auto_mask:
            sent, types = auto_mask(fr.values[a:b], held, step69, fr.mask[a], pinned)
        else:
            sent = fr.mask[a].copy()
            types = mask_types_for(sent)
        seg, rec, lay = _code_segment(IntraHeader(q, types, sent), fr, a, b, skips, fps)
        segments.append(seg)
        nh = int(lay.blk_cols[2])
        held[lay.low] = rec[-1, nh:]
        for k, s in seg.header.interpolated.items():
            held[k] = held[s]
    opening = stream_opening(seq.header.name)
    body = [seg.payload() for seg in segments]
    end = start_code(SEQUENCE_END)
    data = opening + b"".join(body) + end
    frame_bits = np.zeros(len(frames), dtype=np.int64)
    intra = np.zeros(len(frames), dtype=bool)
    for seg, payload in zip(segments, body, strict=True):
        n = len(seg.starts) - 1
        sizes = np.diff(seg.starts)
        frame_bits[seg.first:seg.first + n] = sizes
        frame_bits[seg.first] += 8 * len(payload) - int(sizes.sum())
        intra[seg.first] = True
    if len(frames):
        frame_bits[0] += 8 * len(opening)
        frame_bits[-1] += 8 * len(end)
    return Encoded(data, seq.header.name, float(fps), numbers, frame_bits, intra,
                   tuple(segments))


def encode_file(src: str | os.PathLike[str], dst: str | os.PathLike[str],
                options: EncodeOptions = EncodeOptions()) -> Encoded:
    """Read a ``.fap`` file, code it and write the stream to ``dst`` atomically."""
    from workbench.animation.fapfile import read_fap
    from workbench.atomic import atomic_write

    enc = encode(read_fap(src), options)
    with atomic_write(dst, "wb") as fh:
        fh.write(enc.data)
    return enc


__all__ = ["EncodeError", "EncodeOptions", "Encoded", "encode", "encode_file"]
