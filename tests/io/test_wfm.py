"""CANDIDE-3 .wfm: the real file against an independent section split, and the unit record."""

from __future__ import annotations

import re

import numpy as np
import pytest

from workbench.errors import ParseError, WorkbenchError
from workbench.io.wfm import read_wfm, read_wfm_units


@pytest.fixture
def wfm(third_party):
    return third_party("candide3", "candide3.wfm")


def _section(text: str, title: str) -> list[str]:
    """Data lines between '# TITLE' and the next section marker, split with a regex."""
    body = re.split(rf"^# {re.escape(title)}\s*$", text, flags=re.M)[1]
    body = re.split(r"^# [A-Z][A-Z ]+:?\s*$", body, flags=re.M)[0]
    return [ln.strip() for ln in body.splitlines() if ln.strip()]


def test_real_mesh(wfm):
    text = wfm.read_text(encoding="utf-8", errors="replace")
    vlines = _section(text, "VERTEX LIST:")
    flines = _section(text, "FACE LIST:")
    assert int(vlines[0]) == len(vlines) - 1 == 113
    assert int(flines[0]) == len(flines) - 1 == 184
    m = read_wfm(wfm)
    assert m.skin.name == "candide" and m.skin.role == "skin" and m.units == "unknown"
    assert np.array_equal(m.skin.vertices, np.loadtxt(vlines[1:]))
    assert np.array_equal(m.skin.faces, np.loadtxt(flines[1:], dtype=int))
    assert not m.feature_points
    assert "CANDIDE header: Candide-3.1.6" in m.provenance.notes
    assert any("4, 35, 36, 37, 38, 39, 41, 42, 43" in n for n in m.provenance.notes)


def test_real_units(wfm):
    text = wfm.read_text(encoding="utf-8", errors="replace")
    u = read_wfm_units(wfm)
    au_text = _section(text, "ANIMATION UNITS LIST:")
    assert len(u.animation_units) == int(au_text[0]) == 65
    assert len(u.shape_units) == int(_section(text, "SHAPE UNITS LIST:")[0]) == 14
    auv = [x for x in u.animation_units if x.name.startswith("AUV")]
    faps = sorted(x.fap for x in u.animation_units if x.fap is not None)
    assert len(auv) == 11 and all(x.fap is None for x in auv)
    assert faps == list(range(3, 43)) + list(range(51, 65))
    # every '# FAP n' heading followed by a count (not the "not implemented" list), with its
    # FAPU line when it has one
    heads = re.findall(r"^# FAP\s*(\d+) (\S+)\n(?:# (\w+)\n)?(\d+)\n", text, re.M)
    assert len(heads) == 54
    for num, name, fapu, count in heads:
        unit = u.fap_unit(int(num))
        assert unit.name.split()[-1] == name and unit.fapu == (fapu or None)
        assert len(unit.vertices) == int(count)
    jaw = u.unit("AUV11")
    assert jaw.vertices.tolist()[:3] == [40, 8, 9]
    assert np.array_equal(jaw.displacements[2], [0.0, -0.26, -0.1])
    assert u.shape_unit_names[0] == "Head height" and u.shape_unit_names[-1] == "Chin width"
    assert np.array_equal(u.global_motion, [[0, 0, 0], [1, 1, 1], [0, 0, 0]])
    assert u.n_vertices == 113
    with pytest.raises(WorkbenchError, match="no CANDIDE unit"):
        u.unit("AUV99")


def test_unit_counts_match_their_lists(wfm):
    # independent count: per unit, the number after its comments equals its data lines
    u = read_wfm_units(wfm)
    for unit in (*u.animation_units, *u.shape_units):
        assert len(unit.vertices) == len(unit.displacements)
        assert unit.vertices.min() >= 0 and unit.vertices.max() < 113
        assert not unit.vertices.flags.writeable


def test_dense_displacement_adds_repeats():
    from workbench.io.wfm import CandideUnit

    u = CandideUnit("x", np.array([1, 1, 3]), np.array([[1.0, 0, 0], [0, 2, 0], [0, 0, 3]]))
    D = u.dense(5)
    assert D.shape == (5, 3) and np.array_equal(D[1], [1, 2, 0]) and D[0].sum() == 0


def test_optional_sections(tmp_path):
    p = tmp_path / "tiny.wfm"
    p.write_text("""# tiny test model
# VERTEX LIST:
3
0 0 0
1 0 0
0 1 0

# FACE LIST:
1
0 1 2

# ANIMATION PARAMETERS:
1
0 0.5

# TEXTURE:
2
0.1 0.2
0.3 0.4

# END OF FILE
""")
    m = read_wfm(p)
    u = read_wfm_units(p)
    assert m.skin.n_vertices == 3 and u.animation_units == () and u.shape_units == ()
    assert u.animation_parameters == ((0, 0.5),) and u.global_motion is None


_TINY = """# VERTEX LIST:
3
0 0 0
1 0 0
0 1 0

# FACE LIST:
1
0 1 2
"""


def test_other_writers_sections_without_counts(tmp_path):
    """Parameters and texture coordinates listed without a count line, as other writers do."""
    p = tmp_path / "fitted.wfm"
    p.write_text("# fitted by a tracker\n" + _TINY + """
# ANIMATION PARAMETERS:
0 0.25
3 -0.5

# SHAPE PARAMETERS:
1 0.125

# TEXTURE COORDINATES:
0.1 0.2
0.3 0.4
0.5 0.6

# END OF FILE
""")
    u = read_wfm_units(p)
    assert u.animation_parameters == ((0, 0.25), (3, -0.5))
    assert u.shape_parameters == ((1, 0.125),)
    np.testing.assert_array_equal(u.texture_coordinates, [[0.1, 0.2], [0.3, 0.4], [0.5, 0.6]])
    notes = read_wfm(p).provenance.notes
    assert "CANDIDE header: fitted by a tracker" in notes
    assert "3 texture coordinates read (not used for rendering)" in notes


def test_unknown_section_is_skipped_with_a_note(tmp_path):
    p = tmp_path / "extra.wfm"
    p.write_text(_TINY + "\n# MODEL CALIBRATION:\n1 2 3\nfour five\n\n# SHAPE PARAMETERS:\n0\n")
    m = read_wfm(p)
    assert m.skin.n_vertices == 3
    assert any("line 11: section 'MODEL CALIBRATION:'" in n and "skipped" in n
               for n in m.provenance.notes)


def test_header_note_is_not_a_section_name(tmp_path):
    p = tmp_path / "bare.wfm"
    p.write_text(_TINY)
    assert not any(n.startswith("CANDIDE header") for n in read_wfm(p).provenance.notes)


def test_uncounted_parameters_still_checked(tmp_path):
    p = tmp_path / "bad.wfm"
    p.write_text(_TINY + "\n# ANIMATION PARAMETERS:\n0 0.5\n1 nan\n")
    with pytest.raises(ParseError, match=r"bad\.wfm:13: expected a finite number"):
        read_wfm_units(p)
