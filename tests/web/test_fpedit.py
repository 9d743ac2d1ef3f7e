"""Feature-point editing and background rig builds in the web workspace (no browser)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from workbench.app.fpedit import (
    EDITED_FLAG,
    edit_part,
    move_feature_point,
    nearest_vertex,
    violation_messages,
)
from workbench.app.workspace import RigNotReady, Workspace
from workbench.datasets import resolve_model
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.io.points import read_points
from workbench.mpeg4 import check_constraints


@pytest.fixture(scope="module")
def generic():
    return resolve_model("generic-a")


@pytest.fixture(scope="module")
def ws():
    w = Workspace("generic-a", size=(320, 240))
    w.build_rig()
    yield w
    w.close()


def rest(model):
    return {n: p.vertices for n, p in model.parts.items()}


coords = st.floats(-100, 100, allow_nan=False, width=64)


@settings(max_examples=50, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(1, 30), st.just(3)), elements=coords),
       arrays(np.float64, 3, elements=coords))
def test_nearest_vertex_is_the_brute_force_minimum(V, p):
    i = nearest_vertex(V, p)
    d = [float(np.sum((v - p) ** 2)) for v in V]
    assert d[i] == min(d) and i == d.index(min(d))


def test_nearest_vertex_refuses_no_vertices():
    with pytest.raises(FeaturePointError):
        nearest_vertex(np.zeros((0, 3)), np.zeros(3))


def test_a_bound_point_moves_to_the_clicked_vertex_and_nothing_else_changes(generic):
    target = 1234
    click = generic.skin.vertices[target] + [0.01, -0.02, 0.0]  # near, not on, the vertex
    new, fp = move_feature_point(generic, "3.1", rest(generic), click)
    assert (fp.part, fp.vertex) == ("skin", target)
    assert np.array_equal(new.position("3.1"), generic.skin.vertices[target])
    assert EDITED_FLAG in fp.flags
    assert generic.feature_points["3.1"].vertex == 124  # the old model is untouched
    for i, old in generic.feature_points.items():
        if i != "3.1":
            got = new.feature_points[i]
            assert (got.part, got.vertex, got.flags) == (old.part, old.vertex, old.flags)
            assert np.array_equal(got.position, old.position)


def test_posed_click_binds_the_same_vertex_index(generic):
    posed = rest(generic)
    posed["skin"] = posed["skin"] + [0.0, -7.0, 3.0]  # everything displaced
    target = 800
    new, fp = move_feature_point(generic, "2.1", posed, posed["skin"][target])
    assert fp.vertex == target
    assert np.array_equal(new.position("2.1"), generic.skin.vertices[target])  # neutral


def test_points_on_other_parts_stay_there_free_points_stay_free(generic):
    eye = generic.parts["eyeball_l"].vertices
    assert edit_part(generic, "3.5") == "eyeball_l"
    _, fp = move_feature_point(generic, "3.5", rest(generic), eye[10] + 0.001)
    assert (fp.part, fp.vertex) == ("eyeball_l", 10)
    assert not generic.feature_points["7.1"].bound
    posed = rest(generic)
    posed["skin"] = posed["skin"] + [0.0, 5.0, 0.0]
    click = posed["skin"][300] + [0.0, 0.0, 0.5]
    _, fp = move_feature_point(generic, "7.1", posed, click)
    assert fp.vertex is None
    np.testing.assert_allclose(fp.position, click - [0.0, 5.0, 0.0])  # back to the neutral face
    # a point the model lacks is added, bound to the skin
    bare = generic.with_feature_points({})
    new, fp = move_feature_point(bare, "9.3", rest(bare), generic.skin.vertices[5])
    assert list(new.feature_points) == ["9.3"] and fp.vertex == 5
    with pytest.raises(FeaturePointError):
        move_feature_point(generic, "99.1", rest(generic), click)


def test_violation_message_names_the_clause_and_the_residual(generic):
    V = generic.skin.vertices
    p = generic.position("3.1") + [12.0, 0.0, 0.0]
    v = nearest_vertex(V, p)
    moved, _ = move_feature_point(generic, "3.1", rest(generic), V[v])
    lines = violation_messages(check_constraints(moved.positions(), moved.size), "mm")
    # the standard's 3.1.x = (3.7.x + 3.11.x)/2, worked out by hand
    expected = V[v][0] - (generic.position("3.7")[0] + generic.position("3.11")[0]) / 2
    assert f"3.1.x = (3.7.x + 3.11.x)/2 off by {abs(expected):.3g} mm" in lines
    assert violation_messages(check_constraints(generic.positions(), generic.size)) == []


def test_workspace_edit_updates_constraints_undo_restores_with_its_rig(ws):
    ws.load_model("generic-a")
    ws.build_rig()
    original = ws.model
    assert ws.constraint_messages() == []
    V = original.skin.vertices
    ws.move_point("3.1", V[nearest_vertex(V, original.position("3.1") + [12.0, 0, 0])])
    assert ws.model is not original and ws.session.selected_fp == "3.1"
    assert any(m.startswith("3.1.x = (3.7.x + 3.11.x)/2 off by") for m in
               ws.constraint_messages())
    assert ws.undo_label == "move 3.1" and not ws.rig_ready
    ws.build_rig()
    ws.set_faps({19: 500.0})  # close_t_l_eyelid moves 3.1
    moved_pose = ws.session.pose(0)["skin"]
    assert ws.undo() == "move 3.1"
    assert ws.model is original and ws.rig_ready  # the earlier rig comes back with it
    assert ws.session.frame.values[19] == 500  # the FAPs stay
    assert ws.constraint_messages() == []
    assert not np.array_equal(moved_pose, ws.session.pose(0)["skin"])  # another rig
    with pytest.raises(WorkbenchError, match="nothing to undo"):
        ws.undo()
    ws.reset_faps()


def test_click_at_a_vertex_pixel_moves_the_point_there(ws):
    import vtk

    ws.load_model("generic-a")
    ws.build_rig()
    ws.reset_faps()
    ws.set_plugin(None)
    ws.draw()
    target = ws.model.position("9.3")  # the nose tip faces the camera
    coord = vtk.vtkCoordinate()
    coord.SetCoordinateSystemToWorld()
    coord.SetValue(*target)
    x, y = coord.GetComputedDoubleDisplayValue(ws.plotter.renderer)
    assert ws.move_point_to_pixel("2.1", x, y) == "2.1"
    fp = ws.model.feature_points["2.1"]
    # the vertex under the pixel: 9.3's own, or one next to it
    V = ws.model.skin.vertices
    edge = np.median(np.linalg.norm(V[ws.model.skin.faces[:, 0]] - V[ws.model.skin.faces[:, 1]],
                                    axis=1))
    assert np.linalg.norm(V[fp.vertex] - target) <= 2 * edge
    assert ws.move_point_to_pixel("2.1", 1, 1) is None  # the background
    ws.undo()


def test_save_points_writes_what_reads_back(ws, tmp_path, monkeypatch):
    tmp_path = tmp_path.resolve()
    monkeypatch.setattr(ws, "workdir", tmp_path)  # saves are confined to the work folder
    ws.load_model("generic-a")
    V = ws.model.skin.vertices
    ws.move_point("2.1", V[42])
    path = ws.save_points(tmp_path / "edited.fp.json")
    back = read_points(path, ws.model)
    assert back["2.1"].vertex == 42
    assert set(back) == set(ws.model.feature_points)
    for i, fp in ws.model.feature_points.items():
        np.testing.assert_array_equal(back[i].position, fp.position)
    with pytest.raises(WorkbenchError, match=r"\.fp\.json"):
        ws.save_points(tmp_path / "edited.json")
    with pytest.raises(WorkbenchError, match="does not exist"):
        ws.save_points(tmp_path / "nowhere" / "x.fp.json")
    # a dataset's default is the work folder; a relative path is taken from it
    assert ws.default_points_path() == tmp_path / "generic-a.fp.json"
    assert ws.save_points("rel.fp.json") == tmp_path / "rel.fp.json"
    ws.undo()


def test_save_points_refuses_paths_outside_the_work_folder(ws, tmp_path, monkeypatch):
    work = (tmp_path / "work").resolve()
    work.mkdir()
    (work / "sub").mkdir()
    (work / "out").symlink_to(tmp_path)  # a link leading out
    monkeypatch.setattr(ws, "workdir", work)
    for escape in (tmp_path / "x.fp.json", "../x.fp.json", "sub/../../x.fp.json",
                   "out/x.fp.json", "/etc/x.fp.json"):
        with pytest.raises(WorkbenchError, match="inside the work folder"):
            ws.save_points(escape)
    assert not list(tmp_path.glob("*.fp.json"))
    assert ws.save_points("sub/ok.fp.json") == work / "sub" / "ok.fp.json"


def test_given_mesh_file_saves_next_to_itself(tmp_path, generic):
    from workbench.io import save_model

    mesh, _ = save_model(generic, tmp_path / "head.obj")
    w = Workspace(str(mesh), size=(64, 48), workdir=tmp_path)
    assert w.default_points_path() == (tmp_path / "head.fp.json").resolve()
    w.close()


def test_background_rig_build_queues_faps_and_the_later_request_wins(ws, monkeypatch):
    import workbench.animation.rig

    built = []
    real = workbench.animation.rig.build_rig
    monkeypatch.setattr(workbench.animation.rig, "build_rig",
                        lambda model, **kw: built.append(model.name) or real(model, **kw))
    ws.load_model("generic-b")
    job_b = ws.rig_job()
    assert job_b is not None and ws.rig_building
    with pytest.raises(RigNotReady):
        ws.set_faps({3: 200.0})
    ws.reset_faps()  # the neutral face needs no rig
    ws.set_plugin("sibson-weights")
    ws.draw()
    assert ws.layer is None  # no plugin runs while the rig is out (it would build it here)
    ws.load_model("generic-a")  # a later request, before B's build ran
    job_a = ws.rig_job()
    built_b = job_b()  # starts after A replaced B: builds nothing
    assert built == [] and ws.rig_done(built_b) is False and ws.rig_building
    assert ws.rig_done(job_a()) is True and ws.rig_ready and not ws.rig_building
    assert built == ["generic-a"]
    ws.set_faps({3: 200.0})
    ws.draw()
    assert ws.layer is not None
    ws.set_plugin(None)
    ws.reset_faps()
