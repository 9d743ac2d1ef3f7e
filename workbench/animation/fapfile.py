"""The ASCII ``.fap`` file: reader (streaming) and writer.

Format (``reference/mpeg4/fap_file_format.md`` section 1)::

    # comments: any line whose first non-blank character is '#'
    2.1 name 25 3                  <- header: version name fps nframes
    0 0 1 1 0 ... (68 tokens)      <- mask line: 0/1 per FAP 1..68
    0 120 -40                      <- value line: frame number, then values

Per frame a mask line and a value line. In the value line FAP 1 (viseme) takes
4 integers and FAP 2 (expression) 6 integers when masked (select1, intensity1,
select2, intensity2, init_face, def: SOURCES.md D9, D18); every masked FAP
3..68 takes one number in FAPU (AU for rotations).

What the reader accepts
-----------------------
* ``#`` comment lines and blank lines anywhere (before the header, between
  frames, a bare ``#``); spaces or tabs; LF, CRLF or CR line ends; a UTF-8 BOM.
* Versions 2.0, 2.1 and 2.2. Values are never rescaled by version: VREng
  divides version-2.0 values by 20 and this reader does not, which it says in
  a :class:`FapFormatWarning` (SOURCES.md D10).
* Decimal values (Xface); frame numbers starting at any non-negative number
  (0 or 1 in practice), strictly increasing, gaps allowed up to one hour of
  frames at the file's rate (:data:`~workbench.animation.fap.MAX_GAP_S`; a
  player holds a gap frame by frame, so a gap of 10**14 frames is an error).
* A frame rate within :data:`~workbench.animation.fap.FPS_RANGE` (0.1 to 1000
  frames/s). Values outside the standard's range of their FAP
  (:func:`~workbench.animation.fap.standard_extent`, in magnitude) are read
  with one warning; values beyond 100 times that are an error naming the line.
* A frame with an all-zero mask whose value line holds only the frame number.
* Non-conforming writers, each read with one :class:`FapFormatWarning` per
  file that says what was assumed:

  - no header at all (SEMAINE ``example2.fap``): read when the first line is
    a 0/1 mask line; version and fps are then unknown (``None``);
  - 69 mask tokens (Greta Java writes FAP 1..68 plus one extra): tokens
    1..68 are FAPs 1..68; the extra token is dropped (and, when it is 1, the
    last value on the value line with it);
  - FAP 1 and/or FAP 2 written as one token (Greta, VREng), detected by the
    token count of the value line (``1 + n_low + (4 or 1) + (6 or 1)``, which
    is unambiguous): the token is taken as viseme_select1 (blend 63, select2
    0) or expression_select1 (intensity1 63, nothing else);
  - a header name containing spaces (Greta): the tokens between the version
    and the last two fields are joined with single spaces.
* A header frame count larger than the frames present is an error (truncated
  file); a count *smaller* than the frames present only warns and every
  frame is read (the data is complete and consistent, only the count is off).

The reader is line-based (one mask line, one value line per frame): a value
line wrapped over two lines is reported as a value-count error.

Every malformed file raises one :class:`~workbench.errors.ParseError` naming
the file, the line and what was expected. A streaming reader reports a
truncated file only when it reaches the end, after yielding the frames before.
"""

from __future__ import annotations

import os
import re
import stat
import warnings
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import replace
from itertools import pairwise
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from workbench.animation.fap import (
    EXPRESSION_FAP,
    FAP_SLOTS,
    FIRST_LOW_LEVEL,
    FPS_RANGE,
    MAX_GAP_S,
    N_FAPS,
    REFUSE_FACTOR,
    VISEME_FAP,
    ExpressionParam,
    FapFrame,
    FapSequence,
    FapStream,
    FapValueError,
    Timeline,
    VisemeParam,
    _unchecked_frame,
    check_fps,
    max_gap_frames,
    range_problem,
    range_text,
    standard_extent,
)
from workbench.atomic import atomic_write
from workbench.errors import ParseError, WorkbenchError
from workbench.io.text import NUMBER

#: The version this module writes.
WRITE_VERSION = "2.1"

#: Versions read without a version warning (2.0 gets its own warning).
KNOWN_VERSIONS = (2.0, 2.1, 2.2)

# re.ASCII: int() and float() would accept other scripts' digits too.
_NUM_RE = re.compile(NUMBER, re.ASCII)
# Whole-line check: one regex call per line instead of one per token. Python's
# float() alone would also accept "nan", "inf" and "1_000". NUMBER matches a
# number in one way only, so a bad token late in a long line costs linear time
# (the former ``\d+\.?\d*`` backtracked exponentially in the count of values).
_NUM_LINE_RE = re.compile(rf"{NUMBER}(?:\s+{NUMBER})*", re.ASCII)
# at most 18 digits: int() refuses texts over 4300 digits, and no count or frame number is longer
_UINT_RE = re.compile(r"\d{1,18}", re.ASCII)
_MASK_TOKENS = frozenset(("0", "1"))
# Greta Java writes one mask token more than there are FAPs.
_GRETA_MASK_LEN = N_FAPS + 1


class _Mask(NamedTuple):
    mask: np.ndarray  # (69,) bool, read-only, shared by frames with the same mask line
    extra: int  # 1 when Greta's 69th token was 1: one more value ends the value line
    low: np.ndarray  # masked low-level FAP numbers, ascending
    has_v: bool  # FAP 1 masked
    has_e: bool  # FAP 2 masked


class FapFormatWarning(UserWarning):
    """A ``.fap`` file deviates from the format but could be read.

    Attributes
    ----------
    file
        The file being read or written.
    line
        1-based line number the warning refers to, or ``None``.
    detail
        The message without the ``file:line:`` prefix.
    """

    def __init__(self, detail: str, file: str | os.PathLike[str], line: int | None = None):
        self.file = str(file)
        self.line = line
        self.detail = detail
        where = self.file if line is None else f"{self.file}:{line}"
        super().__init__(f"{where}: {detail}")


def _looks_like_mask(tokens: list[str]) -> bool:
    # 68 (or Greta's 69) small integers cannot be a 4-field header: treat the
    # line as a mask line, so that a bad token is reported as a mask error.
    return len(tokens) in (N_FAPS, _GRETA_MASK_LEN) and all(
        _UINT_RE.fullmatch(t) for t in tokens
    )


class FapReader:
    """Streaming reader of one ``.fap`` file (use :func:`open_fap`).

    The header (and the first frame, to know its number) is read when the
    reader is created; iterating yields :class:`~workbench.animation.fap.FapFrame`
    objects one at a time, reading the file line by line. A reader can be
    iterated once. Use it as a context manager (or call :meth:`close`).

    Attributes
    ----------
    path
        The file.
    header
        :class:`~workbench.animation.fap.FapStream`: version, name, fps, the header's
        frame count (``None`` without header) and the first frame number.
    warnings
        Messages of the :class:`FapFormatWarning` s raised so far.
    """

    def __init__(self, path: str | os.PathLike[str], *, emit_warnings: bool = True) -> None:
        self.path = Path(path)
        self.warnings: list[str] = []
        self._emit = emit_warnings
        self._warned: set[str] = set()
        self._lineno = 0
        self._count = 0
        self._prev_number = -1  # frame numbers must increase from here
        self._prev_line = 0
        self._pending_mask: tuple[int, str] | None = None
        self._mask_cache: tuple[str | None, _Mask | None] = (None, None)
        self._iterated = False
        self._header_line: int | None = None
        self._max_gap = max_gap_frames(None)  # until the header gives the rate
        self._extent = standard_extent()
        self._refuse = REFUSE_FACTOR * self._extent
        try:
            if not stat.S_ISREG(os.stat(self.path).st_mode):  # /dev/zero: one endless line
                raise ParseError(self.path, None, "a regular .fap file",
                                 "a device, pipe or folder")
            self._fh: IO[str] = open(
                self.path, encoding="utf-8-sig", errors="replace", newline=None
            )
        except OSError as exc:
            raise ParseError(self.path, None, "a readable .fap file", exc.strerror) from exc
        try:
            self.header = self._read_header()
            self._first = self._read_frame()
            if self._first is not None:
                self.header = replace(self.header, first_frame=self._first.number)
        except BaseException:
            self._fh.close()
            raise

    # -- plumbing -------------------------------------------------------
    def close(self) -> None:
        """Close the file."""
        self._fh.close()

    def __enter__(self) -> FapReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _warn(self, key: str, detail: str, line: int | None) -> None:
        # One warning per kind and file: a Greta file would otherwise warn
        # on every frame.
        if key in self._warned:
            return
        self._warned.add(key)
        w = FapFormatWarning(detail, self.path, line)
        self.warnings.append(str(w))
        if self._emit:
            warnings.warn(w, stacklevel=2)

    def _error(self, line: int | None, expected: str, found: str | None = None) -> ParseError:
        return ParseError(self.path, line, expected, found)

    def _next_line(self) -> tuple[int, str] | None:
        """Next line that is neither blank nor a comment: (line number, text)."""
        for raw in self._fh:
            self._lineno += 1
            text = raw.strip()
            if text and not text.startswith("#"):
                return self._lineno, text
        return None

    # -- header ---------------------------------------------------------
    def _read_header(self) -> FapStream:
        got = self._next_line()
        if got is None:
            raise self._error(None, "a header line 'version name fps nframes'", "end of file")
        lineno, text = got
        tokens = text.split()
        if _looks_like_mask(tokens):
            self._warn(
                "headerless",
                f"no header line 'version name fps nframes': read mask/value line pairs "
                f"from line {lineno}; version and fps are unknown",
                lineno,
            )
            self._pending_mask = (lineno, text)
            return FapStream(None, self.path.stem, None, None)
        self._header_line = lineno
        expected = "a header line 'version name fps nframes'"
        if len(tokens) < 4:
            raise self._error(lineno, expected, text)
        version, fps_tok, n_tok = tokens[0], tokens[-2], tokens[-1]
        if not _NUM_RE.fullmatch(version):
            raise self._error(lineno, "a version number (2.0-2.2) as the first header field",
                              version)
        v = float(version)
        if v == 2.0:
            self._warn(
                "v2.0",
                "version 2.0: values are read as written, NOT divided by 20 as VREng does "
                "for version 2.0 files",
                lineno,
            )
        elif not KNOWN_VERSIONS[0] <= v <= KNOWN_VERSIONS[-1]:
            self._warn(
                "version",
                f"version {version} is outside 2.0-2.2; read with the 2.1 layout",
                lineno,
            )
        name = " ".join(tokens[1:-2])
        if len(tokens) > 4:
            self._warn(
                "name-spaces",
                f"header has {len(tokens)} fields instead of 4: took {name!r} (fields 2.."
                f"{len(tokens) - 2} joined) as the name",
                lineno,
            )
        if "\ufffd" in name:
            self._warn("name-utf8", "header name is not valid UTF-8 (bytes replaced)", lineno)
        if not _NUM_RE.fullmatch(fps_tok) or check_fps(float(fps_tok)):
            lo, hi = FPS_RANGE
            raise self._error(lineno, f"a positive frame rate (fps) as the 3rd header field, "
                              f"{lo:g} to {hi:g} frames/s", fps_tok)
        if not _UINT_RE.fullmatch(n_tok):
            raise self._error(
                lineno, "a non-negative integer frame count as the last header field", n_tok
            )
        self._max_gap = max_gap_frames(float(fps_tok))
        return FapStream(version, name, float(fps_tok), int(n_tok))

    # -- frames ---------------------------------------------------------
    def _parse_mask(self, lineno: int, text: str) -> _Mask:
        if text == self._mask_cache[0]:
            # Runs of identical mask lines are the rule; parse each text once.
            return self._mask_cache[1]
        tokens = text.split()
        n = len(tokens)
        if n not in (N_FAPS, _GRETA_MASK_LEN):
            raise self._error(
                lineno, f"a mask line of {N_FAPS} tokens (0 or 1, one per FAP 1..{N_FAPS})",
                f"{n} tokens",
            )
        if not set(tokens) <= _MASK_TOKENS:
            for i, t in enumerate(tokens):
                if t not in _MASK_TOKENS:
                    raise self._error(lineno, f"mask token 0 or 1 for FAP {i + 1}", t)
        extra = False
        if n == _GRETA_MASK_LEN:
            extra = tokens[-1] == "1"
            self._warn(
                "greta-mask-extra" if extra else "greta-mask",
                f"mask line has {n} tokens (Greta writes one extra): used tokens "
                f"1..{N_FAPS} as FAPs 1..{N_FAPS} and ignored token {n}"
                + (" and the last value of the value line" if extra else ""),
                lineno,
            )
        mask = np.zeros(FAP_SLOTS, dtype=bool)
        mask[1:] = [t == "1" for t in tokens[:N_FAPS]]
        mask.setflags(write=False)
        low = np.flatnonzero(mask[FIRST_LOW_LEVEL:]) + FIRST_LOW_LEVEL
        parsed = _Mask(mask, int(extra), low, bool(mask[VISEME_FAP]), bool(mask[EXPRESSION_FAP]))
        self._mask_cache = (text, parsed)
        return parsed

    def _read_frame(self) -> FapFrame | None:
        if self._pending_mask is not None:
            mask_line, text = self._pending_mask
            self._pending_mask = None
        else:
            got = self._next_line()
            if got is None:
                return None
            mask_line, text = got
        mask = self._parse_mask(mask_line, text)
        got = self._next_line()
        if got is None:
            raise self._error(mask_line, "a value line after this mask line", "end of file")
        frame = self._parse_values(got[0], got[1], mask, mask_line)
        self._count += 1
        return frame

    def _parse_values(self, lineno: int, text: str, parsed: _Mask, mask_line: int) -> FapFrame:
        # Hot path (once per frame): few temporaries, slices only where needed.
        tokens = text.split()
        num_tok = tokens[0]
        if not _UINT_RE.fullmatch(num_tok):
            raise self._error(
                lineno, "a frame number (non-negative integer) starting the value line", num_tok
            )
        number = int(num_tok)
        if number <= self._prev_number:
            raise self._error(
                lineno,
                f"a frame number greater than {self._prev_number} (the frame on line "
                f"{self._prev_line})",
                num_tok,
            )
        if self._prev_number >= 0 and number - self._prev_number > self._max_gap:
            raise self._error(
                lineno,
                f"a frame number at most {self._max_gap} after {self._prev_number} (the "
                f"frame on line {self._prev_line}): a gap is held frame by frame, and one "
                f"of more than {MAX_GAP_S / 3600:g} hour at the file's rate is not played",
                num_tok,
            )
        mask, extra, low_faps, has_v, has_e = parsed
        n_low = len(low_faps)
        n_rest = len(tokens) - 1
        nv = ne = 0
        if has_v or has_e:
            nv, ne = self._high_level_counts(lineno, n_rest, parsed, mask_line)
        elif n_rest != n_low + extra:
            raise self._error(lineno, self._count_text(n_low, False, False, extra, mask_line),
                              f"{n_rest} values")
        if not _NUM_LINE_RE.fullmatch(text):
            self._raise_bad_token(lineno, tokens[1:], nv, ne, low_faps)
        viseme = expression = None
        start = 1
        if has_v:
            viseme = self._viseme(lineno, tokens[1:1 + nv])
            start += nv
        if has_e:
            expression = self._expression(lineno, tokens[start:start + ne])
            start += ne
        values = np.zeros(FAP_SLOTS)
        if n_low:
            values[low_faps] = [float(t) for t in tokens[start:start + n_low]]
            if not np.isfinite(values).all():  # e.g. 1e999: numeric text, infinite value
                k = int(np.flatnonzero(~np.isfinite(values))[0])
                raise self._error(lineno, f"a finite number for FAP {k}",
                                  tokens[start + int(np.searchsorted(low_faps, k))])
            size = np.abs(values[low_faps])
            # once warned, only a value to refuse needs the slow path
            if (size > self._extent[low_faps]).any() and (
                    "range" not in self._warned or (size > self._refuse[low_faps]).any()):
                self._check_range(lineno, values, mask, tokens[start:start + n_low], low_faps)
        self._prev_number = number
        self._prev_line = lineno
        # Everything FapFrame validates was checked above (the mask and its
        # records, finite values, zeros elsewhere), so skip re-validation.
        return _unchecked_frame(number, values, mask, viseme, expression)

    def _check_range(self, lineno: int, values: np.ndarray, mask: np.ndarray,
                     tokens: list[str], low_faps: np.ndarray) -> None:
        """Refuse values far beyond the standard's range; warn once about the others."""
        k, verdict = range_problem(values, mask)
        token = tokens[int(np.searchsorted(low_faps, k))]
        if verdict == "refuse":
            raise self._error(
                lineno, f"a value for FAP {k} within {REFUSE_FACTOR:g}x its standard "
                f"range ({range_text(k)})", token)
        self._warn(
            "range",
            f"a value outside the standard's range: {token} for {range_text(k)}; played as "
            "written (later values outside their range are not reported)",
            lineno,
        )

    def _high_level_counts(
        self, lineno: int, n_rest: int, parsed: _Mask, mask_line: int
    ) -> tuple[int, int]:
        """Fields taken by FAP 1 and FAP 2: standard 4/6, or 1 (Greta, VREng)."""
        n_low = len(parsed.low)
        v_opts = (VisemeParam.N_FIELDS, 1) if parsed.has_v else (0,)
        e_opts = (ExpressionParam.N_FIELDS, 1) if parsed.has_e else (0,)
        # The (v, e) combinations give distinct counts, so at most one fits.
        for v in v_opts:
            for e in e_opts:
                if n_low + v + e + parsed.extra == n_rest:
                    return v, e
        raise self._error(
            lineno,
            self._count_text(n_low, parsed.has_v, parsed.has_e, parsed.extra, mask_line),
            f"{n_rest} values",
        )

    @staticmethod
    def _count_text(n_low: int, has_v: bool, has_e: bool, n_extra: int, mask_line: int) -> str:
        nv = VisemeParam.N_FIELDS if has_v else 0
        ne = ExpressionParam.N_FIELDS if has_e else 0
        parts = [f"{n_low} low-level"]
        if has_v:
            parts.insert(0, f"{nv} for FAP 1")
        if has_e:
            parts.insert(int(has_v), f"{ne} for FAP 2")
        if n_extra:
            parts.append("1 for the extra Greta mask token")
        text = (f"{n_low + nv + ne + n_extra} values after the frame number (from the mask on "
                f"line {mask_line}: " + " + ".join(parts) + ")")
        if has_v or has_e:
            alt = sorted({n_low + n_extra + v + e for v in ((nv, 1) if has_v else (0,))
                          for e in ((ne, 1) if has_e else (0,))} - {n_low + nv + ne + n_extra})
            text += f" or {' or '.join(map(str, alt))} with FAP 1/2 written as one token"
        return text

    def _raise_bad_token(
        self, lineno: int, rest: list[str], nv: int, ne: int, low_faps: np.ndarray
    ) -> None:
        labels = ["FAP 1 (viseme)"] * nv + ["FAP 2 (expression)"] * ne
        labels += [f"FAP {k}" for k in low_faps]
        labels += ["the extra Greta value"] * (len(rest) - len(labels))
        for label, t in zip(labels, rest, strict=True):
            if not _NUM_RE.fullmatch(t):
                what = "a finite number" if t.lower().lstrip("+-") in (
                    "nan", "inf", "infinity") else "a number"
                raise self._error(lineno, f"{what} for {label}", t)
        raise self._error(lineno, "numbers separated by spaces or tabs", " ".join(rest))

    def _ints(self, lineno: int, tokens: list[str], what: str) -> list[int]:
        out = []
        for t in tokens:
            f = float(t)
            if not f.is_integer():
                raise self._error(lineno, f"integer fields for {what}", t)
            out.append(int(f))
        return out

    def _viseme(self, lineno: int, tokens: list[str]) -> VisemeParam:
        fields = self._ints(lineno, tokens, "FAP 1 (viseme)")
        try:
            if len(fields) == 1:
                self._warn(
                    "fap1-one-token",
                    "FAP 1 written as one token instead of 4 fields (Greta/VREng style): "
                    "assumed it is viseme_select1, with viseme_select2 0, viseme_blend 63, "
                    "viseme_def 0",
                    lineno,
                )
                return VisemeParam(fields[0])
            return VisemeParam(*fields)
        except FapValueError as exc:
            raise self._error(lineno, f"a valid FAP 1 viseme record ({exc})",
                              " ".join(tokens)) from None

    def _expression(self, lineno: int, tokens: list[str]) -> ExpressionParam:
        fields = self._ints(lineno, tokens, "FAP 2 (expression)")
        try:
            if len(fields) == 1:
                self._warn(
                    "fap2-one-token",
                    "FAP 2 written as one token instead of 6 fields (Greta/VREng style): "
                    "assumed it is expression_select1, with intensity1 63, select2 0, "
                    "intensity2 0, init_face 0, expression_def 0",
                    lineno,
                )
                return ExpressionParam(fields[0])
            return ExpressionParam(*fields)
        except FapValueError as exc:
            raise self._error(lineno, f"a valid FAP 2 expression record ({exc})",
                              " ".join(tokens)) from None

    def _check_count(self) -> None:
        announced = self.header.n_frames
        if announced is None or announced == self._count:
            return
        if self._count < announced:
            raise self._error(
                self._header_line,
                f"{announced} frames as the header announces",
                f"{self._count} frames before the end of the file (line {self._lineno})",
            )
        self._warn(
            "count",
            f"header announces {announced} frames but the file has {self._count}: "
            "read all of them",
            self._header_line,
        )

    def __iter__(self) -> Iterator[FapFrame]:
        if self._iterated:
            raise WorkbenchError(f"{self.path}: a FapReader can be iterated only once")
        self._iterated = True
        return self._frames()

    def _frames(self) -> Iterator[FapFrame]:
        try:
            frame = self._first
            self._first = None
            while frame is not None:
                yield frame
                frame = self._read_frame()
            self._check_count()
        finally:
            self.close()


def open_fap(path: str | os.PathLike[str]) -> FapReader:
    """Open a ``.fap`` file for streaming.

    Parameters
    ----------
    path
        The file.

    Returns
    -------
    FapReader
        ``.header`` is available at once; iterate for the frames (one pass,
        line by line; memory does not grow with the file).

    Raises
    ------
    ParseError
        Header or first frame malformed (later frames raise while iterating).
    """
    return FapReader(path)


def iter_fap(path: str | os.PathLike[str]) -> Iterator[FapFrame]:
    """Yield the frames of a ``.fap`` file one at a time (streaming).

    Values are as in the file (no hold applied): see
    :func:`workbench.animation.fap.iter_held`.
    """
    with open_fap(path) as reader:
        yield from reader


def read_fap(path: str | os.PathLike[str]) -> FapSequence:
    """Read a whole ``.fap`` file.

    Returns
    -------
    FapSequence
        Header (``n_frames`` = frames read, ``first_frame`` set) and frames;
        ``.values_held()`` gives the ``(n_frames, 69)`` values after the hold
        rule.
    """
    with open_fap(path) as reader:
        frames = list(reader)
        header = replace(reader.header, n_frames=len(frames))
    return FapSequence(header, frames)


def _fmt_number(v: float) -> str:
    """Shortest text that reads back as exactly ``v``; integers without a dot."""
    v = float(v)
    if v == 0.0:
        return "-0" if np.signbit(v) else "0"
    if v.is_integer() and abs(v) < 2.0**53:
        return str(int(v))
    return repr(v)


def _name_token(name: str, path: Path) -> str:
    token = re.sub(r"\s+", "_", name.strip()) or "unnamed"
    if token != name:
        warnings.warn(
            FapFormatWarning(f"sequence name {name!r} written as {token!r} (one token)", path, 1),
            stacklevel=3,
        )
    return token


def write_fap(
    path: str | os.PathLike[str], header: FapStream, frames: Iterable[FapFrame]
) -> Path:
    """Write a ``.fap`` file atomically.

    Always writes version 2.1, one mask line (68 tokens) and one value line
    per frame, FAP 1 as 4 and FAP 2 as 6 integers, integer values without a
    decimal point and other values with the shortest text that reads back
    bit-identically (``repr``).

    Parameters
    ----------
    path
        Destination (replaced only once the file is complete).
    header
        ``name`` and ``fps`` are used (a name with spaces is written with
        ``_``, with a warning); ``version``, ``n_frames`` and ``first_frame``
        are ignored: the count and numbers come from ``frames``.
    frames
        Frames with strictly increasing numbers.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    FapValueError
        ``header.fps`` is ``None`` or outside :data:`~workbench.animation.fap.FPS_RANGE`,
        the frame numbers do not increase, or a value is one the reader refuses
        (beyond 100 x its FAP's standard range).
    """
    path = Path(path)
    if header.fps is None:
        raise FapValueError(f"{path}: cannot write a .fap file without a frame rate (fps)")
    if check_fps(header.fps):
        raise FapValueError(f"{path}: fps {header.fps:g}: give {check_fps(header.fps)}")
    seq: Sequence[FapFrame] = frames if isinstance(frames, Sequence) else list(frames)
    for a, b in pairwise(seq):
        if b.number <= a.number:
            raise FapValueError(
                f"{path}: frame numbers must increase (frame {b.number} after {a.number})"
            )
    for f in seq:  # what the reader would refuse is not written
        problem = range_problem(f.values, f.mask)
        if problem is not None and problem[1] == "refuse":
            k = problem[0]
            raise FapValueError(
                f"{path}: frame {f.number}: FAP {k} value {f.values[k]:g} is beyond "
                f"{REFUSE_FACTOR:g}x the standard's range ({range_text(k)})")
    name = _name_token(header.name, path)
    with atomic_write(path, "w", newline="\n") as fh:
        fh.write(f"{WRITE_VERSION} {name} {_fmt_number(header.fps)} {len(seq)}\n")
        for f in seq:
            fh.write(" ".join("1" if m else "0" for m in f.mask[1:]) + "\n")
            parts = [str(f.number)]
            if f.viseme is not None:
                parts.extend(str(x) for x in f.viseme.fields())
            if f.expression is not None:
                parts.extend(str(x) for x in f.expression.fields())
            low = f.masked
            parts.extend(_fmt_number(f.values[k]) for k in low[low >= FIRST_LOW_LEVEL])
            fh.write(" ".join(parts) + "\n")
    return path


def fap_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summarise a ``.fap`` file (streaming; what ``facewb fap-info --json`` prints).

    Returns
    -------
    dict
        ``path``, ``version`` (text or ``None``), ``name``, ``fps`` (or
        ``None``), ``n_frames`` (frames present), ``header_n_frames`` (as
        announced, ``None`` without header), ``first_frame``, ``last_frame``,
        ``played_frames`` (pictures ``facewb animate`` shows: every frame number
        from first to last, gaps held, see :class:`~workbench.animation.fap.Timeline`),
        ``duration_s`` (``played_frames / fps`` or ``None``), ``masked`` (sorted
        FAP numbers masked in any frame, 1 and 2 included), ``ranges``
        (``{fap number: [min, max]}`` of the values written for each masked
        low-level FAP, FAPU/AU), ``viseme_frames`` / ``expression_frames``
        (frames setting FAP 1 / 2) and ``warnings`` (the format warnings as
        strings; they are returned, not emitted).
    """
    with FapReader(path, emit_warnings=False) as reader:
        header = reader.header
        any_mask = np.zeros(FAP_SLOTS, dtype=bool)
        lo = np.full(FAP_SLOTS, np.inf)
        hi = np.full(FAP_SLOTS, -np.inf)
        n = 0
        last = None
        n_vis = n_exp = 0
        for f in reader:
            n += 1
            last = f.number
            any_mask |= f.mask
            m = f.mask
            lo[m] = np.minimum(lo[m], f.values[m])
            hi[m] = np.maximum(hi[m], f.values[m])
            n_vis += f.viseme is not None
            n_exp += f.expression is not None
        masked = [int(k) for k in np.flatnonzero(any_mask)]
        timeline = Timeline(header.first_frame, last, header.fps)
        return {
            "path": str(path),
            "version": header.version,
            "name": header.name,
            "fps": header.fps,
            "n_frames": n,
            "header_n_frames": header.n_frames,
            "first_frame": header.first_frame,
            "last_frame": last,
            "played_frames": timeline.n_frames,
            "duration_s": timeline.duration_s,
            "masked": masked,
            "ranges": {k: [float(lo[k]), float(hi[k])] for k in masked if k >= FIRST_LOW_LEVEL},
            "viseme_frames": n_vis,
            "expression_frames": n_exp,
            "warnings": list(reader.warnings),
        }
