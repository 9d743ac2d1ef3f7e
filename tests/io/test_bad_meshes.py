"""Every file of the bad OBJ, PLY, STL, feature-point, Greta and CANDIDE corpora is refused
properly.

Each expectation is (exception type, line or None, a fragment of the message);
``None`` means the problem belongs to the whole file (nothing to read, a
section or key that is absent). The tables must name every file of their
folder, so that a file added without an expectation fails here instead of
being silently ignored.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from errorchecks import assert_clear_error

from workbench.errors import FeaturePointError, ParseError
from workbench.io.greta import read_greta, read_greta_points
from workbench.io.meshfile import read_mesh
from workbench.io.points import read_points
from workbench.io.wfm import read_wfm, read_wfm_units
from workbench.model import FaceModel, Part

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"

OBJ_CASES = {
    "bad_corner.obj": (ParseError, 5, "an integer index in a face corner, found '1/a'"),
    "bad_number.obj": (ParseError, 2, "a number in a vertex, found 'x'"),
    "corner_four_fields.obj": (ParseError, 4, "a face corner v, v/vt, v//vn or v/vt/vn"),
    "crlf_bad_number.obj": (ParseError, 3, "a number in a vertex, found 'one'"),
    "empty.obj": (ParseError, None, "at least one 'v' line"),
    "no_vertices.obj": (ParseError, None, "at least one 'v' line"),
    "no_faces.obj": (ParseError, None, "at least one face ('f' line), found '3 vertices and no "
                     "faces'"),
    "groups_no_faces.obj": (ParseError, None, "found '3 vertices and no faces'"),
    "index_out_of_range.obj": (ParseError, 5, "a v index in 1..3 (the file has 3 'v' lines), "
                               "found '9'"),
    "index_zero.obj": (ParseError, 4, "a non-zero index (OBJ counts from 1), found '0'"),
    "relative_out_of_range.obj": (ParseError, 4, "a relative v index within the 3 v lines read "
                                  "so far, found '-5'"),
    "inf_vertex.obj": (ParseError, 3, "a finite number in a vertex, found '1e999'"),
    "nan_vertex.obj": (ParseError, 2, "a finite number in a vertex, found 'nan'"),
    "too_few_corners.obj": (ParseError, 4, "at least 3 vertex references after 'f'"),
    "vertex_two_numbers.obj": (ParseError, 2, "3, 4 or 6 numbers after 'v'"),
    "vertex_backtrack.obj": (ParseError, 2, "a number in a vertex, found '1x'"),
    "vt_out_of_range.obj": (ParseError, 5, "a vt index in 1..1"),
    "vn_out_of_range.obj": (ParseError, 5, "a vn index in 1..1"),
    "meta_bad_pivot.obj": (ParseError, 2, "pivot as 3 numbers x,y,z, found '1,2'"),
    "meta_bad_role.obj": (ParseError, 2, "a part role in ("),
    "meta_bad_units.obj": (ParseError, 2, "model units mm, cm, m or unknown"),
    "meta_not_key_value.obj": (ParseError, 2, "facewb-meta entries of key=value words"),
    "meta_unknown_part.obj": (ParseError, 2, "facewb-meta parts naming parts of the file, "
                              "found 'nose'"),
    "meta_without_header.obj": (ParseError, 1, "'# facewb-meta 1' before metadata entries"),
    "meta_wrong_version.obj": (ParseError, 1, "'facewb-meta 1', found 'facewb-meta 2'"),
}

PLY_CASES = {
    "empty.ply": (ParseError, None, "a PLY file ('ply' on the first line), found 'an empty "
                  "file'"),
    "garbage.ply": (ParseError, 1, "'ply' on the first line (a PLY file)"),
    "not_ply.ply": (ParseError, 1, "'ply' on the first line (a PLY file), found 'solid cube'"),
    "no_format.ply": (ParseError, 2, "the 'format' line before the elements"),
    "bad_format.ply": (ParseError, 2, "'format ascii|binary_little_endian|binary_big_endian "
                       "1.0', found 'format binary 1.0'"),
    "bad_version.ply": (ParseError, 2, "PLY format version 1.0, found '2.0'"),
    "bad_header_line.ply": (ParseError, 3, "a PLY header line (format, comment, obj_info, "
                            "element, property or end_header), found 'vertices 3'"),
    "bad_property.ply": (ParseError, 6, "found 'property flaot y'"),
    "property_before_element.ply": (ParseError, 3, "an 'element' line before its properties"),
    "no_end_header.ply": (ParseError, 4, "'end_header' closing the PLY header, found 'end of "
                          "file'"),
    "no_vertex_element.ply": (ParseError, None, "an 'element vertex' line in the PLY header"),
    "no_z.ply": (ParseError, 4, "properties x, y and z of element 'vertex', found 'no z'"),
    "no_vertices.ply": (ParseError, 4, "at least one vertex, found 'element vertex 0'"),
    "float_indices.ply": (ParseError, 9, "an integer type for the face's vertex indices, "
                          "found 'float'"),
    "face_without_indices.ply": (ParseError, 8, "a list property 'vertex_indices' in element "
                                 "'face'"),
    "truncated.ply": (ParseError, 8, "1 'face' records as this line says, found '0 before the "
                      "end of the file'"),
    "truncated_vertices.ply": (ParseError, 4, "3 'vertex' records as this line says, found '2 "
                               "before the end of the file'"),
    "trailing_data.ply": (ParseError, 15, "the end of the file after the records the header "
                          "declares, found '3 0 2 1'"),
    "vertex_short_record.ply": (ParseError, 12, "3 values in a 'vertex' record (x y z), "
                                "found '1 0'"),
    "bad_number.ply": (ParseError, 12, "a number for property 'y' of element 'vertex', "
                       "found 'abc'"),
    "underscore_number.ply": (ParseError, 12, "a number for property 'x' of element 'vertex', "
                              "found '1_0'"),
    "nan_vertex.ply": (ParseError, 12, "finite x, y, z coordinates of vertex 1, "
                       "found '1.0 nan 0.0'"),
    "crlf_nan_vertex.ply": (ParseError, 13, "finite x, y, z coordinates of vertex 2, "
                            "found 'inf 0.0 0.0'"),
    "face_out_of_range.ply": (ParseError, 14, "vertex indices in 0..2 in face 0 (the file has 3 "
                              "vertices), found '7'"),
    "face_negative.ply": (ParseError, 14, "vertex indices in 0..2 in face 0 (the file has 3 "
                          "vertices), found '-1'"),
    "face_two_corners.ply": (ParseError, 14, "at least 3 vertex indices in face 0, found '2'"),
    "face_list_short.ply": (ParseError, 14, "3 values in list property 'vertex_indices' of "
                            "element 'face' as its length says, found '2'"),
    "face_list_long.ply": (ParseError, 14, "the end of the 'face' record after its properties, "
                           "found '2'"),
    "face_index_not_integer.ply": (ParseError, 14, "an integer in list property "
                                   "'vertex_indices' of element 'face', found '1.5'"),
    "no_faces.ply": (ParseError, 8, "at least one face, found '3 vertices and no faces'"),
    "degenerate_faces.ply": (ParseError, 8, "at least one face with 3 distinct vertices, "
                             "found '2 degenerate faces'"),
    "no_face_element.ply": (ParseError, None, "at least one face, found '3 vertices and no "
                            "faces'"),
    "binary_truncated.ply": (ParseError, 7, "2 'face' records as this line says, found 'the end "
                             "of the file inside them'"),
    "binary_trailing_data.ply": (ParseError, None, "the end of the file after the records the "
                                 "header declares, found '3 more bytes'"),
    "binary_face_out_of_range.ply": (ParseError, None, "vertex indices in 0..3 in face 1 (the "
                                     "file has 4 vertices), found '4'"),
    "binary_nan_vertex.ply": (ParseError, None, "finite x, y, z coordinates of vertex 2, "
                              "found '1.0 nan 0.0'"),
    "binary_negative_length.ply": (ParseError, None, "a list length of 0 or more in 'face' "
                                   "record 1"),
}

_STL_KIND = "an ASCII STL ('solid' first) or a binary STL (84 bytes and 50 per triangle)"
STL_CASES = {
    "empty.stl": (ParseError, None, f"{_STL_KIND}, found 'an empty file'"),
    "text.stl": (ParseError, None, f"{_STL_KIND}, found '19 bytes'"),
    "garbage.stl": (ParseError, None, f"{_STL_KIND}, found '300 bytes, not 84 + 50 x "),
    "binary_truncated.stl": (ParseError, None, f"{_STL_KIND}, found '164 bytes, not 84 + 50 x "
                             "2'"),
    "binary_solid_header_truncated.stl": (ParseError, None, f"{_STL_KIND}, found '177 bytes"),
    "binary_no_triangles.stl": (ParseError, None, "at least one triangle, found 'no faces'"),
    "binary_nan.stl": (ParseError, None, "finite vertex coordinates in triangle 1"),
    "no_facets.stl": (ParseError, None, "at least one triangle, found 'no faces'"),
    "ascii_truncated.stl": (ParseError, 11, "'endsolid' closing the solid opened at line 1, "
                            "found 'end of file'"),
    "ascii_no_endsolid.stl": (ParseError, 8, "'endsolid' closing the solid opened at line 1"),
    "ascii_bad_number.stl": (ParseError, 5, "a number in an STL vertex, found 'x'"),
    "ascii_nan.stl": (ParseError, 6, "a finite number in an STL vertex, found 'NaN'"),
    "ascii_vertex_two_numbers.stl": (ParseError, 6, "'vertex x y z' (3 numbers), found "
                                     "'vertex 0 1'"),
    "ascii_quad_facet.stl": (ParseError, 8, "3 vertices in a facet (a triangle), found '4 "
                             "vertices'"),
    "ascii_missing_outer_loop.stl": (ParseError, 3, "'outer loop', found 'vertex 0 0 0'"),
    "ascii_garbage_after_endsolid.stl": (ParseError, 10, "'solid NAME' or the end of the file, "
                                         "found 'hello'"),
}

POINTS_CASES = {
    "bad_units.fp.json": (ParseError, 7, "units in ('mm', 'cm', 'm', 'unknown'), found 'inch'"),
    "bound_without_part.fp.json": (ParseError, 6, "a 'part' for point 9.3"),
    "duplicate_id.fp.json": (FeaturePointError, 7, "2.1 is defined twice (first at line 5)"),
    "duplicate_key.fp.json": (ParseError, 6, "each key once in an object, found 'vertex'"),
    "empty.fp.json": (ParseError, 1, "a JSON object '{' at the start of the file"),
    "flags_not_list.fp.json": (ParseError, 6, "'flags' as a list of non-empty strings"),
    "free_without_position.fp.json": (ParseError, 6, "a 'position' for free point 7.1"),
    "id_with_letters.fp.json": (FeaturePointError, 6, "'nose' is not an MPEG-4 feature point"),
    "infinite_position.fp.json": (ParseError, 6, "3 finite numbers for 'position' of point 7.1"),
    "invalid_utf8.fp.json": (ParseError, 3, "UTF-8 text, found 'byte 0xe9'"),
    "missing_points.fp.json": (ParseError, None, "a top-level key 'points'"),
    "nan_position.fp.json": (ParseError, 6, "3 finite numbers for 'position' of point 7.1"),
    "not_an_object.fp.json": (ParseError, 1, "a JSON object '{'"),
    "not_json.fp.json": (ParseError, 6, "valid JSON: Expecting ',' delimiter (column 34)"),
    "points_not_objects.fp.json": (ParseError, 6, "a point object {...}"),
    "short_position.fp.json": (ParseError, 6, "'position' of 3 numbers in point 7.1"),
    "trailing_garbage.fp.json": (ParseError, 10, "end of file after the top-level object"),
    "truncated.fp.json": (ParseError, 5, "valid JSON: Unterminated string"),
    "unknown_id.fp.json": (FeaturePointError, 6, "'2.15' is not an MPEG-4 feature point id"),
    "unknown_part.fp.json": (FeaturePointError, 6, "feature point 9.3 names part 'nose'"),
    "unknown_point_key.fp.json": (ParseError, 6, "in point 9.3, found 'weight'"),
    "unknown_top_key.fp.json": (ParseError, 7, "only top-level keys"),
    "version_as_string.fp.json": (ParseError, 8, "version 1 (the version this reader "
                                  "understands), found \"'1'\""),
    "vertex_float.fp.json": (ParseError, 6, "an integer or null 'vertex' in point 9.3"),
    "vertex_negative.fp.json": (FeaturePointError, 6, "9.3 is bound to vertex -3 of part "
                                "'skin', which has 10 vertices"),
    "vertex_out_of_range.fp.json": (FeaturePointError, 6, "3.5 is bound to vertex 4 of part "
                                    "'eye_l', which has 4 vertices (0..3)"),
    "wrong_format.fp.json": (ParseError, 2, "format 'facewb-feature-points'"),
    "wrong_version.fp.json": (ParseError, 8, "version 1 (the version this reader understands)"),
}

GRETA_CASES = {
    "bad_coord.vtx": (ParseError, 8, "a number, found 'x'"),
    "bad_header.vtx": (ParseError, 3, "'mesh tri N co M vn K'"),
    "coord_count.vtx": (ParseError, 3, "coords 0..3 as the header says"),
    "coord_missing_paren.vtx": (ParseError, 9, "'coord i (x, y, z)' with three numbers"),
    "duplicate_coord.vtx": (ParseError, 9, "coord 2 once (first at line 8)"),
    "nan_coord.vtx": (ParseError, 7, "a finite number, found 'nan'"),
    "no_header.vtx": (ParseError, None, "a 'mesh tri N co M' line"),
    "tri_count.vtx": (ParseError, 3, "tris 0..2 as the header says"),
    "tri_malformed.vtx": (ParseError, 5, "'tri i ... co a b c ...'"),
    "tri_out_of_range.vtx": (ParseError, 5, "coord indices in 0..3, found '9'"),
    "vnormal_count.vtx": (ParseError, 3, "5 vnormal lines as the header says"),
    "bad_group_header_FDPs.txt": (ParseError, 2, "'GROUP g n' or 'END', found 'GROUP 2 x'"),
    "bad_point_line_FDPs.txt": (ParseError, 8, "a point line 'x y z #vertex'"),
    "count_mismatch_FDPs.txt": (ParseError, 8, "2 point lines in #GROUP 2 as the header says"),
    "group_too_big_FDPs.txt": (FeaturePointError, 2, "group 7 has 1 feature points"),
    "missing_block_FDPs.txt": (ParseError, None, "a #GROUP block for each group of the header "
                               "(missing: 3)"),
    "missing_vertex_mark_FDPs.txt": (ParseError, 8, "a point line 'x y z #vertex'"),
    "no_end_FDPs.txt": (ParseError, 2, "'END' closing the group sizes"),
    "no_start_FDPs.txt": (ParseError, 1, "'#START' opening the group sizes"),
    "points_before_group_FDPs.txt": (ParseError, 6, "'#GROUP g' before point lines"),
    "too_many_lines_FDPs.txt": (ParseError, 11, "1 point lines in #GROUP 3"),
    "undeclared_group_FDPs.txt": (ParseError, 12, "a group listed in the header"),
    "unknown_group_FDPs.txt": (FeaturePointError, 2, "feature-point group 12 does not exist"),
    "vertex_out_of_range_FDPs.txt": (FeaturePointError, 8, "feature point 2.2 is bound to "
                                     "vertex 99, but part 'head' has 4 vertices"),
}

WFM_CASES = {
    "bad_count.wfm": (ParseError, 2, "the number of vertices, found 'three'"),
    "bad_global_motion.wfm": (ParseError, 13, "3 numbers for the global scale"),
    "bad_number.wfm": (ParseError, 4, "a number in the vertex list, found 'abc'"),
    "bad_parameters.wfm": (ParseError, 13, "'unit value' in the animation parameters"),
    "data_outside_section.wfm": (ParseError, 2, "a section line such as '# VERTEX LIST:'"),
    "duplicate_section.wfm": (ParseError, 11, "'# VERTEX LIST:' once (first at line 1)"),
    "face_not_triangle.wfm": (ParseError, 9, "'a b c' (a triangle) in the face list"),
    "face_out_of_range.wfm": (ParseError, 9, "a vertex index in 0..2 in the face list, "
                              "found '7'"),
    "faces_before_vertices.wfm": (ParseError, 1, "the vertex list before the face list"),
    "nan_vertex.wfm": (ParseError, 5, "a finite number in the vertex list, found 'nan'"),
    "no_face_list.wfm": (ParseError, None, "a '# FACE LIST:' section"),
    "no_vertex_list.wfm": (ParseError, 2, "the vertex list before the face list"),
    "short_vertex_list.wfm": (ParseError, 7, "vertex 3 of 4, found '# FACE LIST:'"),
    "truncated_units.wfm": (ParseError, 16, "a 'vertex dx dy dz' line of 'Head height', "
                            "found 'end of file'"),
    "unit_bad_displacement.wfm": (ParseError, 17, "a finite number in 'FAP 3 open_jaw'"),
    "unit_bad_line.wfm": (ParseError, 16, "'vertex dx dy dz' in 'AUV0 test unit'"),
    "unit_count_short.wfm": (ParseError, 18, "unit 2 of 2 in the animation units"),
    "unit_vertex_out_of_range.wfm": (ParseError, 17, "a vertex index in 0..2 in "
                                     "'AUV0 test unit', found '9'"),
    "vertex_two_numbers.wfm": (ParseError, 4, "'x y z' in the vertex list"),
    "uncounted_parameters_nan.wfm": (ParseError, 13, "a finite number in animation "
                                     "parameters, found 'nan'"),
}


def _points_model() -> FaceModel:
    V = np.arange(30.0).reshape(10, 3) - [0, 1, 2]  # vertex 0 at the origin
    return FaceModel([Part("skin", V, [[0, 1, 2]], role="skin"),
                      Part("eye_l", np.eye(4, 3) + 5, [[0, 1, 2]], role="eyeball_l")],
                     name="tiny", units="mm")


def _greta_model() -> FaceModel:
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.5]])
    return FaceModel([Part("head", V, [[0, 1, 2], [0, 2, 3]], role="skin")])


READERS = {
    "obj": (OBJ_CASES, read_mesh),
    "ply": (PLY_CASES, read_mesh),
    "stl": (STL_CASES, read_mesh),
    "points": (POINTS_CASES, lambda p: read_points(p, _points_model())),
    "greta": (GRETA_CASES, lambda p: read_greta(p) if p.suffix == ".vtx"
              else read_greta_points(p, _greta_model())),
    "wfm": (WFM_CASES, lambda p: (read_wfm(p), read_wfm_units(p))),
}


@pytest.mark.parametrize("folder", sorted(READERS))
def test_tables_cover_the_corpus(folder):
    cases, _ = READERS[folder]
    assert sorted(p.name for p in (BAD / folder).iterdir()) == sorted(cases)


@pytest.mark.parametrize("folder, name", [(f, n) for f in sorted(READERS)
                                          for n in sorted(READERS[f][0])])
def test_bad_file_is_refused(folder, name):
    cases, reader = READERS[folder]
    error, line, fragment = cases[name]
    path = BAD / folder / name
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a refused file must not also warn
        with pytest.raises(error) as ei:
            reader(path)
    assert_clear_error(ei.value, path, error, line, fragment)
    if line is None:
        assert str(ei.value).startswith(f"{path}: ")


def test_wfm_errors_are_the_same_for_mesh_and_units():
    for name in WFM_CASES:
        msgs = []
        for reader in (read_wfm, read_wfm_units):
            with pytest.raises(ParseError) as ei:
                reader(BAD / "wfm" / name)
            msgs.append(str(ei.value))
        assert msgs[0] == msgs[1]
