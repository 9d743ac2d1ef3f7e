"""FAP frames in memory: one frame's values, mask and high-level records.

A FAP stream is a sequence of :class:`FapFrame`. Each frame carries a *mask*
saying which Facial Animation Parameters it sets and a value for each of them.

Layout
------
``FapFrame.values`` and ``FapFrame.mask`` have length :data:`FAP_SLOTS` = 69
and are indexed by FAP number, so ``values[3]`` is open_jaw (FAP 3) and
``values[68]`` is pull_r_ear. Index 0 is unused (always 0 / ``False``).
FAPs 1 (viseme) and 2 (expression) are high-level: they are not numbers but
records (:class:`VisemeParam`, :class:`ExpressionParam`), so ``values[1]`` and
``values[2]`` are always 0 and ``mask[1]`` / ``mask[2]`` say whether
``frame.viseme`` / ``frame.expression`` are present. Low-level values
(FAPs 3..68) are in FAPU (rotations in AU = 1e-5 rad); they are integers in
the standard but any finite float is accepted (Xface writes decimals).

Invariant: a value whose mask bit is off is 0 (``values[~mask] == 0``).

Hold rule
---------
A FAP that a frame does not mask keeps its last value: per FAP, the value of
the most recent earlier frame that set it, or 0 (the neutral face) before any
frame set it. This is the MPEG-4 mask type 1 behaviour ("unsent FAPs keep
their previous value"); it applies to the viseme and expression records too
(they are absent until a frame sets them). The rule lives in one place,
:func:`iter_held`; :func:`hold_values` and :meth:`FapSequence.values_held`
are built on it.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

import numpy as np

from workbench import mpeg4
from workbench.errors import WorkbenchError

#: Number of FAPs in MPEG-4 (1 = viseme, 2 = expression, 3..68 low-level).
N_FAPS = 68

#: Length of a frame's ``values`` / ``mask`` arrays (index = FAP number, 0 unused).
FAP_SLOTS = N_FAPS + 1

#: FAP numbers of the high-level parameters.
VISEME_FAP = 1
EXPRESSION_FAP = 2

#: First low-level FAP number (open_jaw).
FIRST_LOW_LEVEL = 3

#: Largest viseme number (0 = none/rest, 1..14 the standard visemes).
MAX_VISEME = 14
#: Largest expression number (0 = neutral, 1..6 the primary expressions).
MAX_EXPRESSION = 6
#: Largest viseme_blend / expression intensity.
MAX_LEVEL = 63


class FapValueError(WorkbenchError, ValueError):
    """A FAP frame, record or stream header was built with invalid contents."""


def _check_int(name: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, (bool, np.bool_)):
        value = int(value)
    if not isinstance(value, (int, np.integer)):
        raise FapValueError(f"{name} must be an integer in {lo}..{hi}, got {value!r}")
    value = int(value)
    if not lo <= value <= hi:
        raise FapValueError(f"{name} must be in {lo}..{hi}, got {value}")
    return value


@dataclass(frozen=True)
class VisemeParam:
    """FAP 1: a blend of two visemes.

    Parameters
    ----------
    select1, select2
        Viseme numbers 0..14 (``visemes.csv``, :func:`workbench.mpeg4.viseme`).
    blend
        0..63: 63 shows only ``select1``, 0 only ``select2``, linear in
        between (visage reading, SOURCES.md D11).
    def_bit
        The ``viseme_def`` flag, 0 or 1 (its decoder meaning is not documented
        in the gathered sources; it is carried, not interpreted).
    """

    select1: int
    select2: int = 0
    blend: int = MAX_LEVEL
    def_bit: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "select1", _check_int("viseme_select1", self.select1, 0,
                                                       MAX_VISEME))
        object.__setattr__(self, "select2", _check_int("viseme_select2", self.select2, 0,
                                                       MAX_VISEME))
        object.__setattr__(self, "blend", _check_int("viseme_blend", self.blend, 0, MAX_LEVEL))
        object.__setattr__(self, "def_bit", _check_int("viseme_def", self.def_bit, 0, 1))

    #: Number of fields FAP 1 takes in a ``.fap`` value line.
    N_FIELDS = 4

    def fields(self) -> tuple[int, int, int, int]:
        """The four integers in file order (select1, select2, blend, def)."""
        return (self.select1, self.select2, self.blend, self.def_bit)


@dataclass(frozen=True)
class ExpressionParam:
    """FAP 2: two of the six primary expressions with their intensities.

    Field order follows the coder, decoder, OVR Annex A, Xface and GPAC
    (SOURCES.md D18): select1, intensity1, select2, intensity2, init_face, def.

    Parameters
    ----------
    select1, select2
        Expression numbers 0..6 (``expressions.csv``, :func:`workbench.mpeg4.expression`;
        0 = neutral).
    intensity1, intensity2
        0..63, scaling each expression independently.
    init_face, def_bit
        The ``init_face`` and ``expression_def`` flags, 0 or 1 (carried, not
        interpreted).
    """

    select1: int
    intensity1: int = MAX_LEVEL
    select2: int = 0
    intensity2: int = 0
    init_face: int = 0
    def_bit: int = 0

    #: Number of fields FAP 2 takes in a ``.fap`` value line.
    N_FIELDS = 6

    def __post_init__(self) -> None:
        checks = (
            ("select1", "expression_select1", MAX_EXPRESSION),
            ("intensity1", "expression_intensity1", MAX_LEVEL),
            ("select2", "expression_select2", MAX_EXPRESSION),
            ("intensity2", "expression_intensity2", MAX_LEVEL),
            ("init_face", "init_face", 1),
            ("def_bit", "expression_def", 1),
        )
        for attr, label, hi in checks:
            object.__setattr__(self, attr, _check_int(label, getattr(self, attr), 0, hi))

    def fields(self) -> tuple[int, int, int, int, int, int]:
        """The six integers in file order."""
        return (self.select1, self.intensity1, self.select2, self.intensity2,
                self.init_face, self.def_bit)


def _frozen_mask(a: np.ndarray) -> np.ndarray:
    # A read-only array that owns its data can be shared between frames (the
    # reader reuses one mask for runs of identical mask lines); anything else
    # is copied so that later changes by the caller cannot reach the frame.
    if isinstance(a, np.ndarray) and a.base is None and not a.flags.writeable:
        return a
    a = np.array(a, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class FapFrame:
    """One frame of FAP values.

    Parameters
    ----------
    number
        Frame number as written in the file (non-negative; the first frame is
        usually 0, some writers start at 1).
    values
        float64 array of length :data:`FAP_SLOTS` indexed by FAP number
        (index 0 unused; indices 1 and 2 are 0). Low-level values in FAPU
        (AU = 1e-5 rad for rotations). Must be finite; entries whose mask bit
        is off must be 0.
    mask
        bool array of length :data:`FAP_SLOTS`: ``mask[k]`` is set when the
        frame sets FAP ``k``. ``mask[0]`` is ``False``.
    viseme, expression
        The FAP 1 / FAP 2 records, present exactly when ``mask[1]`` /
        ``mask[2]`` is set.

    Both arrays are stored read-only (``values`` always as a private copy,
    with unmasked slots set to +0.0). Equality compares numbers,
    masks, records and values (``np.array_equal``).
    """

    number: int
    values: np.ndarray
    mask: np.ndarray
    viseme: VisemeParam | None = None
    expression: ExpressionParam | None = None

    def __post_init__(self) -> None:
        n = self.number
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise FapValueError(f"frame number must be a non-negative integer, got {n!r}")
        object.__setattr__(self, "number", int(n))
        values = np.array(self.values, dtype=np.float64)  # always a private copy
        mask = _frozen_mask(self.mask)
        if values.shape != (FAP_SLOTS,):
            raise FapValueError(
                f"frame {n}: values must have shape ({FAP_SLOTS},) "
                f"(index = FAP number), got {values.shape}"
            )
        if mask.shape != (FAP_SLOTS,) or mask.dtype != np.bool_:
            raise FapValueError(
                f"frame {n}: mask must be a bool array of shape ({FAP_SLOTS},), "
                f"got {mask.dtype} {mask.shape}"
            )
        if mask[0]:
            raise FapValueError(f"frame {n}: mask[0] is unused and must be False")
        # ndarray methods, not np.all/np.any: this runs once per frame read.
        if not np.isfinite(values).all():
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise FapValueError(f"frame {n}: FAP {bad} value is not finite")
        if values[0] or values[1] or values[2]:
            raise FapValueError(
                f"frame {n}: values[0..2] must be 0 (FAP 1/2 live in .viseme and .expression)"
            )
        off = ~mask
        if values[off].any():
            bad = int(np.flatnonzero(off & (values != 0))[0])
            raise FapValueError(f"frame {n}: FAP {bad} has a value but its mask bit is off")
        values[off] = 0.0  # -0.0 -> 0.0, so that unmasked slots are bit-identical
        if self.viseme is not None and not isinstance(self.viseme, VisemeParam):
            raise FapValueError(f"frame {n}: viseme must be a VisemeParam record")
        if self.expression is not None and not isinstance(self.expression, ExpressionParam):
            raise FapValueError(f"frame {n}: expression must be an ExpressionParam record")
        if bool(mask[VISEME_FAP]) != (self.viseme is not None):
            raise FapValueError(f"frame {n}: mask[1] must be set exactly when a viseme is given")
        if bool(mask[EXPRESSION_FAP]) != (self.expression is not None):
            raise FapValueError(
                f"frame {n}: mask[2] must be set exactly when an expression is given"
            )
        values.setflags(write=False)
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "mask", mask)

    @property
    def masked(self) -> np.ndarray:
        """FAP numbers this frame sets, ascending (int array)."""
        return np.flatnonzero(self.mask)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FapFrame):
            return NotImplemented
        return (
            self.number == other.number
            and np.array_equal(self.mask, other.mask)
            and np.array_equal(self.values, other.values)
            and self.viseme == other.viseme
            and self.expression == other.expression
        )

    __hash__ = None  # type: ignore[assignment]  # mutable-looking arrays: not hashable

    def __repr__(self) -> str:
        parts = [f"{k}={self.values[k]:g}" for k in self.masked if k >= FIRST_LOW_LEVEL]
        if self.viseme is not None:
            parts.insert(0, f"viseme={self.viseme.fields()}")
        if self.expression is not None:
            parts.insert(int(self.viseme is not None), f"expression={self.expression.fields()}")
        shown = ", ".join(parts[:8]) + (", ..." if len(parts) > 8 else "")
        return f"FapFrame({self.number}: {shown})"


def _unchecked_frame(
    number: int,
    values: np.ndarray,
    mask: np.ndarray,
    viseme: VisemeParam | None,
    expression: ExpressionParam | None,
) -> FapFrame:
    """Build a frame without validation, taking ownership of both arrays.

    For readers that have already checked everything :class:`FapFrame`
    checks (shapes, finiteness, zero unmasked slots, records matching the
    mask): validating again costs more than parsing the line. The arrays
    are made read-only here.
    """
    values.setflags(write=False)
    mask.setflags(write=False)
    frame = object.__new__(FapFrame)
    setattr_ = object.__setattr__  # the dataclass is frozen
    setattr_(frame, "number", number)
    setattr_(frame, "values", values)
    setattr_(frame, "mask", mask)
    setattr_(frame, "viseme", viseme)
    setattr_(frame, "expression", expression)
    return frame


def empty_frame(number: int = 0) -> FapFrame:
    """A frame that sets nothing (all mask bits off)."""
    return FapFrame(number, np.zeros(FAP_SLOTS), np.zeros(FAP_SLOTS, dtype=bool))


FapKey = int | str


def _fap_number(key: FapKey) -> int:
    try:
        rec = mpeg4.fap(key)
    except WorkbenchError:
        raise
    except (LookupError, ValueError, TypeError) as exc:
        raise FapValueError(f"unknown FAP {key!r}: {exc}") from exc
    return int(rec.number)


def frame_from_values(
    values: Mapping[FapKey, float | VisemeParam | ExpressionParam],
    number: int = 0,
    viseme: VisemeParam | None = None,
    expression: ExpressionParam | None = None,
) -> FapFrame:
    """Build a frame from ``{FAP name or number: value}``.

    Parameters
    ----------
    values
        Low-level FAP values in FAPU (AU for rotations), keyed by FAP name
        (``"open_jaw"``) or number (``3``); names and numbers are resolved by
        :func:`workbench.mpeg4.fap`. Keys ``"viseme"`` / 1 and
        ``"expression"`` / 2 take a :class:`VisemeParam` / :class:`ExpressionParam`.
        Every key given is masked, even when its value is 0.
    number
        Frame number.
    viseme, expression
        Alternative way to give the FAP 1 / FAP 2 records.

    Returns
    -------
    FapFrame

    Examples
    --------
    >>> float(frame_from_values({"open_jaw": 512}).values[3])
    512.0
    """
    vals = np.zeros(FAP_SLOTS)
    mask = np.zeros(FAP_SLOTS, dtype=bool)
    for key, value in values.items():
        k = _fap_number(key)
        if mask[k]:
            raise FapValueError(f"FAP {k} given twice (key {key!r})")
        mask[k] = True
        if k == VISEME_FAP:
            if not isinstance(value, VisemeParam):
                raise FapValueError(f"FAP 1 (viseme) takes a VisemeParam record, got {value!r}")
            if viseme is not None:
                raise FapValueError("FAP 1 given both in values and as viseme=")
            viseme = value
        elif k == EXPRESSION_FAP:
            if not isinstance(value, ExpressionParam):
                raise FapValueError(
                    f"FAP 2 (expression) takes an ExpressionParam record, got {value!r}"
                )
            if expression is not None:
                raise FapValueError("FAP 2 given both in values and as expression=")
            expression = value
        else:
            if isinstance(value, (VisemeParam, ExpressionParam, bool)) or not isinstance(
                value, (int, float, np.integer, np.floating)
            ):
                raise FapValueError(f"FAP {k} ({key!r}) takes a number, got {value!r}")
            vals[k] = float(value)
    mask[VISEME_FAP] = viseme is not None
    mask[EXPRESSION_FAP] = expression is not None
    return FapFrame(number, vals, mask, viseme, expression)


def iter_held(frames: Iterable[FapFrame]) -> Iterator[FapFrame]:
    """Apply the hold rule: yield each frame with every FAP filled in.

    Parameters
    ----------
    frames
        Frames in stream order (any iterable; consumed lazily).

    Yields
    ------
    FapFrame
        Same frame number; FAPs 3..68 all masked, each holding the value of
        the latest frame (this one included) that set it, or 0 if none did
        yet. The viseme / expression is the latest record set so far
        (``mask[1]`` / ``mask[2]`` stay off until some frame sets them).
        Writing held frames gives a file that animates identically.
    """
    current = np.zeros(FAP_SLOTS)
    held_mask = np.zeros(FAP_SLOTS, dtype=bool)
    held_mask[FIRST_LOW_LEVEL:] = True
    viseme: VisemeParam | None = None
    expression: ExpressionParam | None = None
    for frame in frames:
        low = frame.mask.copy()
        low[:FIRST_LOW_LEVEL] = False
        current[low] = frame.values[low]
        if frame.viseme is not None:
            viseme = frame.viseme
        if frame.expression is not None:
            expression = frame.expression
        held_mask[VISEME_FAP] = viseme is not None
        held_mask[EXPRESSION_FAP] = expression is not None
        yield FapFrame(frame.number, current, held_mask, viseme, expression)


def iter_timed(frames: Iterable[FapFrame], max_gap: int | None = None) -> Iterator[FapFrame]:
    """One frame per frame number: the gaps a stream leaves are filled by holding.

    A ``.fap`` file may skip frame numbers (frames 0, 5, 10 at 10 fps last one
    second, not 0.3 s); a player at the file's frame rate needs a picture for
    every number. Each missing number gets the latest frame before it again
    (the hold rule in time), renumbered.

    Parameters
    ----------
    frames
        Held frames (:func:`iter_held`) with increasing numbers; consumed lazily.
    max_gap
        Largest step between two frame numbers to fill (e.g. :func:`max_gap_frames`);
        ``None``: no bound (the ``.fap`` reader already bounds a file's gaps).

    Yields
    ------
    FapFrame
        Frames numbered ``first, first + 1, ...`` up to the last one's number.

    Raises
    ------
    FapValueError
        A step between two frame numbers is larger than ``max_gap``.
    """
    prev: FapFrame | None = None
    for frame in frames:
        if prev is not None and max_gap is not None and frame.number - prev.number > max_gap:
            raise FapValueError(f"frame {frame.number} follows frame {prev.number}: a gap of "
                                f"more than {max_gap} frames is not filled")
        if prev is not None:
            for k in range(prev.number + 1, frame.number):
                yield FapFrame(k, prev.values, prev.mask, prev.viseme, prev.expression)
        yield frame
        prev = frame


#: Longest run of missing frame numbers held in time, in seconds of frames at the
#: stream's rate (a gap of 10**14 frames would otherwise play for ever).
MAX_GAP_S = 3600.0

#: Frame rates a stream may have, frames/s (both ends included): a header of 1e300
#: or 1e-300 fps means nothing a player or an encoder can honour.
FPS_RANGE = (0.1, 1000.0)

#: Rate assumed for a stream that states none (a headerless ``.fap`` file).
DEFAULT_FPS = 25.0

#: Values this many times beyond the standard's range are refused, not just warned about.
REFUSE_FACTOR = 100.0


def check_fps(fps: float) -> str | None:
    """Why ``fps`` (frames/s) is not a usable frame rate, or ``None`` when it is."""
    lo, hi = FPS_RANGE
    if not (np.isfinite(fps) and lo <= fps <= hi):
        return f"a frame rate between {lo:g} and {hi:g} frames/s"
    return None


def max_gap_frames(fps: float | None) -> int:
    """Largest step between two frame numbers :func:`iter_timed` fills (:data:`MAX_GAP_S`)."""
    return int(MAX_GAP_S * (fps or DEFAULT_FPS))


@dataclass(frozen=True)
class Timeline:
    """What a player shows of a stream: one picture per frame number, first to last.

    The one notion of a stream's length: ``facewb fap-info`` reports it and
    ``facewb animate`` plays it (:func:`iter_timed` fills the gaps).

    Parameters
    ----------
    first, last
        First and last frame numbers (``None`` for a stream without frames).
    fps
        Frames per second (``None`` when the stream does not say).
    """

    first: int | None
    last: int | None
    fps: float | None

    @property
    def n_frames(self) -> int:
        """Pictures played: ``last - first + 1`` (0 without frames)."""
        return 0 if self.first is None or self.last is None else self.last - self.first + 1

    @property
    def duration_s(self) -> float | None:
        """Playing time in seconds (``n_frames / fps``), ``None`` without a rate."""
        return self.n_frames / self.fps if self.fps else None


@functools.cache
def standard_ranges() -> tuple[np.ndarray, np.ndarray]:
    """The standard's value range of every low-level FAP.

    Returns
    -------
    lo, hi
        ``(69,)`` float64, read-only, FAPU (AU for rotations): the I-frame
        range of quantised values times the quantisation step
        (:mod:`workbench.mpeg4` tables); 0 for FAPs 0..2.
    """
    lo = np.zeros(FAP_SLOTS)
    hi = np.zeros(FAP_SLOTS)
    for rec in mpeg4.faps():
        if rec.number >= FIRST_LOW_LEVEL:
            qlo, qhi = rec.iframe_range
            lo[rec.number], hi[rec.number] = qlo * rec.quant_step, qhi * rec.quant_step
    lo.setflags(write=False)
    hi.setflags(write=False)
    return lo, hi


@functools.cache
def standard_extent() -> np.ndarray:
    """``(69,)`` largest magnitude of each FAP's standard range (FAPU / AU), read-only.

    Magnitudes, not signed bounds, are checked: real writers give
    unidirectional FAPs small negative values (Xface's open_jaw -4), which
    mean nothing worse than the neutral face.
    """
    lo, hi = standard_ranges()
    extent = np.maximum(np.abs(lo), np.abs(hi))
    extent.setflags(write=False)
    return extent


def range_problem(values: np.ndarray, mask: np.ndarray) -> tuple[int, str] | None:
    """The first masked low-level value beyond the standard's range (in magnitude).

    Parameters
    ----------
    values, mask
        ``(69,)`` FAP values (FAPU / AU) and which of them are set.

    Returns
    -------
    (fap number, "refuse" | "warn") or ``None``
        ``"refuse"`` when some magnitude is beyond :data:`REFUSE_FACTOR` x
        :func:`standard_extent` (that FAP is returned first), else ``"warn"``
        for the first beyond :func:`standard_extent`.
    """
    extent = standard_extent()
    low = mask.copy()
    low[:FIRST_LOW_LEVEL] = False
    size = np.abs(values)
    absurd = low & (size > REFUSE_FACTOR * extent)
    if absurd.any():
        return int(np.flatnonzero(absurd)[0]), "refuse"
    outside = low & (size > extent)
    if outside.any():
        return int(np.flatnonzero(outside)[0]), "warn"
    return None


def range_text(k: int) -> str:
    """``"FAP 3 (open_jaw), range 0..4320"``: FAP ``k``'s standard range in words."""
    lo, hi = standard_ranges()
    return f"FAP {k} ({mpeg4.fap(k).name}), range {lo[k]:g}..{hi[k]:g}"


def hold_values(frames: Iterable[FapFrame]) -> np.ndarray:
    """Low-level values of every frame after the hold rule.

    Parameters
    ----------
    frames
        Frames in stream order.

    Returns
    -------
    numpy.ndarray
        ``(n_frames, 69)`` float64, row ``i`` = frame ``i``, column = FAP
        number (columns 0..2 are 0), FAPU / AU.
    """
    rows = [f.values for f in iter_held(frames)]
    if not rows:
        return np.zeros((0, FAP_SLOTS))
    return np.stack(rows)


@dataclass(frozen=True)
class FapStream:
    """Metadata of a FAP stream (the ``.fap`` header plus what the frames say).

    Parameters
    ----------
    version
        Header version text (``"2.1"``), ``None`` for a file without header.
    name
        Sequence name (one token in the file; may be a Windows path).
    fps
        Frame rate in frames per second, ``None`` when unknown (no header).
    n_frames
        Frame count: the header's in a reader's ``.header``; the number of
        frames actually read in a :class:`FapSequence`; ``None`` when unknown.
    first_frame
        Number of the first frame (0 or 1 in practice), ``None`` when the
        stream has no frames.
    """

    version: str | None
    name: str
    fps: float | None
    n_frames: int | None
    first_frame: int | None = None

    def __post_init__(self) -> None:
        if self.fps is not None and not (np.isfinite(self.fps) and self.fps > 0):
            raise FapValueError(f"fps must be a positive number, got {self.fps!r}")
        if self.n_frames is not None and self.n_frames < 0:
            raise FapValueError(f"n_frames must be >= 0, got {self.n_frames}")


@dataclass(frozen=True, eq=False)
class FapSequence:
    """A whole FAP stream in memory: header and frames.

    Parameters
    ----------
    header
        Stream metadata; ``header.n_frames == len(frames)``.
    frames
        The frames as read (sparse masks, no hold applied).
    """

    header: FapStream
    frames: tuple[FapFrame, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        object.__setattr__(self, "frames", tuple(self.frames))

    def __len__(self) -> int:
        return len(self.frames)

    def __iter__(self) -> Iterator[FapFrame]:
        return iter(self.frames)

    def __getitem__(self, i: int) -> FapFrame:
        return self.frames[i]

    def values_held(self) -> np.ndarray:
        """``(n_frames, 69)`` low-level values after the hold rule (see :func:`hold_values`)."""
        return hold_values(self.frames)
