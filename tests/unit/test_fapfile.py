"""The ``.fap`` reader and writer on small inline files, one format feature each."""

from __future__ import annotations

import json
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from workbench.animation.fap import (
    FAP_SLOTS,
    ExpressionParam,
    FapFrame,
    FapStream,
    FapValueError,
    VisemeParam,
    hold_values,
    iter_held,
)
from workbench.animation.fapfile import (
    FapFormatWarning,
    fap_info,
    iter_fap,
    open_fap,
    read_fap,
    write_fap,
)
from workbench.errors import WorkbenchError


def mask(*faps: int, n: int = 68, sep: str = " ") -> str:
    m = ["0"] * n
    for k in faps:
        m[k - 1] = "1"
    return sep.join(m)


def put(tmp_path: Path, text: str, name: str = "t.fap", newline: str = "\n") -> Path:
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode("utf-8"))
    return p


def read_quietly(path: Path):
    """read_fap, returning the FapFormatWarnings it raised."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seq = read_fap(path)
    return seq, [w.message for w in caught if issubclass(w.category, FapFormatWarning)]


def held_row(frame: FapFrame) -> dict[int, float]:
    return {int(k): float(frame.values[k]) for k in frame.masked if k >= 3}


# -- the standard layout ---------------------------------------------------------------


def test_reference_example(tmp_path):
    # The example of reference/mpeg4/fap_file_format.md section 1.
    text = (
        "# workbench example\n2.1 demo 25 2\n"
        f"{mask(1, 3)}\n0 1 10 63 0 200\n"
        f"{mask(3, 19, 20)}\n1 150 300 300\n"
    )
    seq, warned = read_quietly(put(tmp_path, text))
    assert warned == []
    h = seq.header
    assert (h.version, h.name, h.fps, h.n_frames, h.first_frame) == ("2.1", "demo", 25.0, 2, 0)
    f0, f1 = seq.frames
    assert f0.viseme == VisemeParam(1, 10, 63, 0) and f0.expression is None
    assert held_row(f0) == {3: 200}
    assert f1.viseme is None and held_row(f1) == {3: 150, 19: 300, 20: 300}
    # Hold: frame 1 keeps the viseme of frame 0.
    assert [f.viseme for f in iter_held(seq)] == [VisemeParam(1, 10, 63, 0)] * 2
    np.testing.assert_array_equal(seq.values_held()[:, 3], [200, 150])


def test_fap1_and_fap2_as_4_and_6_fields(tmp_path):
    text = f"2.1 hl 25 1\n{mask(1, 2, 3, 68)}\n0 3 7 40 1 5 50 6 13 1 0 -12 34\n"
    seq, warned = read_quietly(put(tmp_path, text))
    assert warned == []
    f = seq.frames[0]
    assert f.viseme == VisemeParam(3, 7, 40, 1)
    # D18 order: select1, intensity1, select2, intensity2, init_face, def.
    assert f.expression == ExpressionParam(5, 50, 6, 13, 1, 0)
    assert held_row(f) == {3: -12, 68: 34}


def test_crlf_tabs_and_float_values(tmp_path):
    text = f"2.1 win 29.97 1\n{mask(3, 4, 48, sep=chr(9))}\n0\t-154.8\t.5\t-7716\n"
    p = put(tmp_path, text, newline="\r\n")
    seq, warned = read_quietly(p)
    assert warned == []
    assert seq.header.fps == 29.97
    assert held_row(seq.frames[0]) == {3: -154.8, 4: 0.5, 48: -7716}


def test_cr_only_line_ends_and_bom(tmp_path):
    p = tmp_path / "mac.fap"
    p.write_bytes(b"\xef\xbb\xbf2.1 mac 25 1\r" + mask(5).encode() + b"\r0 9\r")
    seq, _ = read_quietly(p)
    assert seq.header.version == "2.1" and held_row(seq.frames[0]) == {5: 9}


def test_comments_anywhere(tmp_path):
    text = (
        "#Fitxer de FAPs\n\n   # indented comment\n2.1 c 10 2\n#\n"
        f"{mask(31)}\n# between mask and values\n0 12\n"
        f"# surprise\n\n{mask(31)}\n1 13\n#\n"
    )
    seq, warned = read_quietly(put(tmp_path, text))
    assert warned == []
    assert [held_row(f) for f in seq] == [{31: 12}, {31: 13}]


def test_windows_path_as_name(tmp_path):
    name = r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile"
    seq, warned = read_quietly(put(tmp_path, f"2.1 {name} 25 1\n{mask(3)}\n0 1\n"))
    assert seq.header.name == name and warned == []


def test_empty_mask_frame(tmp_path):
    # greta_cpp/empty.fap: all-zero mask, value line is just the frame number.
    text = f"# Empty FAP\n2.1 empty 25 1\n#\n{mask()}\n0 \n"
    seq, warned = read_quietly(put(tmp_path, text, newline="\r\n"))
    assert warned == [] and len(seq) == 1
    f = seq.frames[0]
    assert not f.mask.any() and not f.values.any() and f.number == 0


def test_frames_may_start_at_1_and_skip_numbers(tmp_path):
    text = f"2.1 s 25 3\n{mask(3)}\n1 10\n{mask(3)}\n2 20\n{mask(3)}\n7 30\n"
    seq, warned = read_quietly(put(tmp_path, text))
    assert warned == []
    assert seq.header.first_frame == 1 and [f.number for f in seq] == [1, 2, 7]


def test_mask_changes_per_frame_and_hold(tmp_path):
    text = f"2.1 m 25 3\n{mask(3, 4)}\n0 10 20\n{mask(4)}\n1 25\n{mask()}\n2\n"
    seq, _ = read_quietly(put(tmp_path, text))
    held = seq.values_held()
    assert held[:, 3].tolist() == [10, 10, 10] and held[:, 4].tolist() == [20, 25, 25]
    assert held.shape == (3, 69)


# -- versions ---------------------------------------------------------------------------


def test_version_2_0_warns_and_does_not_rescale(tmp_path):
    p = put(tmp_path, f"2.0 jag 5 1\n{mask(3)}\n0 40\n")
    seq, warned = read_quietly(p)
    assert seq.frames[0].values[3] == 40  # VREng would make this 2
    assert len(warned) == 1
    w = warned[0]
    assert w.file == str(p) and w.line == 1
    assert str(p) in str(w) and "divided by 20" in str(w)
    assert seq.header.version == "2.0"


def test_version_2_2_is_silent_and_others_warn(tmp_path):
    _, warned = read_quietly(put(tmp_path, f"2.2 v 25 1\n{mask(3)}\n0 1\n"))
    assert warned == []
    seq, warned = read_quietly(put(tmp_path, f"3.0 v 25 1\n{mask(3)}\n0 1\n", "v3.fap"))
    assert len(warned) == 1 and "outside 2.0-2.2" in str(warned[0])
    assert seq.frames[0].values[3] == 1


# -- non-conforming writers -------------------------------------------------------------


def test_headerless_file(tmp_path):
    # SEMAINE example2.fap: mask/value pairs without a header line.
    text = f"{mask(*range(3, 69))}\n0 {' '.join(['5'] * 66)}\n{mask(3)}\n1 7\n"
    p = put(tmp_path, text, name="example2.fap")
    seq, warned = read_quietly(p)
    assert len(warned) == 1 and "no header" in str(warned[0]) and warned[0].line == 1
    h = seq.header
    assert (h.version, h.name, h.fps, h.n_frames, h.first_frame) == (
        None, "example2", None, 2, 0)
    assert seq.frames[1].values[3] == 7 and seq.frames[0].values[68] == 5
    with pytest.warns(FapFormatWarning, match="no header"), open_fap(p) as reader:
        assert reader.header.n_frames is None  # nothing announced


def test_greta_69_token_mask(tmp_path):
    # greta/AU Interpolation_1184.fap: 69 mask tokens, name with a space.
    text = f"2.1 AU Interpolation_1184.fap 25 1\n{mask(19, 20, 21, 22, n=69)} \n0 313 313 66 66 \n"
    seq, warned = read_quietly(put(tmp_path, text))
    assert seq.header.name == "AU Interpolation_1184.fap"
    assert held_row(seq.frames[0]) == {19: 313, 20: 313, 21: 66, 22: 66}
    texts = [str(w) for w in warned]
    assert len(texts) == 2
    assert any("5 fields" in t and "as the name" in t for t in texts)
    assert any("69 tokens" in t and "ignored token 69" in t for t in texts)


def test_greta_69th_token_set_drops_the_last_value(tmp_path):
    text = f"2.1 g 25 1\n{mask(3, 69, n=69)}\n0 11 999\n"
    seq, warned = read_quietly(put(tmp_path, text))
    assert held_row(seq.frames[0]) == {3: 11}
    assert any("last value of the value line" in str(w) for w in warned)


@pytest.mark.parametrize(
    "high, expect_vis, expect_exp, n_warn",
    [
        ("4 5", VisemeParam(4), ExpressionParam(5), 2),  # both as one token
        ("1 2 63 1 5", VisemeParam(1, 2, 63, 1), ExpressionParam(5), 1),  # 4 + 1
        ("4 5 60 1 0 0 1", VisemeParam(4), ExpressionParam(5, 60, 1, 0, 0, 1), 1),  # 1 + 6
        ("1 2 63 1 5 60 1 0 0 1", VisemeParam(1, 2, 63, 1), ExpressionParam(5, 60, 1, 0, 0, 1),
         0),  # standard
    ],
)
def test_one_token_fap1_fap2_detected_by_count(tmp_path, high, expect_vis, expect_exp, n_warn):
    text = f"2.1 v 25 1\n{mask(1, 2, 3, 4)}\n0 {high} -5 6\n"
    seq, warned = read_quietly(put(tmp_path, text))
    f = seq.frames[0]
    assert f.viseme == expect_vis and f.expression == expect_exp
    assert held_row(f) == {3: -5, 4: 6}
    assert len(warned) == n_warn
    for w in warned:
        assert "one token" in str(w) and "assumed" in str(w)


def test_greta_one_token_fap1_with_69_tokens(tmp_path):
    text = f"2.1 g 25 2\n{mask(1, 3, n=69)}\n0 0 12\n{mask(1, 3, n=69)}\n1 7 13\n"
    seq, warned = read_quietly(put(tmp_path, text))
    assert [f.viseme for f in seq] == [VisemeParam(0), VisemeParam(7)]
    assert [f.values[3] for f in seq] == [12, 13]
    # One warning per kind and file, not one per frame.
    assert len(warned) == 2


def test_more_frames_than_announced_warns_and_reads_all(tmp_path):
    p = put(tmp_path, f"2.1 m 25 1\n{mask(3)}\n0 1\n{mask(3)}\n1 2\n")
    seq, warned = read_quietly(p)
    assert len(seq) == 2 and seq.header.n_frames == 2
    assert len(warned) == 1 and "announces 1 frames but the file has 2" in str(warned[0])
    assert warned[0].line == 1


# -- streaming API --------------------------------------------------------------------


def test_open_fap_gives_header_before_frames_and_iterates_once(tmp_path):
    p = put(tmp_path, f"2.1 o 12.5 2\n{mask(3)}\n4 1\n{mask(3)}\n5 2\n")
    with open_fap(p) as reader:
        h = reader.header
        assert (h.fps, h.n_frames, h.first_frame) == (12.5, 2, 4)
        assert [f.number for f in reader] == [4, 5]
        with pytest.raises(WorkbenchError, match="only once"):
            iter(reader)
    assert [f.values[3] for f in iter_fap(p)] == [1, 2]


def test_fap_info(tmp_path):
    text = (
        f"2.0 info 25 3\n{mask(1, 3, 48)}\n0 1 0 63 0 -10 100\n"
        f"{mask(3)}\n1 30\n{mask(3, 5)}\n2 -40.5 2\n"
    )
    p = put(tmp_path, text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # fap_info returns warnings, never emits them
        info = fap_info(p)
    assert info["version"] == "2.0" and info["name"] == "info" and info["fps"] == 25.0
    assert info["n_frames"] == 3 and info["header_n_frames"] == 3
    assert (info["first_frame"], info["last_frame"]) == (0, 2)
    assert info["duration_s"] == pytest.approx(3 / 25)
    assert info["masked"] == [1, 3, 5, 48]
    assert info["ranges"] == {3: [-40.5, 30.0], 5: [2.0, 2.0], 48: [100.0, 100.0]}
    assert info["viseme_frames"] == 1 and info["expression_frames"] == 0
    assert len(info["warnings"]) == 1 and "2.0" in info["warnings"][0]
    json.dumps(info)  # what `facewb fap-info --json` prints


# -- writer ------------------------------------------------------------------------------


def _mk(number, values=None, viseme=None, expression=None) -> FapFrame:
    vals = np.zeros(FAP_SLOTS)
    m = np.zeros(FAP_SLOTS, dtype=bool)
    for k, v in (values or {}).items():
        vals[k], m[k] = v, True
    m[1], m[2] = viseme is not None, expression is not None
    return FapFrame(number, vals, m, viseme, expression)


def test_writer_text(tmp_path):
    frames = [
        _mk(0, {3: 512.0, 4: -0.0, 19: 0.1}, VisemeParam(1, 2, 30, 1),
            ExpressionParam(3, 40, 6, 20, 1, 0)),
        _mk(1),
    ]
    header = FapStream("2.0", "demo", 25.0, 99, 7)  # version/count/first are not written
    p = write_fap(tmp_path / "w.fap", header, frames)
    lines = p.read_text().split("\n")
    assert lines[0] == "2.1 demo 25 2"
    assert lines[1] == mask(1, 2, 3, 4, 19)
    assert lines[2] == "0 1 2 30 1 3 40 6 20 1 0 512 -0 0.1"
    assert lines[3] == mask()
    assert lines[4] == "1"
    assert lines[5:] == [""]
    back = read_fap(p)
    assert back.frames[0] == frames[0] and np.signbit(back.frames[0].values[4])


def test_writer_fractional_fps_and_name_with_spaces(tmp_path):
    p = tmp_path / "n.fap"
    with pytest.warns(FapFormatWarning, match="one token"):
        write_fap(p, FapStream(None, "AU Interpolation 1", 29.97, None), [_mk(0, {3: 1})])
    assert p.read_text().split("\n")[0] == "2.1 AU_Interpolation_1 29.97 1"


def test_writer_refuses_what_it_cannot_write(tmp_path):
    p = tmp_path / "r.fap"
    with pytest.raises(FapValueError, match="frame rate"):
        write_fap(p, FapStream(None, "x", None, None), [_mk(0)])
    with pytest.raises(FapValueError, match="increase"):
        write_fap(p, FapStream("2.1", "x", 25.0, 2), [_mk(1), _mk(1)])
    assert not p.exists()


def test_writer_is_atomic(tmp_path):
    p = tmp_path / "a.fap"
    write_fap(p, FapStream("2.1", "old", 25.0, 1), [_mk(0, {3: 1})])
    before = p.read_bytes()

    def frames():
        yield _mk(0, {3: 2})
        raise RuntimeError("generator failed half way")

    with pytest.raises(RuntimeError):
        write_fap(p, FapStream("2.1", "new", 25.0, 1), frames())
    assert p.read_bytes() == before
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.fap"]


def test_held_frames_animate_identically(tmp_path):
    frames = [_mk(0, {3: 5, 10: 2}, VisemeParam(3)), _mk(1, {3: 6}), _mk(2, {10: -1})]
    p = write_fap(tmp_path / "h.fap", FapStream("2.1", "h", 25.0, 3), list(iter_held(frames)))
    back = read_fap(p)
    np.testing.assert_array_equal(back.values_held(), hold_values(frames))
    assert all(f.mask[3:].all() for f in back)


# -- round trip (hypothesis) --------------------------------------------------------------

# within 100x the smallest FAP range (depress_chin, 420 FAPU): what the reader accepts
_LIMIT = 42000
_values = st.one_of(
    st.integers(-_LIMIT, _LIMIT).map(float),
    st.floats(-_LIMIT, _LIMIT, allow_nan=False, allow_infinity=False),
    st.sampled_from([0.1, -0.0, 5e-324, 1e-300, 4095.999999999999, -float(_LIMIT)]),
)
_visemes = st.builds(VisemeParam, st.integers(0, 14), st.integers(0, 14), st.integers(0, 63),
                     st.integers(0, 1))
_expressions = st.builds(ExpressionParam, st.integers(0, 6), st.integers(0, 63),
                         st.integers(0, 6), st.integers(0, 63), st.integers(0, 1),
                         st.integers(0, 1))


@st.composite
def _frames(draw):
    n = draw(st.integers(0, 5))
    number = draw(st.integers(0, 2))
    out = []
    for _ in range(n):
        faps = draw(st.lists(st.integers(3, 68), max_size=12, unique=True))
        vals = {k: draw(_values) for k in faps}
        out.append(_mk(number, vals, draw(st.none() | _visemes), draw(st.none() | _expressions)))
        number += draw(st.integers(1, 3))
    return out


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    frames=_frames(),
    fps=st.floats(min_value=0.1, max_value=1000) | st.integers(1, 120).map(float),
    name=st.text("abcXYZ019_.:\\-", min_size=1, max_size=20),
)
def test_write_read_round_trip(tmp_path, frames, fps, name):
    p = write_fap(tmp_path / "rt.fap", FapStream("2.1", name, fps, None), frames)
    back = read_fap(p)
    assert back.header.name == name and back.header.version == "2.1"
    assert back.header.fps == fps and back.header.n_frames == len(frames)
    assert back.header.first_frame == (frames[0].number if frames else None)
    assert len(back) == len(frames)
    for a, b in zip(frames, back, strict=True):
        assert a == b
        assert a.values.tobytes() == b.values.tobytes()  # bit-identical, -0.0 included


# -- streaming memory ------------------------------------------------------------------


def test_streaming_memory_does_not_grow_with_the_file(tmp_path):
    n = 50_000
    p = tmp_path / "big.fap"
    m = mask(3, 19, 48)
    with open(p, "w") as fh:
        fh.write(f"2.1 big 25 {n}\n")
        for i in range(n):
            fh.write(f"{m}\n{i} {i % 500} -{i % 300} {i * 7}\n")
    size = p.stat().st_size
    tracemalloc.start()
    try:
        count = 0
        last = None
        for frame in iter_fap(p):
            count += 1
            last = frame
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert count == n and last.number == n - 1 and last.values[48] == (n - 1) * 7
    # A reader that kept the lines or the frames would need several times the
    # file size; a streaming one needs a few frames' worth.
    assert size > 7_000_000
    assert peak < size / 50, (peak, size)
