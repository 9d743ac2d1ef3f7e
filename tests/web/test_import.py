"""Model import in the web workspace (no browser): uploads, the clean-up card, Clean, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from uploads import defective, upload_files

from workbench.app.modelimport import cleanup_summary, read_upload
from workbench.app.workspace import Workspace
from workbench.datasets import resolve_model
from workbench.errors import ParseError, WorkbenchError
from workbench.geometry import topology
from workbench.model import Part
from workbench.prepare.cleanup import clean

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"


@pytest.fixture(scope="module")
def generic():
    return resolve_model("generic-a")


@pytest.fixture
def ws():
    w = Workspace("generic-a", size=(240, 180))
    yield w
    w.close()


def _brute_force_defects(part: Part) -> dict[str, int]:
    """Coincident vertex groups, repeated faces (after merging) and unused vertices, by hand."""
    first: dict[tuple, int] = {}
    rep = np.empty(part.n_vertices, np.int64)
    for i, p in enumerate(map(tuple, part.vertices.tolist())):
        rep[i] = first.setdefault(p, i)
    merged = part.n_vertices - len(first)
    seen, dup = set(), 0
    for f in rep[part.faces].tolist():
        key = frozenset(f)
        dup += key in seen
        seen.add(key)
    used = np.zeros(part.n_vertices, bool)
    used[part.faces.reshape(-1)] = True
    return {"merged": merged, "duplicate": dup, "unused": int((~used).sum())}


def test_upload_with_points_reads_like_the_file_and_reports_the_defects(generic, tmp_path):
    bad = defective(generic)
    files = upload_files(bad, tmp_path)
    up = read_upload(files)
    assert up.mesh_name == "face.obj" and up.points_name == "face.fp.json"
    assert "facewb-model-" not in up.model.provenance.source
    assert set(up.model.feature_points) == set(generic.feature_points)
    for i, fp in generic.feature_points.items():
        assert np.array_equal(up.model.position(i), fp.position)
    oracle = _brute_force_defects(up.model.skin)
    assert oracle == {"merged": 1, "duplicate": 2, "unused": 1}
    _, report = clean(up.model)
    summary = cleanup_summary(up.model.name, report, up.model.units)
    rows = dict(summary.rows)
    assert rows["duplicate vertices merged"] == oracle["merged"]
    assert rows["duplicate faces removed"] == oracle["duplicate"]
    assert rows["unreferenced vertices removed"] == oracle["unused"]
    assert summary.changed
    assert summary.title == f"Clean-up of {up.model.name}: {sum(rows.values())} changes to make"
    assert topology.duplicate_faces(up.model.skin.faces).size  # the independent count agrees
    # the defects are in the skin: the note says so with its sizes
    n, m = up.model.skin.n_vertices, up.model.skin.n_faces
    assert f"skin: {n} -> {n - 2} vertices, {m} -> {m - 2} faces" in summary.notes


def test_import_joins_the_lists_shows_the_card_and_clean_replaces_the_model(ws, generic,
                                                                            tmp_path):
    files = upload_files(defective(generic), tmp_path)
    spec = ws.import_model(files)
    assert spec == "face.obj" and ws.model_spec == spec
    assert spec in ws.model_choices() and "generic-a" in ws.model_choices()
    imported = ws.model
    assert ws.cleanup.summary.changed
    ws.build_rig()
    assert ws.rig_ready
    summary = ws.clean()
    assert not summary.changed and summary.title.endswith("nothing to fix")
    assert ws.model is not imported and not ws.rig_ready  # the rig is built again
    cleaned, _ = clean(imported)
    assert np.array_equal(ws.model.skin.faces, cleaned.skin.faces)
    for i in generic.feature_points:  # the points follow their vertices
        assert np.array_equal(ws.model.position(i), generic.position(i))
    assert ws.undo_label == "clean-up"
    assert ws.undo() == "clean-up"
    assert ws.model is imported and ws.rig_ready and ws.cleanup is None
    # a second import of the same name gets its own entry; choosing the first finds it
    again = ws.import_model(files)
    assert again == "face.obj (2)"
    ws.load_model("face.obj")
    assert ws.model is imported


def test_separate_points_file_and_a_model_without_points(ws, generic, tmp_path):
    files = upload_files(generic, tmp_path, "head.obj")
    pts = files.pop("head.fp.json")
    spec = ws.import_model(files, ("my-points.fp.json", pts))
    assert len(ws.model.feature_points) == len(generic.feature_points)
    assert ws.model.provenance.source == "upload: head.obj + my-points.fp.json"
    # no points at all: it loads and shows; the rig cannot be built and FAPs say why
    ws.import_model({"bare.obj": files["head.obj"]})
    assert not ws.model.feature_points and ws.session.selected_fp is None
    ws.build_rig()
    assert not ws.rig_ready and ws.rig_error
    with pytest.raises(WorkbenchError, match="cannot be animated"):
        ws.set_faps({3: 100.0})
    ws.reset_faps()
    assert ws.draw() in (True, False) and ws.plotter is not None
    assert ws.pick(5, 5) is None
    assert spec in ws.model_choices()


BAD_MESHES = [
    ("obj/bad_number.obj", ParseError),
    ("obj/index_out_of_range.obj", WorkbenchError),
    ("vrml/missing_bracket.wrl", ParseError),
    ("vrml/no_faceset.wrl", WorkbenchError),
    ("wfm/bad_number.wfm", ParseError),
    ("obj/empty.obj", WorkbenchError),
]


@pytest.mark.parametrize(("rel", "kind"), BAD_MESHES)
def test_a_bad_mesh_names_the_upload_and_keeps_the_model(ws, rel, kind):
    before, choices = ws.model, ws.model_choices()
    path = BAD / rel
    data = path.read_bytes()
    with pytest.raises(kind) as info:
        ws.import_model({path.name: data})
    msg = str(info.value)
    assert msg.startswith(f"{path.name}:"), msg
    assert "facewb-model-" not in msg
    if isinstance(info.value, ParseError):
        assert info.value.file == path.name
        # the line is the one the reader names for the file on disk
        with pytest.raises(ParseError) as direct:
            from workbench.io import load_model

            load_model(path)
        assert direct.value.line == info.value.line
    assert ws.model is before and ws.model_choices() == choices


@pytest.mark.parametrize("name", ["not_json.fp.json", "unknown_id.fp.json",
                                  "vertex_out_of_range.fp.json", "truncated.fp.json"])
def test_a_bad_points_file_names_itself_and_keeps_the_model(ws, generic, tmp_path, name):
    files = upload_files(generic, tmp_path)
    files.pop("face.fp.json")
    before = ws.model
    with pytest.raises(WorkbenchError) as info:
        ws.import_model(files, (name, (BAD / "points" / name).read_bytes()))
    msg = str(info.value)
    assert msg.startswith(f"{name}:"), msg
    assert "facewb-model-" not in msg
    assert ws.model is before


def test_upload_shapes_that_are_refused(ws, generic, tmp_path):
    files = upload_files(generic, tmp_path)
    with pytest.raises(WorkbenchError, match="got no mesh file"):
        ws.import_model({"face.fp.json": files["face.fp.json"]})
    with pytest.raises(WorkbenchError, match="2 mesh files"):
        ws.import_model({"a.obj": files["face.obj"], "b.obj": files["face.obj"]})
    with pytest.raises(WorkbenchError, match="empty"):
        ws.import_model({"face.obj": b""})
    with pytest.raises(WorkbenchError, match="not a feature-point file"):
        ws.import_model({"face.obj": files["face.obj"]}, ("notes.txt", b"x"))
    with pytest.raises(WorkbenchError, match="no usable name"):
        ws.import_model({"..": files["face.obj"]})
    # a name with directories is reduced to the file name (nothing escapes the temp dir)
    assert ws.import_model({"../../x/face.obj": files["face.obj"]}) == "face.obj"
