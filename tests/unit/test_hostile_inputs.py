"""The hostile shapes of issue 13, one test each: hangs, gaps, absurd rates, values and sizes.

The hang shapes run under ``pytest-timeout``: before the fix each took from seconds to
hours (the work doubled with every value added), now they finish in milliseconds, so a
generous timeout tells the two apart without timing anything. The linear-work check counts
what the matcher does instead: the same bad line 10x longer may cost about 10x, never 1000x.
"""

from __future__ import annotations

import re
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from workbench.animation.fap import (
    MAX_GAP_S,
    Timeline,
    iter_held,
    iter_timed,
    standard_extent,
    standard_ranges,
)
from workbench.animation.fapfile import FapFormatWarning, fap_info, open_fap, read_fap
from workbench.errors import ModelError, ParseError, WorkbenchError
from workbench.io import load_model
from workbench.io.text import FLOAT, NUMBER

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"


def _mask(*on: int) -> str:
    return " ".join("1" if k in on else "0" for k in range(1, 69))


def _put(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8", newline="\n")
    return p


# -- 1. hangs ---------------------------------------------------------------------------------


@pytest.mark.timeout(20)
@pytest.mark.parametrize("n", [14, 40, 66])
def test_fap_value_line_with_a_bad_last_token_fails_at_once(tmp_path, n):
    faps = range(3, 3 + n)
    p = _put(tmp_path, "slow.fap",
             f"2.1 slow 25 1\n{_mask(*faps)}\n0 " + " ".join(["1234"] * (n - 1)) + " 12x\n")
    with pytest.raises(ParseError, match=rf"slow\.fap:3: expected a number for FAP {2 + n}, "
                                         r"found '12x'"):
        read_fap(p)


@pytest.mark.timeout(20)
@pytest.mark.parametrize("byte", ["\x00", "\x1f"])
def test_control_bytes_in_a_real_value_line(third_party, tmp_path, byte):
    """One NUL or 0x1F in a real Xface file (the issue's trigger) is a clear error."""
    lines = third_party("xface", "joy.fap").read_text(encoding="latin-1").splitlines()
    k = next(i for i, ln in enumerate(lines) if i > 2 and len(ln.split()) > 10)
    lines[k] = lines[k].rstrip() + byte + "5"
    p = _put(tmp_path, "joy.fap", "\n".join(lines) + "\n")
    with pytest.raises(ParseError, match=rf"joy\.fap:{k + 1}: "):
        read_fap(p)


@pytest.mark.timeout(20)
@pytest.mark.parametrize("digits", [20, 30, 200])
def test_obj_vertex_line_of_long_integers_fails_at_once(tmp_path, digits):
    p = _put(tmp_path, "slow.obj", "v " + " ".join(["1" * digits] * 5) + " 1x\nf 1 1 1\n")
    with pytest.raises(ParseError, match=r"slow\.obj:1: expected a number in a vertex, found "
                                         r"'1x'"):
        load_model(p)


@pytest.mark.timeout(20)
def test_greta_point_line_of_long_numbers_fails_at_once(tmp_path):
    from workbench.io.greta import _FDP_LINE

    line = "1" * 3000 + " " * 50 + "2" * 3000 + " , " + "3" * 3000 + " # x"
    assert _FDP_LINE.fullmatch(line) is None


def _tokens_examined(line: str) -> int:
    """Work of the tokenising check the readers now do, counted: characters looked at by a
    split plus one full match per token (each token matches NUMBER in one way only)."""
    work = 0
    for tok in line.split():
        work += len(tok) + 1
        FLOAT.fullmatch(tok)
    return work


@pytest.mark.timeout(20)
def test_line_check_work_is_linear_in_the_line():
    """Both matchers on a line 10x and 100x longer: the token count grows 10x/100x, and the
    whole-line regex (NUMBER repeated) finishes the 100x line, which the old pattern could
    not finish for 14 tokens."""
    line_re = re.compile(rf"{NUMBER}(?:\s+{NUMBER})*", re.ASCII)
    works = []
    for n in (100, 1000, 10000):
        line = " ".join(["1234"] * n) + " 12x"
        assert line_re.fullmatch(line) is None
        works.append(_tokens_examined(line))
    assert works[1] / works[0] == pytest.approx(10, rel=0.01)
    assert works[2] / works[0] == pytest.approx(100, rel=0.01)


def test_number_pattern_matches_what_float_reads():
    """The unambiguous NUMBER accepts exactly the old pattern's texts (an independent oracle:
    the old ``\\d+\\.?\\d*`` form, on short strings where it is fast)."""
    old = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
    rng = np.random.default_rng(13)
    alphabet = list("0123456789.eE+-x ")
    for _ in range(3000):
        s = "".join(rng.choice(alphabet, size=rng.integers(1, 9)))
        assert (FLOAT.fullmatch(s) is None) == (old.fullmatch(s) is None), s


# -- 2. the timeline --------------------------------------------------------------------------


def test_fap_info_and_animate_share_one_timeline(tmp_path):
    p = _put(tmp_path, "sparse.fap",
             f"2.1 sparse 10 3\n{_mask(3)}\n0 10\n{_mask(3)}\n5 20\n{_mask(3)}\n10 30\n")
    info = fap_info(p)
    with open_fap(p) as reader:
        played = sum(1 for _ in iter_timed(iter_held(reader)))  # what animate renders
    assert played == info["played_frames"] == 11
    assert info["duration_s"] == pytest.approx(played / 10) == pytest.approx(1.1)
    assert Timeline(0, 10, 10.0).duration_s == pytest.approx(1.1)
    assert Timeline(None, None, 10.0).n_frames == 0 and Timeline(0, 4, None).duration_s is None


def test_a_gap_longer_than_an_hour_is_an_error_naming_the_line(tmp_path):
    limit = int(MAX_GAP_S * 25)
    ok = _put(tmp_path, "hour.fap", f"2.1 h 25 2\n{_mask(3)}\n0 1\n{_mask(3)}\n{limit} 2\n")
    assert fap_info(ok)["played_frames"] == limit + 1
    bad = _put(tmp_path, "more.fap", f"2.1 h 25 2\n{_mask(3)}\n0 1\n{_mask(3)}\n{limit + 1} 2\n")
    with pytest.raises(ParseError, match=rf"more\.fap:5: expected a frame number at most "
                                         rf"{limit} after 0"):
        fap_info(bad)


# -- 3. rates and values ----------------------------------------------------------------------


@pytest.mark.parametrize("fps", ["1e300", "1e-300", "0.01", "1001"])
def test_header_fps_out_of_range_is_refused(tmp_path, fps):
    p = _put(tmp_path, "rate.fap", f"2.1 r {fps} 1\n{_mask(3)}\n0 1\n")
    with pytest.raises(ParseError, match=r"rate\.fap:1: expected a positive frame rate"):
        fap_info(p)


def test_fap_values_warn_beyond_the_range_and_are_refused_far_beyond(tmp_path):
    lo, hi = standard_ranges()
    assert (lo[3], hi[3]) == (0, 1080 * 4)  # open_jaw: I-frame range x quantisation step
    extent = standard_extent()[3]
    warned = _put(tmp_path, "warn.fap", f"2.1 w 25 1\n{_mask(3)}\n0 {extent * 2:g}\n")
    with pytest.warns(FapFormatWarning, match=r"warn\.fap:3: a value outside the standard's "
                                              r"range: 8640 for FAP 3 \(open_jaw\)"):
        read_fap(warned)
    quiet = _put(tmp_path, "quiet.fap", f"2.1 q 25 1\n{_mask(3)}\n0 -4\n")  # Xface's open_jaw
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_fap(quiet)
    refused = _put(tmp_path, "huge.fap", f"2.1 h 25 1\n{_mask(3)}\n0 {extent * 100 + 1:g}\n")
    with pytest.raises(ParseError, match=r"huge\.fap:3: expected a value for FAP 3 within 100x"):
        read_fap(refused)


def test_write_fap_refuses_what_the_reader_would(tmp_path):
    from workbench.animation.fap import FapStream, FapValueError, frame_from_values
    from workbench.animation.fapfile import write_fap

    with pytest.raises(FapValueError, match=r"FAP 3 value 1e\+308"):
        write_fap(tmp_path / "a.fap", FapStream("2.1", "a", 25.0, 1),
                  [frame_from_values({"open_jaw": 1e308})])
    with pytest.raises(FapValueError, match=r"fps 1e\+300"):
        write_fap(tmp_path / "b.fap", FapStream("2.1", "b", 1e300, 0), [])
    assert list(tmp_path.iterdir()) == []


def _binary_stl(path: Path, scale: float) -> Path:
    tris = [((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 0, 0), (scale, 0, 0), (0, 0, 1))]
    data = b"\0" * 80 + struct.pack("<I", len(tris))
    for t in tris:
        data += struct.pack("<3f", 0, 0, 1) + b"".join(struct.pack("<3f", *v) for v in t)
        data += b"\0\0"
    path.write_bytes(data)
    return path


def test_absurd_model_extent_is_refused(tmp_path):
    with pytest.raises(ModelError, match=r"huge\.stl: part 'mesh' has coordinates up to 3e\+38"):
        load_model(_binary_stl(tmp_path / "huge.stl", 3e38))
    assert load_model(_binary_stl(tmp_path / "micron.stl", 2e5)).skin.n_faces == 2


# -- 4. resources -----------------------------------------------------------------------------


@pytest.mark.timeout(20)
@pytest.mark.parametrize("reader", ["fap", "mesh"])
def test_devices_and_pipes_are_refused(tmp_path, reader):
    import os

    fifo = tmp_path / ("pipe.fap" if reader == "fap" else "pipe.obj")
    os.mkfifo(fifo)  # opening it for reading would block for ever
    with pytest.raises(WorkbenchError, match=r"pipe\.(fap|obj): .*(regular|device)"):
        if reader == "fap":
            fap_info(fifo)
        else:
            load_model(fifo)
    with pytest.raises(WorkbenchError, match=r"/dev/zero: .*regular"):
        fap_info("/dev/zero")


@pytest.mark.timeout(20)
def test_photo_points_and_fba_streams_refuse_devices():
    from workbench.coding.decode import decode_file
    from workbench.coding.report import fba_info
    from workbench.prepare.photos import read_photo_points

    for read in (read_photo_points, decode_file, fba_info):
        with pytest.raises(WorkbenchError, match=r"/dev/zero: .*regular"):
            read("/dev/zero")


def test_echoed_input_is_shortened_in_notes(tmp_path):
    p = tmp_path / "long.obj"
    unknown = "".join(f"kind{i} 1\n" for i in range(30))
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" + "a" * 2_000_000 + "\n" + unknown)
    notes = load_model(p).provenance.notes
    assert max(map(len, notes)) < 200
    ignored = [n for n in notes if "ignored" in n]
    assert len(ignored) == 11  # 10 kinds named, the other 21 counted
    assert ignored[0] == "1 '" + "a" * 37 + "...' statement(s) ignored"
    assert ignored[-1] == "21 statement(s) of 21 other unknown kinds ignored"


# -- 5. messages name their input -------------------------------------------------------------


def test_no_feature_points_error_names_the_file(tmp_path):
    from workbench.animation.rig import build_rig

    p = _put(tmp_path, "bare.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(WorkbenchError, match=rf"^{re.escape(str(p))}: model 'bare' has no "
                                             "feature points"):
        build_rig(load_model(p))


def test_clean_up_error_names_the_file(tmp_path):
    from workbench.prepare.cleanup import clean

    # every triangle has zero area: the null-face step leaves nothing
    p = _put(tmp_path, "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n")
    with pytest.raises(ModelError, match=rf"^{re.escape(str(p))}: part 'mesh': clean-up step "
                                         r"\w+ left no mesh"):
        clean(load_model(p))


def test_iter_timed_bounds_gaps_when_asked():
    from workbench.animation.fap import FapValueError, frame_from_values

    frames = [frame_from_values({"open_jaw": 1}, number=0),
              frame_from_values({"open_jaw": 2}, number=10**14)]
    with pytest.raises(FapValueError, match=r"frame 100000000000000 follows frame 0"):
        next(x for x in iter_timed(frames, max_gap=100) if x.number > 0)
    assert [f.number for f in iter_timed(frames[:1] + [
        frame_from_values({}, number=3)], max_gap=3)] == [0, 1, 2, 3]


def test_a_value_to_refuse_after_one_warned_about_is_still_refused(tmp_path):
    p = _put(tmp_path, "both.fap",
             f"2.1 b 25 2\n{_mask(3)}\n0 5000\n{_mask(3)}\n1 1e9\n")
    with pytest.warns(FapFormatWarning, match=r"both\.fap:3: a value outside"), \
            pytest.raises(ParseError, match=r"both\.fap:5: expected a value for FAP 3 within"):
        read_fap(p)
