"""Malformed ``.fap`` files: each raises one ParseError naming file and line.

The corpus lives in ``tests/data/bad/fap/``; the table below says, for every
file, the line the error must point at (``None``: not tied to a line) and a
fragment of what the message must say was expected or found.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from errorchecks import assert_clear_error

from workbench.animation.fapfile import fap_info, iter_fap, read_fap
from workbench.errors import ParseError

BAD_FAP = Path(__file__).resolve().parents[1] / "data" / "bad" / "fap"

# file -> (line, fragment of the message)
EXPECTED: dict[str, tuple[int | None, str]] = {
    "mask_short.fap": (4, "mask line of 68 tokens"),
    "mask_bad_token.fap": (3, "mask token 0 or 1 for FAP 1, found '2'"),
    "value_count.fap": (5, "3 values after the frame number (from the mask on line 4"),
    "value_count_fap1.fap": (3, "5 values after the frame number (from the mask on line 2"),
    "value_text.fap": (5, "a number for FAP 4, found 'abc'"),
    "value_underscore.fap": (3, "a number for FAP 3, found '1_000'"),
    "value_nan.fap": (4, "a finite number for FAP 19, found 'nan'"),
    "value_inf.fap": (5, "a finite number for FAP 3, found '-inf'"),
    "value_overflow.fap": (3, "a finite number for FAP 5, found '1e999'"),
    "frame_repeated.fap": (7, "frame number greater than 1 (the frame on line 5)"),
    "frame_decreasing.fap": (6, "frame number greater than 5 (the frame on line 3)"),
    "frame_not_integer.fap": (3, "frame number (non-negative integer)"),
    "frame_negative.fap": (3, "frame number (non-negative integer)"),
    "truncated.fap": (2, "3 frames as the header announces, found '2 frames"),
    "mask_at_eof.fap": (4, "a value line after this mask line, found 'end of file'"),
    "header_short.fap": (1, "header line 'version name fps nframes'"),
    "header_version.fap": (1, "version number"),
    "header_fps.fap": (1, "positive frame rate"),
    "header_fps_zero.fap": (1, "positive frame rate"),
    "header_nframes.fap": (1, "integer frame count"),
    "only_comments.fap": (None, "header line 'version name fps nframes', found 'end of file'"),
    "viseme_range.fap": (3, "viseme_select1 must be in 0..14, got 20"),
    "viseme_not_integer.fap": (3, "integer fields for FAP 1"),
    "expression_range.fap": (3, "expression_intensity1 must be in 0..63, got 64"),
    "headerless_bad_mask.fap": (1, "mask token 0 or 1 for FAP 1, found '3'"),
    # issue 13: rates, gaps and values no player can honour; hostile bytes
    "header_fps_huge.fap": (1, "frame rate (fps) as the 3rd header field, 0.1 to 1000"),
    "header_fps_tiny.fap": (1, "frame rate (fps) as the 3rd header field, 0.1 to 1000"),
    "frame_gap.fap": (5, "a frame number at most 90000 after 0 (the frame on line 3)"),
    "value_huge.fap": (5, "a value for FAP 4 within 100x its standard range"),
    "value_line_backtrack.fap": (3, "a number for FAP 16, found '12x'"),
    "value_nul.fap": (3, "a number for FAP 4, found '3\\x004'"),
    "line_100.fap": (100, "integer frame count as the last header field, found 'one'"),
}


def test_corpus_and_table_agree():
    on_disk = {p.name for p in BAD_FAP.glob("*.fap")}
    assert on_disk == set(EXPECTED)


def _check(exc: ParseError, path: Path) -> None:
    line, fragment = EXPECTED[path.name]
    assert_clear_error(exc, path, ParseError, line, fragment)
    assert str(exc).startswith(f"{path}:{line}: " if line is not None else f"{path}: ")


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_read_fap_raises_one_clear_error(name):
    path = BAD_FAP / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # e.g. the headerless warning before the error
        with pytest.raises(ParseError) as info:
            read_fap(path)
    _check(info.value, path)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_streaming_and_info_raise_the_same_error(name):
    path = BAD_FAP / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(ParseError) as streamed:
            for _ in iter_fap(path):
                pass
        with pytest.raises(ParseError) as summarised:
            fap_info(path)
    assert str(streamed.value) == str(summarised.value)
    _check(streamed.value, path)


def test_truncated_file_yields_the_frames_before_the_error():
    # Streaming cannot know a file is short before its end: the frames that
    # are there come out, then the error.
    got = []
    with pytest.raises(ParseError):
        for frame in iter_fap(BAD_FAP / "truncated.fap"):
            got.append(frame.number)
    assert got == [0, 1]


def test_missing_file_is_a_parse_error(tmp_path):
    with pytest.raises(ParseError, match="nope.fap"):
        read_fap(tmp_path / "nope.fap")
