"""Every real ``.fap`` file in ../shared/data/third_party reads, right.

Facts per file (version, fps, frame count, header name, FAPs masked in any
frame) are copied from ``third_party/PROVENANCE.md`` into the table below;
the values of every frame are checked against a deliberately naive parse
(split lines, drop ``#`` lines, pair mask and value lines) that shares no
code with the reader.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from workbench.animation.fapfile import FapFormatWarning, fap_info, read_fap, write_fap

pytestmark = pytest.mark.shared

XFACE_NAME = r"C:\Users\balci\Work\FACE\exml2fap\files\TempFile"
VRENG_EMO = "31-38,51-60"

# path under third_party -> (version, fps, n_frames, name, masked FAPs, warnings expected)
FACTS: dict[str, tuple[str | None, float | None, int, str, str, tuple[str, ...]]] = {
    "vreng/anger.fap": ("2.1", 10, 23, "anger.fap", VRENG_EMO, ()),
    "vreng/fear.fap": ("2.1", 10, 14, "fear.fap", VRENG_EMO, ()),
    "vreng/jag.fap": ("2.0", 5, 169, "jag", "3-68",
                      ("divided by 20", "outside the standard's range: -435 for FAP 18")),
    "vreng/joy.fap": ("2.1", 10, 20, "joy.fap", VRENG_EMO, ()),
    "vreng/surp.fap": ("2.1", 10, 15, "surprise.fap", VRENG_EMO, ()),
    "vreng/S100_fear.fap": ("2.1", 10, 14, "S100_fearFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S100_joy.fap": ("2.1", 10, 16, "S100_joyFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S100_surp.fap": ("2.1", 10, 15, "S100_surpFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S102_dis.fap": ("2.1", 10, 15, "S102_disFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S102_sad.fap": ("2.1", 10, 15, "S102_sadFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S136_anger.fap": ("2.1", 10, 10, "S136_angerFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S136_sad.fap": ("2.1", 10, 14, "S136_sadFAPs.txt.fap", VRENG_EMO, ()),
    "vreng/S136_surp.fap": ("2.1", 10, 19, "S136_surpFAPs.txt.fap", VRENG_EMO, ()),
    "xface/anger.fap": ("2.1", 25, 108, XFACE_NAME, "3-20,23-26,31-42,48-60,63", ()),
    "xface/beg.fap": ("2.1", 25, 107, XFACE_NAME, "3-20,23-26,31-42,48-60,63", ()),
    "xface/disgust.fap": ("2.1", 25, 107, XFACE_NAME, "3-20,23-26,31-42,48-63", ()),
    "xface/happy-for.fap": ("2.1", 25, 107, XFACE_NAME, "3-20,23-26,39-42,48-60,63", ()),
    "xface/hate.fap": ("2.1", 25, 107, XFACE_NAME, "3-20,23-26,31-42,48-63", ()),
    "xface/joy.fap": ("2.1", 25, 108, XFACE_NAME, "3-26,39-42,48-60,63", ()),
    "greta/AU Interpolation_1184.fap": (
        "2.1", 25, 1, "AU Interpolation_1184.fap", "19-22", ("as the name", "69 tokens")),
    "greta_cpp/bari21_1.fap": (
        "2.1", 25, 408, r"C:\code\OOGreta\Debug\input\bari21_1",
        "3-13,16-17,19-26,31-38,41-63", ()),
    "greta_cpp/empty.fap": ("2.1", 25, 1, "empty", "", ()),
    "semaine/example2.fap": (None, None, 50, "example2", "3-68", ("no header",)),
    "crystal_ttvs/7_basic_emotion.fap": (
        "2.1", 25, 7, "Xface::FapFile", "3-13,19-22,31-39,41-42,51-60", ()),
    "crystal_ttvs/interpolation_emot.fap": (
        "2.1", 25, 224, "Xface::FapFile", "4-5,7-13,18-29,31-39,41-42,51-52,54-60",
        ("outside the standard's range: 420.37 for FAP 18",)),
}


def _ranges(text: str) -> list[int]:
    out: list[int] = []
    for part in filter(None, text.split(",")):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def _naive_frames(path: Path) -> list[tuple[int, dict[int, float]]]:
    """Independent oracle: (frame number, {FAP: value}) per frame.

    Enough for the stored files, which (PROVENANCE.md) never mask FAP 1/2.
    """
    rows = [line.split() for line in path.read_bytes().decode("latin-1").splitlines()]
    rows = [r for r in rows if r and not r[0].startswith("#")]
    if not set(rows[0]) <= {"0", "1"}:
        rows = rows[1:]  # the header
    assert len(rows) % 2 == 0
    frames = []
    for mask, vals in zip(rows[0::2], rows[1::2], strict=True):
        faps = [i + 1 for i, t in enumerate(mask[:68]) if t == "1"]
        assert 1 not in faps and 2 not in faps
        assert len(vals) == 1 + len(faps)
        frames.append((int(vals[0]), {k: float(v) for k, v in zip(faps, vals[1:], strict=True)}))
    return frames


def test_every_stored_fap_file_is_in_the_table(third_party):
    root = third_party()
    found = {p.relative_to(root).as_posix() for p in root.rglob("*.fap")}
    assert found == set(FACTS), "update FACTS from PROVENANCE.md"


def _read(path: Path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        seq = read_fap(path)
    return seq, [str(w.message) for w in caught if issubclass(w.category, FapFormatWarning)]


@pytest.mark.parametrize("rel", sorted(FACTS))
def test_real_file_matches_provenance_and_naive_parse(third_party, rel):
    path = third_party(*rel.split("/"))
    version, fps, n_frames, name, masked_text, warn_fragments = FACTS[rel]
    seq, warned = _read(path)
    h = seq.header
    assert (h.version, h.fps, h.n_frames, h.name, h.first_frame) == (
        version, fps, n_frames, name, 0)
    assert len(seq) == n_frames
    assert [f.number for f in seq] == list(range(n_frames))
    union = sorted({int(k) for f in seq for k in f.masked})
    assert union == _ranges(masked_text)
    # Warnings: exactly the deviations PROVENANCE.md describes, each naming the file.
    assert len(warned) == len(warn_fragments)
    for fragment in warn_fragments:
        assert any(fragment in w and str(path) in w for w in warned), (fragment, warned)

    oracle = _naive_frames(path)
    assert len(oracle) == n_frames
    for frame, (number, values) in zip(seq, oracle, strict=True):
        assert frame.number == number
        assert frame.viseme is None and frame.expression is None
        assert [int(k) for k in frame.masked] == sorted(values)
        for k, v in values.items():
            assert frame.values[k] == v, (frame.number, k)
    # The first and last frames are covered by the loop above; the hold rule
    # on real data: the last held row has, per FAP, the last value written.
    last_seen: dict[int, float] = {}
    for _, values in oracle:
        last_seen.update(values)
    held = seq.values_held()
    assert held.shape == (n_frames, 69)
    expected_last = np.zeros(69)
    for k, v in last_seen.items():
        expected_last[k] = v
    np.testing.assert_array_equal(held[-1], expected_last)


@pytest.mark.parametrize("rel", sorted(FACTS))
def test_real_file_round_trips_bit_identically(third_party, rel, tmp_path):
    seq, _ = _read(third_party(*rel.split("/")))
    header = seq.header if seq.header.fps is not None else replace(seq.header, fps=25.0)
    out = tmp_path / "copy.fap"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FapFormatWarning)  # Greta's name has a space
        write_fap(out, header, seq.frames)
    back, warned = _read(out)
    # what we write is standard: the only warning left is about values the source wrote
    assert [w for w in warned if "outside the standard's range" not in w] == []
    assert back.header.version == "2.1" and back.header.fps == header.fps
    assert len(back) == len(seq)
    for a, b in zip(seq, back, strict=True):
        assert a == b
        assert a.values.tobytes() == b.values.tobytes() and a.mask.tobytes() == b.mask.tobytes()


@pytest.mark.parametrize("rel", sorted(FACTS))
def test_fap_info_on_real_file(third_party, rel):
    path = third_party(*rel.split("/"))
    version, fps, n_frames, name, masked_text, warn_fragments = FACTS[rel]
    info = fap_info(path)
    assert (info["version"], info["fps"], info["n_frames"], info["name"]) == (
        version, fps, n_frames, name)
    assert info["masked"] == _ranges(masked_text)
    assert (info["first_frame"], info["last_frame"]) == (0, n_frames - 1)
    assert len(info["warnings"]) == len(warn_fragments)
    oracle = _naive_frames(path)
    for k in info["masked"]:
        seen = [vals[k] for _, vals in oracle if k in vals]
        assert info["ranges"][k] == [min(seen), max(seen)]
