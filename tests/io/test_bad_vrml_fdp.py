"""Every file of the bad VRML and bad .fdp corpora is refused with the right line.

Each expectation is (exception type, line or None, a fragment of the message).
The tables must name every file of the corpus, so that a file added without an
expectation fails here instead of being silently ignored.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from errorchecks import assert_clear_error

from workbench.errors import FeaturePointError, ParseError, WorkbenchError
from workbench.io.vrml import read_vrml
from workbench.io.xface_fdp import read_fdp
from workbench.model import FaceModel, Part

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"

VRML_CASES = {
    "missing_header.wrl": (ParseError, 1, "expected the VRML97 header"),
    "vrml1_header.wrl": (ParseError, 1, "found '#VRML V1.0 ascii'"),
    "empty.wrl": (ParseError, 1, "expected the VRML97 header"),
    "truncated_points.wrl": (ParseError, 8, "']' closing the Coordinate point list opened at "
                             "line 6, found 'end of file'"),
    "truncated_node.wrl": (ParseError, 13, "']' closing the Transform children list opened at "
                           "line 3, found 'end of file'"),
    "comment_bracket_truncated.wrl": (ParseError, 6, "']' closing the Coordinate point list"),
    "extra_brace.wrl": (ParseError, 16, "a node, PROTO, ROUTE or end of file, found '}'"),
    "missing_bracket.wrl": (ParseError, 10, "a node or ']' in Transform children, found '}'"),
    "bad_number_point.wrl": (ParseError, 8, "a number in Coordinate point, found '1.x'"),
    "bad_number_coordindex.wrl": (ParseError, 11, "an integer in IndexedFaceSet coordIndex, "
                                  "found '2.5'"),
    "coordindex_out_of_range.wrl": (ParseError, 11, "coordIndex in 0..3 or -1 (IndexedFaceSet "
                                    "face-FACES has 4 coordinates), found '7'"),
    "coordindex_negative.wrl": (ParseError, 11, "found '-2'"),
    "nan_coordinate.wrl": (ParseError, 8, "a finite number in Coordinate point, found 'NaN'"),
    "inf_coordinate.wrl": (ParseError, 9, "a finite number in Coordinate point, found '1e999'"),
    "points_not_triples.wrl": (ParseError, 8, "a multiple of 3 numbers in Coordinate point"),
    "undefined_use.wrl": (ParseError, 18, "a name DEFined earlier in the file after USE, "
                          "found 'head'"),
    "unterminated_string.wrl": (ParseError, 3, "a closing '\"' for the string"),
    "bad_bool.wrl": (ParseError, 12, "TRUE or FALSE for IndexedFaceSet ccw, found 'YES'"),
    "bad_rotation_axis.wrl": (ParseError, 3, "a non-zero rotation axis in Transform rotation"),
    "bad_rotation_number.wrl": (ParseError, 3, "a finite number for Transform rotation, "
                                "found 'inf'"),
    "no_faceset.wrl": (ParseError, None, "at least one IndexedFaceSet with coordinates"),
    "no_faces.wrl": (ParseError, None, "at least one face in the IndexedFaceSets' coordIndex, "
                     "found '3 points and no faces'"),
    "meta_bad_entry.wrl": (ParseError, 3, "facewb-meta entries of key=value words, "
                           "found 'model name'"),
    "meta_bad_pivot.wrl": (ParseError, 2, "a pivot of 3 numbers x,y,z for part face-FACES"),
    "meta_version.wrl": (ParseError, 4, "'facewb-meta 1' in WorldInfo info, "
                         "found 'facewb-meta 2'"),
    "meta_unknown_part.wrl": (ParseError, 2, "facewb-meta parts naming IndexedFaceSets of the "
                              "file, found 'nose'"),
    "field_without_value.wrl": (ParseError, 13, "a number for IndexedFaceSet creaseAngle, "
                                "found '}'"),
    "bad_def_name.wrl": (ParseError, 2, "a valid VRML name after DEF, found '3d'"),
    "crlf_bad_number.wrl": (ParseError, 8, "a number in Coordinate point, found 'zero'"),
    "invalid_utf8.wrl": (ParseError, 3, "UTF-8 text, found 'byte 0xe9'"),
}

FDP_CASES = {
    "malformed.fdp": (ParseError, 16, "well-formed XML, found 'mismatched tag'"),
    "truncated.fdp": (ParseError, 15, "well-formed XML"),
    "not_xml.fdp": (ParseError, 1, "well-formed XML"),
    "wrong_root.fdp": (ParseError, 2, "the root element <xfdp>, found '<fdps>'"),
    "unknown_id.fdp": (ParseError, 15, "an MPEG-4 feature point id (2.1 ... 11.6) in name= of "
                       "<fdp>, found '2.15'"),
    "id_with_letters.fdp": (ParseError, 15, "found 'mouth'"),
    "missing_part.fdp": (FeaturePointError, 15, "feature point 2.1 affects part "
                         "'song_head-FACES', which model 'bad-corpus' does not have"),
    "index_out_of_range.fdp": (FeaturePointError, 15, "refers to vertex 10 of part 'face', "
                               "which has 10 vertices"),
    "region_out_of_range.fdp": (FeaturePointError, 15, "refers to vertex 30 of part 'face'"),
    "negative_index.fdp": (ParseError, 15, "a vertex index (a non-negative integer) in index= "
                           "of <fdp>, found '-3'"),
    "bad_region_index.fdp": (ParseError, 16, "vertex indices in <indices> of feature point 2.1, "
                             "found 'x3'"),
    "missing_affects.fdp": (ParseError, 15, "attribute affects= on <fdp>"),
    "bad_fap.fdp": (ParseError, 17, "a 0-based FAP number 0..67 in fap=, found '68'"),
    "bad_weight.fdp": (ParseError, 17, "a finite number in weight= of <influence>, found 'nan'"),
    "bad_fapu.fdp": (ParseError, 5, "a finite number in MW0= of <fapu>, found 'wide'"),
}


def _model() -> FaceModel:
    """The model the bad .fdp files are read against: parts 'face' (10 v) and 'eye_l' (3 v)."""
    V = np.c_[np.arange(10.0), np.zeros(10), np.zeros(10)]
    F = [[0, 1, 2]]
    return FaceModel(
        [Part("face", V, F, role="skin"), Part("eye_l", V[:3] + [0, 0, 1], F, role="eyeball_l")],
        name="bad-corpus",
    )


def _check(exc: BaseException, path: Path, kind: type, line: int | None, fragment: str) -> None:
    assert_clear_error(exc, path, kind, line, fragment)
    assert isinstance(exc, WorkbenchError)
    msg = str(exc)
    if line is None:
        assert not msg[len(str(path)) + 1:].lstrip().startswith(tuple("0123456789")), msg
    # raised on purpose, not a chained exception from deep inside
    assert exc.__cause__ is None
    assert exc.__context__ is None or exc.__suppress_context__


def test_tables_cover_the_corpora():
    assert sorted(p.name for p in (BAD / "vrml").iterdir()) == sorted(VRML_CASES)
    assert sorted(p.name for p in (BAD / "fdp").iterdir()) == sorted(FDP_CASES)


@pytest.mark.parametrize("name", sorted(VRML_CASES))
def test_bad_vrml(name):
    path = BAD / "vrml" / name
    kind, line, fragment = VRML_CASES[name]
    with pytest.raises(WorkbenchError) as info:
        read_vrml(path)
    _check(info.value, path, kind, line, fragment)


@pytest.mark.parametrize("name", sorted(FDP_CASES))
def test_bad_fdp(name):
    path = BAD / "fdp" / name
    kind, line, fragment = FDP_CASES[name]
    with pytest.raises(WorkbenchError) as info:
        read_fdp(path, _model())
    _check(info.value, path, kind, line, fragment)


def test_good_entries_of_the_fdp_corpus_bind(tmp_path):
    """The well-formed entries the bad files share do read (the files fail only where meant)."""
    text = (BAD / "fdp" / "unknown_id.fdp").read_text()
    p = tmp_path / "good.fdp"
    p.write_text(text.replace('name="2.15"', 'name="2.1"'))
    fps = read_fdp(p, _model())
    assert sorted(fps) == ["2.1", "3.5", "9.3"]
    assert fps["3.5"].part == "eye_l" and fps["3.5"].vertex == 0
    assert fps["9.3"].part == "face" and fps["9.3"].vertex == 5
