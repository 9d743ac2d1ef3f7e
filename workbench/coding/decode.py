"""The FBA object stream -> FAP frames, with error location and resynchronisation.

A damaged stream gives a :class:`StreamError` naming the byte offset and the frame where
decoding failed. With ``resync=True`` the decoder instead records a :class:`Loss`, skips to
the next start code and goes on at the next intra frame (every intra frame follows a
start code and carries everything the P frames after it need), reporting how many frames
were lost. What is detected: a missing or unknown start code, impossible header fields
(marker bits, fba_object_mask, coding type, time code), a missing stuffing bit, a payload
that ends inside a frame, a P frame whose values leave the ranges its intra frame
announced, a truncated stream (no end code). Flipped bits inside arithmetic code that keep
every value in range cannot be detected by any decoder of this syntax: they give wrong
values until the next intra frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from workbench.animation.fap import ExpressionParam, FapFrame, FapStream, VisemeParam
from workbench.coding.arith import Models, decode_block
from workbench.coding.bits import (
    OBJECT_START,
    PLANE_START,
    SEQUENCE_END,
    START_CODE_NAMES,
    USER_DATA,
    BitReader,
    Segment,
    split_segments,
    unpack_payload,
)
from workbench.coding.encode import FRAME_TAG, NAME_TAG
from workbench.coding.fba import (
    MAX_LEVEL,
    IntraHeader,
    Layout,
    SyntaxFault,
    layout,
    read_intra_header,
)
from workbench.coding.pframes import END, FULL, INTRA, STATUS_TEXT, decode_p_run
from workbench.errors import ParseError
from workbench.io.text import read_bytes

#: Rows decoded per call of the P-frame kernel.
CHUNK = 8192


class StreamError(ParseError):
    """A coded FAP stream is damaged.

    Attributes
    ----------
    offset
        Byte offset in the stream where decoding failed.
    frame
        Number of the frame being decoded (the one after the last good frame).
    """

    def __init__(self, file: str, offset: int, frame: int, expected: str,
                 found: str | None = None) -> None:
        super().__init__(file, None, expected, found)
        self.offset = offset
        self.frame = frame
        msg = f"{file}: byte {offset}, frame {frame}: expected {expected}"
        if found is not None:
            msg += f", found {found!r}"
        self.args = (msg,)


@dataclass(frozen=True)
class Loss:
    """What ``resync`` skipped.

    Attributes
    ----------
    offset
        Byte offset of the damage.
    frame
        Number of the frame that could not be decoded.
    reason
        The error, in words.
    resumed_offset
        Byte offset of the start code where decoding resumed (``None``: it did not).
    frames_lost
        Frames between the last good one and the first after resuming (``None`` when
        decoding did not resume).
    """

    offset: int
    frame: int
    reason: str
    resumed_offset: int | None = None
    frames_lost: int | None = None

    def as_dict(self) -> dict:
        return {"offset": self.offset, "frame": self.frame, "reason": self.reason,
                "resumed_offset": self.resumed_offset, "frames_lost": self.frames_lost}


@dataclass(eq=False)
class Decoded:
    """Decoded frames as arrays (build :attr:`frames` only when needed: it is the slow part).

    Attributes
    ----------
    name, fps
        From the stream (``fps`` of the last intra frame that announced one).
    numbers
        (F,) frame numbers.
    values, mask
        (F, 69) FAPU values and masks (sent FAPs and the ones mask type 2 interpolated).
    viseme, expression
        (F, 4) and (F, 6) fields, valid where ``mask[:, 1]`` / ``mask[:, 2]``.
    intra
        (F,) which frames were intra frames.
    losses
        What ``resync`` skipped.
    """

    name: str = ""
    fps: float | None = None
    numbers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    values: np.ndarray = field(default_factory=lambda: np.zeros((0, 69)))
    mask: np.ndarray = field(default_factory=lambda: np.zeros((0, 69), dtype=bool))
    viseme: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), dtype=np.int64))
    expression: np.ndarray = field(default_factory=lambda: np.zeros((0, 6), dtype=np.int64))
    intra: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    losses: list[Loss] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.numbers)

    def frame(self, i: int) -> FapFrame:
        """Frame ``i`` as a :class:`FapFrame`."""
        m = self.mask[i]
        vis = VisemeParam(*(int(v) for v in self.viseme[i])) if m[1] else None
        exp = ExpressionParam(*(int(v) for v in self.expression[i])) if m[2] else None
        return FapFrame(int(self.numbers[i]), np.where(m, self.values[i], 0.0), m, vis, exp)

    @property
    def frames(self) -> list[FapFrame]:
        """All frames as :class:`FapFrame` objects."""
        return [self.frame(i) for i in range(len(self))]

    def header(self) -> FapStream:
        """A ``.fap`` header for the frames."""
        first = int(self.numbers[0]) if len(self) else None
        return FapStream("2.1", self.name or "decoded", self.fps, len(self), first)


# -- one plane (intra frame + P frames) ------------------------------------------------------


@dataclass
class _Rows:
    """Frames of one segment, before reconstruction."""

    lay: Layout
    header: IntraHeader
    sym: np.ndarray  # (F, C): intra levels in row 0, P symbols after
    raw: np.ndarray  # (F, R)
    skip: np.ndarray  # (F,)
    pos: np.ndarray  # (F + 1,) logical bit where each frame starts
    models: Models | None = None  # the P models after the last frame (a live decoder goes on)
    levels: np.ndarray | None = None  # cumulative levels once checked


class _Fault(Exception):
    def __init__(self, pos: int, expected: str, found: str | None, rows: list | None = None,
                 frames_before: int = 0) -> None:
        super().__init__(expected)
        self.pos = pos
        self.expected = expected
        self.found = found
        self.rows = rows or []
        self.frames_before = frames_before


def _decode_intra(bits: np.ndarray, pos: int, end: int) -> tuple[_Rows, int]:
    r = BitReader(bits, pos, end)
    try:
        h, skip = read_intra_header(r)
    except SyntaxFault as exc:
        raise _Fault(r.pos, exc.expected, exc.found) from None
    except EOFError:
        raise _Fault(pos, "an intra frame header", "the end of the payload") from None
    lay = layout(h)
    mi = lay.models("i")
    ncol = len(lay.names)
    sym = np.zeros((1, ncol), dtype=np.int64)
    raw = np.zeros((1, lay.n_raw), dtype=np.uint8)
    cols = np.arange(ncol, dtype=np.int64)
    q = r.pos
    for blk in range(3):
        c0, c1 = lay.blk_cols[blk], lay.blk_cols[blk + 1]
        if c1 > c0:
            q = decode_block(bits, q, end, cols[c0:c1], mi.cum, mi.off, mi.n, mi.shift,
                             sym[0, c0:c1])
            if q < 0:
                raise _Fault(pos, "the rest of the intra frame", "the end of the payload")
        r0, r1 = lay.blk_raw[blk], lay.blk_raw[blk + 1]
        if q + (r1 - r0) > end:
            raise _Fault(pos, "the rest of the intra frame", "the end of the payload")
        raw[0, r0:r1] = bits[q:q + (r1 - r0)]
        q += r1 - r0
    sym[0] += lay.i_lo
    rows = _Rows(lay, h, sym, raw, np.array([skip]), np.array([pos, q]))
    return rows, q


def _decode_p(bits: np.ndarray, pos: int, end: int, rows: _Rows,
              models=None) -> tuple[_Rows, int, int]:
    """P frames after ``rows`` (an intra frame, or the last frames of a live stream, whose P
    ``models`` go on adapting); returns the new rows, the position and END / INTRA."""
    lay = rows.lay
    mp = lay.models("p") if models is None else models
    ncol = len(lay.names)
    cols = np.arange(ncol, dtype=np.int64)
    syms, raws, skips, poss = [rows.sym], [rows.raw], [rows.skip], [rows.pos[:1]]
    p = pos
    while True:
        cap = min(CHUNK, (end - p) // 4 + 1)
        o_sym = np.zeros((cap, ncol), dtype=np.int64)
        o_raw = np.zeros((cap, lay.n_raw), dtype=np.uint8)
        o_skip = np.zeros(cap, dtype=np.int64)
        o_pos = np.zeros(cap + 1, dtype=np.int64)
        k, p, status = decode_p_run(bits, p, end, cols, lay.blk_cols, lay.blk_raw, mp.cum,
                                    mp.off, mp.n, mp.shift, o_sym, o_raw, o_skip, o_pos)
        syms.append(o_sym[:k] + lay.p_lo)
        raws.append(o_raw[:k])
        skips.append(o_skip[:k])
        poss.append(o_pos[:k])
        if status == FULL:
            continue
        done = _Rows(lay, rows.header, np.concatenate(syms), np.concatenate(raws),
                     np.concatenate(skips), np.concatenate([*poss, [p]]), mp)
        if status in (END, INTRA):
            return done, p, status
        expected, found = STATUS_TEXT[status]
        raise _Fault(p, expected, found, [done])


def _check_ranges(rows: _Rows) -> tuple[np.ndarray, int | None]:
    """Levels of every frame, and the first frame whose level leaves the intra alphabet."""
    lev = np.cumsum(rows.sym, axis=0)
    bad = (lev < rows.lay.i_lo) | (lev > rows.lay.i_hi)
    if bad.any():
        return lev, int(np.flatnonzero(bad.any(axis=1))[0])
    return lev, None


def _truncate(rows: _Rows, n: int) -> _Rows:
    return _Rows(rows.lay, rows.header, rows.sym[:n], rows.raw[:n], rows.skip[:n],
                 rows.pos[:n + 1], rows.models)


def _decode_plane(bits: np.ndarray, end: int) -> list[_Rows]:
    """Every segment (intra frame + P frames) of one plane payload."""
    out: list[_Rows] = []
    pos = 0
    while True:
        try:
            rows, pos = _decode_intra(bits, pos, end)
            rows, pos, status = _decode_p(bits, pos, end, rows)
        except _Fault as f:
            f.rows = out + f.rows
            raise
        lev, bad = _check_ranges(rows)
        rows.levels = lev
        if bad is not None:
            c = int(np.flatnonzero((lev[bad] < rows.lay.i_lo) | (lev[bad] > rows.lay.i_hi))[0])
            raise _Fault(int(rows.pos[bad]),
                         f"{rows.lay.names[c]} within the range its intra frame announced",
                         "a value outside it", out + [_truncate(rows, bad)])
        out.append(rows)
        if status == END:
            return out


# -- reconstruction ----------------------------------------------------------------------


def _reconstruct(rows: _Rows, first_number: int,
                 base: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Frames of ``rows`` as arrays; ``base`` = the levels before them when ``rows`` starts
    with a P frame (live decoding), else row 0 is an intra frame."""
    lay = rows.lay
    if base is None and rows.levels is not None and len(rows.levels) == len(rows.sym):
        lev = rows.levels
    else:
        lev = np.cumsum(rows.sym, axis=0) + (0 if base is None else base)
    val = lev * lay.step
    n = len(lev)
    h = rows.header
    values = np.zeros((n, 69))
    mask = np.zeros((n, 69), dtype=bool)
    nh = int(lay.blk_cols[2])
    values[:, lay.low] = val[:, nh:]
    mask[:, lay.low] = True
    for k, s in h.interpolated.items():
        values[:, k] = values[:, s]
        mask[:, k] = True
    vis = np.zeros((n, 4), dtype=np.int64)
    exp = np.zeros((n, 6), dtype=np.int64)
    c0, c1, c2 = lay.blk_cols[:3]
    if c1 > c0:
        vis[:, :3] = val[:, c0:c1]
        vis[:, 3] = rows.raw[:, 0]
        mask[:, 1] = True
    if c2 > c1:
        exp[:, :4] = val[:, c1:c2]
        r = lay.blk_raw[1]
        exp[:, 4:6] = rows.raw[:, r:r + 2]
        mask[:, 2] = True
    # viseme_blend / intensities: level x fap_quant may exceed 63 (fba.py docstring)
    vis[:, 2] = np.minimum(vis[:, 2], MAX_LEVEL)
    exp[:, [1, 3]] = np.minimum(exp[:, [1, 3]], MAX_LEVEL)
    numbers = first_number + np.cumsum(rows.skip + 1) - 1 - rows.skip[0]
    intra = np.zeros(n, dtype=bool)
    intra[0] = n > 0 and base is None
    return {"numbers": numbers, "values": values, "mask": mask, "viseme": vis,
            "expression": exp, "intra": intra, "levels": lev}


# -- the stream ----------------------------------------------------------------------------


class _StreamDecoder:
    def __init__(self, file: str, resync: bool) -> None:
        self.file = file
        self.resync = resync
        self.name = ""
        self.fps: float | None = None
        self.parts: list[dict[str, np.ndarray]] = []
        self.losses: list[Loss] = []
        self.last: int = -1  # last frame number decoded
        self.hint: int | None = None  # frame number announced by user data
        self.open_losses: list[int] = []  # losses waiting for the frame where decoding resumed

    def fail(self, offset: int, expected: str, found: str | None) -> None:
        frame = self.hint if self.hint is not None else self.last + 1
        err = StreamError(self.file, offset, frame, expected, found)
        if not self.resync:
            raise err
        self.losses.append(Loss(offset, frame, str(err)))
        self.open_losses.append(len(self.losses) - 1)
        self.hint = None

    def add(self, rows_list: list[_Rows]) -> None:
        for rows in rows_list:
            first = (self.hint if self.hint is not None else self.last + 1 + int(rows.skip[0]))
            self.hint = None
            part = _reconstruct(rows, first)
            if len(part["numbers"]) == 0:
                continue
            if rows.header.fps is not None:
                self.fps = rows.header.fps
            if self.open_losses:
                for i in self.open_losses:
                    loss = self.losses[i]
                    self.losses[i] = Loss(loss.offset, loss.frame, loss.reason,
                                          self._resume_offset,
                                          int(part["numbers"][0]) - self.last - 1)
                self.open_losses = []
            self.parts.append(part)
            self.last = int(part["numbers"][-1])

    def plane(self, seg: Segment) -> None:
        bits, where, bad = unpack_payload(seg.payload)
        end = len(bits)
        if bad >= 0:
            end = int(np.searchsorted(where, bad))
        self._resume_offset = seg.offset
        try:
            rows = _decode_plane(bits, end)
        except _Fault as f:
            self.add(f.rows)
            at = seg.payload_offset + (int(where[f.pos]) // 8 if f.pos < len(where)
                                       else len(seg.payload))
            if bad >= 0 and f.found == "the end of the payload":
                self.fail(seg.payload_offset + bad // 8,
                          "a stuffed 1 bit after 22 zero bits", "0")
            else:
                self.fail(at, f.expected, f.found)
            return
        self.add(rows)
        if bad >= 0:
            self.fail(seg.payload_offset + bad // 8, "a stuffed 1 bit after 22 zero bits", "0")

    def user_data(self, seg: Segment) -> None:
        p = seg.payload
        if p.startswith(NAME_TAG):
            self.name = p[len(NAME_TAG):].decode("utf-8", errors="replace")
        elif p.startswith(FRAME_TAG):
            digits = p[len(FRAME_TAG):]
            if not digits.isdigit() or len(digits) > 12:
                self.fail(seg.payload_offset + len(FRAME_TAG),
                          "the decimal frame number of the next intra frame (is the plane "
                          "start code 00 00 01 BB after it missing?)", digits[:20].hex(" "))
                return
            self.hint = int(digits)
        # other user data: not ours, ignored as MPEG-4 decoders do

    def run(self, data: bytes) -> Decoded:
        garbage, segments = split_segments(data)
        if garbage or not segments or segments[0].code != OBJECT_START:
            self.fail(0, "the FBA object start code 00 00 01 BA",
                      bytes(data[:4]).hex(" ") if data else "an empty stream")
        ended = False
        for seg in segments:
            if seg.code == OBJECT_START:
                if seg.payload:
                    self.fail(seg.payload_offset, "a start code after the object start code",
                              seg.payload[:8].hex(" "))
            elif seg.code == USER_DATA:
                self.user_data(seg)
            elif seg.code == PLANE_START:
                self.plane(seg)
            elif seg.code == SEQUENCE_END:
                ended = True
                break
            else:
                self.fail(seg.offset, "a start code of the FBA stream ("
                          + ", ".join(f"{k:02X} {v}" for k, v in START_CODE_NAMES.items()) + ")",
                          f"00 00 01 {seg.code:02X}")
        if not ended:
            self.fail(len(data), "the end of sequence code 00 00 01 B1 (a truncated stream?)",
                      "the end of the data")
        return self._result()

    def _result(self) -> Decoded:
        if not self.parts:
            return Decoded(self.name, self.fps, losses=self.losses)
        cat = {k: np.concatenate([p[k] for p in self.parts]) for k in self.parts[0]
               if k != "levels"}
        return Decoded(self.name, self.fps, cat["numbers"], cat["values"], cat["mask"],
                       cat["viseme"], cat["expression"], cat["intra"], self.losses)


def decode(data: bytes, *, resync: bool = False, file: str = "<stream>") -> Decoded:
    """Decode a coded FAP stream.

    Parameters
    ----------
    data
        The stream bytes.
    resync
        On damage, record a :class:`Loss` and resume at the next start code instead of
        raising.
    file
        Name used in error messages.

    Raises
    ------
    StreamError
        The stream is damaged (without ``resync``): names the byte offset and frame.
    """
    return _StreamDecoder(file, resync).run(data)


def decode_file(path: str | os.PathLike[str], *, resync: bool = False) -> Decoded:
    """Read and decode a ``.fba`` file (errors name it)."""
    return decode(read_bytes(Path(path)), resync=resync, file=str(path))


class MessageDecoder:
    """Decodes a stream one message at a time (live streaming).

    A message is what :meth:`workbench.coding.encode.Encoded.messages` gives: an intra frame
    with its start codes (the first one also opens the stream), or one P frame. P frames
    before the first intra frame (a receiver that joined mid-stream) cannot be decoded.
    """

    def __init__(self, file: str = "<live>") -> None:
        self.file = file
        self.name = ""
        self.fps: float | None = None
        self._hint: int | None = None
        self._rows: _Rows | None = None  # the last frames: layout, header, P models
        self._levels: np.ndarray | None = None  # their last levels
        self._last = -1

    @property
    def ready(self) -> bool:
        """True once an intra frame has been decoded (P frames can follow)."""
        return self._rows is not None

    def reset(self) -> None:
        """Forget the prediction state (after a gap: wait for the next intra frame)."""
        self._rows = None
        self._levels = None

    def _fail(self, offset: int, expected: str, found: str | None) -> StreamError:
        self.reset()
        return StreamError(self.file, offset, self._last + 1, expected, found)

    def _keep(self, rows: _Rows, part: dict[str, np.ndarray]) -> Decoded:
        self._rows = rows
        self._levels = part["levels"][-1]
        self._last = int(part["numbers"][-1])
        if rows.header.fps is not None:
            self.fps = rows.header.fps
        return Decoded(self.name, self.fps, part["numbers"], part["values"], part["mask"],
                       part["viseme"], part["expression"], part["intra"])

    def feed(self, message: bytes) -> Decoded:
        """Decode one message; returns its frames (usually one).

        Raises
        ------
        StreamError
            The message is damaged, or it is a P frame and no intra frame came before it
            (the state is then reset: frames decode again from the next intra frame).
        """
        message = bytes(message)
        if message.startswith(b"\x00\x00\x01"):
            return self._feed_segments(message)
        if self._rows is None:
            raise self._fail(0, "an intra frame before P frames (joined mid-stream, or after "
                             "a gap)", "a P frame")
        bits, where, bad = unpack_payload(message)
        end = len(bits) if bad < 0 else int(np.searchsorted(where, bad))
        try:
            rows, _, status = _decode_p(bits, 0, end, _Rows(
                self._rows.lay, self._rows.header, np.zeros((0, len(self._rows.lay.names)),
                                                            dtype=np.int64),
                np.zeros((0, self._rows.lay.n_raw), dtype=np.uint8), np.zeros(0, np.int64),
                np.zeros(1, np.int64)), self._rows.models)
        except _Fault as f:
            raise self._fail(int(where[min(f.pos, len(where) - 1)]) // 8 if len(where) else 0,
                             f.expected, f.found) from None
        if status != END:
            raise self._fail(0, "one P frame", "an intra frame without start code")
        lev = self._levels + np.cumsum(rows.sym, axis=0)
        if ((lev < rows.lay.i_lo) | (lev > rows.lay.i_hi)).any():
            raise self._fail(0, "values within the ranges of the last intra frame",
                             "a value outside them")
        first = self._last + 1 + int(rows.skip[0]) if len(rows.skip) else self._last + 1
        return self._keep(rows, _reconstruct(rows, first, self._levels))

    def _feed_segments(self, message: bytes) -> Decoded:
        _, segments = split_segments(message)
        out: list[Decoded] = []
        for seg in segments:
            if seg.code == USER_DATA:
                if seg.payload.startswith(NAME_TAG):
                    self.name = seg.payload[len(NAME_TAG):].decode("utf-8", errors="replace")
                elif seg.payload.startswith(FRAME_TAG) and seg.payload[len(FRAME_TAG):].isdigit():
                    self._hint = int(seg.payload[len(FRAME_TAG):])
            elif seg.code == PLANE_START:
                bits, where, bad = unpack_payload(seg.payload)
                end = len(bits) if bad < 0 else int(np.searchsorted(where, bad))
                try:
                    rows_list = _decode_plane(bits, end)
                except _Fault as f:
                    at = int(where[min(f.pos, len(where) - 1)]) // 8 if len(where) else 0
                    raise self._fail(seg.payload_offset + at, f.expected, f.found) from None
                for rows in rows_list:
                    first = (self._hint if self._hint is not None
                             else self._last + 1 + int(rows.skip[0]))
                    self._hint = None
                    out.append(self._keep(rows, _reconstruct(rows, first)))
            elif seg.code not in (OBJECT_START, SEQUENCE_END):
                raise self._fail(seg.offset, "a start code of the FBA stream",
                                 f"00 00 01 {seg.code:02X}")
        if not out:
            return Decoded(self.name, self.fps)
        return Decoded(self.name, self.fps, *(np.concatenate([getattr(d, k) for d in out])
                                              for k in ("numbers", "values", "mask", "viseme",
                                                        "expression", "intra")))
