"""The photo calibration panel's state, without a browser.

Oracles: photos of generic-b rendered with their exact cameras
(``render_photo``): calibrating generic-a from them puts generic-b's feature
points back within 1e-9 of the face size (the tolerance ``workbench.prepare.photos``
documents for sidecars with cameras); the camera formulas of
``workbench.prepare.photos`` for the effect of a drag on a target (analytic); the
identity for untouched default points (they are the model's own projection,
so the fitted cameras reproduce the model); the rendered photo's pixels for
the drawn outline; a brute-force edge loop for the silhouette edges.
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.app.photocal import (
    PhotoCalibration,
    check_output_dir,
    default_camera,
    facing_points,
    outline_path,
    read_image,
    silhouette_edges,
)
from workbench.datasets import resolve_model
from workbench.errors import ParseError, WorkbenchError
from workbench.model import fp_sort_key
from workbench.prepare.photos import read_photo_points, write_photo_points
from workbench.view.photoshoot import render_photo

SIZE = (480, 480)


@pytest.fixture(scope="module")
def models():
    return resolve_model("generic-a"), resolve_model("generic-b")


@pytest.fixture(scope="module")
def photos(models, tmp_path_factory):
    """generic-b's front and side photos and sidecars: {view: (png bytes, json bytes)}."""
    d = tmp_path_factory.mktemp("photos")
    out = {}
    for view in ("front", "side"):
        pp = render_photo(models[1], view, d / f"{view}.png", size=SIZE)
        write_photo_points(pp, d / f"{view}.json")
        out[view] = ((d / f"{view}.png").read_bytes(), (d / f"{view}.json").read_bytes())
    return out


def _loaded(photos, model, sidecars=True) -> PhotoCalibration:
    pc = PhotoCalibration()
    for view, (png, js) in photos.items():
        pc.load_photo(view, f"{view}.png", png, model,
                      sidecar=(f"{view}.json", js) if sidecars else None)
    return pc


def test_calibration_from_generic_b_photos_recovers_its_points(models, photos, tmp_path):
    a, b = models
    pc = _loaded(photos, a)
    assert pc.photos["front"].sidecar == "front.json"
    assert pc.overlay_camera("front", a)[1] == "sidecar"
    result = pc.calibrate(a)
    both = [i for i, s in result.photo_report.source.items() if s == "front+side"]
    assert len(both) >= 20
    for i in both:
        np.testing.assert_allclose(result.model.position(i), b.position(i),
                                   atol=1e-9 * b.size, err_msg=i)
    summary = result.summary()
    assert summary["max_relative_residual"] < 1e-9
    assert summary["max_relative_y_disagreement"] < 1e-9
    assert summary["flipped_faces"] == 0 and summary["sources"]["front+side"] == len(both)
    # the page draws the calibrated model with the calibration's cameras: its feature
    # points project onto the 2D points
    over = pc.overlay("front", a)
    assert [p["id"] for p in over["points"]] == sorted(pc.photos["front"].points,
                                                       key=fp_sort_key)
    assert over["calibrated"] and over["calibrated"] != over["outline"]
    for view in ("front", "side"):
        cam = result.photo_report.cameras[view]
        for i in both:
            if i in pc.photos[view].points:
                np.testing.assert_allclose(cam.project(result.model.position(i))[0],
                                           pc.photos[view].points[i], atol=1e-6)

    # Save: the model, the photos and sidecars that read back, the report
    (tmp_path / "out").mkdir()
    written = pc.save(tmp_path / "out")
    names = sorted(p.name for p in written)
    assert names == sorted(["generic-a-photocal.wrl", "generic-a-photocal.fp.json",
                            "generic-a-photocal-front.png", "generic-a-photocal-front.json",
                            "generic-a-photocal-side.png", "generic-a-photocal-side.json",
                            "generic-a-photocal-report.json"])
    from workbench.io import load_model

    back = load_model(tmp_path / "out" / "generic-a-photocal.wrl")
    for i in both:
        np.testing.assert_allclose(back.position(i), b.position(i), atol=1e-6 * b.size)
    side = read_photo_points(tmp_path / "out" / "generic-a-photocal-side.json")
    assert side.image == "generic-a-photocal-side.png"
    assert side.points == pc.photos["side"].points and side.camera == pc.photos["side"].camera
    assert (tmp_path / "out" / side.image).read_bytes() == photos["side"][0]
    report = json.loads((tmp_path / "out" / "generic-a-photocal-report.json").read_text())
    assert report["photos"]["max_y_disagreement"] < 1e-9 * b.size


def _path_points(d: str) -> np.ndarray:
    nums = d.replace("M", " ").replace("L", " ").split()
    return np.array(nums, dtype=float).reshape(-1, 2)


@pytest.mark.parametrize("view", ["front", "side"])
def test_outline_matches_the_rendered_photo(models, photos, view):
    """The drawn outline's extent is the photographed face's (non-white pixels, 1.5 px)."""
    b = models[1]
    cam = read_photo_points_bytes(photos[view][1]).camera
    uv = _path_points(outline_path(b, cam))
    img = _png_array(photos[view][0])
    ys, xs = np.nonzero((img < 250).any(axis=2))
    assert abs(xs.min() - uv[:, 0].min()) < 1.5 and abs(xs.max() - uv[:, 0].max()) < 1.5
    assert abs(ys.min() - uv[:, 1].min()) < 1.5 and abs(ys.max() - uv[:, 1].max()) < 1.5


def read_photo_points_bytes(data: bytes):
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "p.json"
        p.write_bytes(data)
        return read_photo_points(p)


def _png_array(data: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def test_default_points_are_the_model_projected_and_calibrate_to_itself(models, photos):
    """Without sidecars the points are the model's facing points under the camera that fits
    its bounding box (80 % of the image, centred); calibrating from them untouched gives the
    model back (the cameras fitted to the prior reproduce it)."""
    a = models[0]
    pc = _loaded(photos, a, sidecars=False)
    for view in ("front", "side"):
        photo = pc.photos[view]
        assert photo.sidecar is None and photo.camera is None
        assert list(photo.points) == facing_points(a, view)
        cam = default_camera(a, view, SIZE)
        V = np.vstack([p.vertices for p in a.parts.values()])
        lo, hi = a.bounds
        box = cam.project(np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                                    for z in (lo[2], hi[2])]))
        extent = box.max(0) - box.min(0)
        assert max(extent / np.array(SIZE)) == pytest.approx(0.8)
        np.testing.assert_allclose((box.max(0) + box.min(0)) / 2, np.array(SIZE) / 2)
        assert (cam.project(V) >= 0).all() and (cam.project(V) <= SIZE[0]).all()
        for i, uv in photo.points.items():
            np.testing.assert_allclose(uv, cam.project(a.position(i))[0], atol=1e-9)
        assert pc.overlay(view, a)["max_misfit"] < 1e-6
    result = pc.calibrate(a)
    assert result.report.similarity.scale == pytest.approx(1.0, abs=1e-9)
    for i in a.feature_points:
        np.testing.assert_allclose(result.model.position(i), a.position(i), atol=1e-9 * a.size)


@pytest.fixture(scope="module")
def with_sidecars(models, photos):
    return _loaded(photos, models[0])


def _copy(pc: PhotoCalibration) -> PhotoCalibration:
    new = PhotoCalibration()
    new.photos = {v: dataclasses.replace(p, points=dict(p.points)) for v, p in pc.photos.items()}
    return new


@settings(max_examples=20, deadline=None)
@given(du=st.floats(-40, 40), dv=st.floats(-40, 40))
def test_dragging_a_point_moves_its_target(models, with_sidecars, du, dv):
    """With the cameras of the sidecars: a front drag of (du, dv) px moves the target of a
    point both views see by du / s in x and -dv / (2 s) in y (y is the mean of the two
    views); a side drag of du moves it by -du / s in z. The other front+side targets stay."""
    a = models[0]
    pc = _copy(with_sidecars)
    before, rep = pc.targets(a)
    fp = min((i for i, src in rep.source.items() if src == "front+side"), key=fp_sort_key)
    u, v = pc.photos["front"].points[fp]
    assert pc.move_point("front", fp, u + du, v + dv) == (u + du, v + dv)
    after, _ = pc.targets(a)
    s = pc.photos["front"].camera.scale
    np.testing.assert_allclose(after[fp] - before[fp], [du / s, -dv / (2 * s), 0.0],
                               atol=1e-9 * a.size)
    us, vs = pc.photos["side"].points[fp]
    pc.move_point("side", fp, us + du, vs)
    moved, _ = pc.targets(a)
    ss = pc.photos["side"].camera.scale
    assert moved[fp][2] - after[fp][2] == pytest.approx(-du / ss, abs=1e-9 * a.size)
    for i, src in rep.source.items():
        if src == "front+side" and i != fp:
            np.testing.assert_allclose(moved[i], before[i], atol=1e-12 * a.size)
    assert with_sidecars.photos["front"].points[fp] == (u, v)  # the copy was dragged


def test_drag_is_kept_inside_the_image_and_marks_the_calibration_stale(models, with_sidecars):
    a = models[0]
    pc = _copy(with_sidecars)
    pc.calibrate(a)
    assert not pc.stale
    assert pc.move_point("side", "9.1", -50, 1e6) == (0.0, float(SIZE[1]))
    assert pc.stale
    with pytest.raises(WorkbenchError, match="calibrate again"):
        pc.save("unused")
    pc.calibrate(a)
    assert not pc.stale


def test_jpeg_photos_are_accepted(models, photos):
    from PIL import Image

    buf = io.BytesIO()
    Image.open(io.BytesIO(photos["front"][0])).convert("RGB").save(buf, "JPEG", quality=90)
    assert read_image("f.jpg", buf.getvalue()) == ("JPEG", SIZE)
    pc = PhotoCalibration()
    photo = pc.load_photo("front", "f.jpg", buf.getvalue(), models[0],
                          sidecar=("front.json", photos["front"][1]))
    assert photo.format == "JPEG" and photo.extension == "jpg"


def test_bad_photos_and_sidecars_give_clear_messages(models, photos):
    from PIL import Image

    a = models[0]
    pc = PhotoCalibration()
    gif = io.BytesIO()
    Image.new("RGB", (8, 8)).save(gif, "GIF")
    bad_photos = {
        b"": "front.png: the uploaded photo is empty",
        b"certainly not an image": "front.png: not a readable PNG or JPEG",
        photos["front"][0][:200]: "front.png: not a readable PNG or JPEG",  # truncated
        gif.getvalue(): "front.png: a GIF image; photos must be PNG or JPEG",
    }
    for data, message in bad_photos.items():
        with pytest.raises(WorkbenchError, match=message):
            pc.load_photo("front", "front.png", data, a)
    assert pc.photos == {}
    with pytest.raises(WorkbenchError, match="load the front photo before its points"):
        pc.load_sidecar("front", "front.json", photos["front"][1])
    pc.load_photo("front", "front.png", photos["front"][0], a)
    kept = dict(pc.photos["front"].points)
    with pytest.raises(ParseError, match=r"^front\.json:1: expected valid JSON"):
        pc.load_sidecar("front", "front.json", b"{")
    doc = json.loads(photos["front"][1])
    with pytest.raises(ParseError, match=r"front\.json: expected MPEG-4 feature-point ids"):
        pc.load_sidecar("front", "front.json",
                        json.dumps({**doc, "points": {"2.99": [1, 2]}}).encode())
    with pytest.raises(WorkbenchError, match="side.json: the points of a side photo, loaded "
                                             "for the front photo"):
        pc.load_sidecar("front", "side.json", photos["side"][1])
    with pytest.raises(WorkbenchError, match=r"small.json: points for a 10x10 image, but "
                                             r"front.png is 480x480"):
        pc.load_sidecar("front", "small.json", json.dumps({**doc, "size": [10, 10]}).encode())
    assert pc.photos["front"].points == kept and pc.photos["front"].sidecar is None
    with pytest.raises(WorkbenchError, match="has no point 2.99"):
        pc.move_point("front", "2.99", 1, 1)
    with pytest.raises(WorkbenchError, match="must be finite"):
        pc.move_point("front", "9.3", float("nan"), 1)
    with pytest.raises(WorkbenchError, match="a front or a side view, not 'top'"):
        pc.load_photo("top", "x.png", photos["front"][0], a)
    with pytest.raises(WorkbenchError, match="load the side photo first"):
        pc.calibrate(a)
    with pytest.raises(WorkbenchError, match="nothing to save"):
        pc.save("unused")
    assert pc.photos["front"].points == kept


def _brute_silhouette(V, F, direction):
    faces_of: dict[tuple[int, int], list[int]] = {}
    for k, f in enumerate(F):
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            faces_of.setdefault((min(a, b), max(a, b)), []).append(k)
    out = set()
    for e, fs in faces_of.items():
        facing = [float(np.dot(np.cross(V[F[k][1]] - V[F[k][0]], V[F[k][2]] - V[F[k][0]]),
                               direction)) > 0 for k in fs]
        if len(fs) == 1 or (any(facing) and not all(facing)):
            out.add(e)
    return out


@settings(max_examples=15, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda d: np.linalg.norm(d) > 0.1), st.booleans())
def test_silhouette_edges_are_the_brute_force_ones(direction, open_mesh):
    import pyvista as pv

    mesh = pv.Sphere(theta_resolution=14, phi_resolution=9).triangulate()
    if open_mesh:  # a cap removed: its boundary is part of the outline
        mesh = mesh.extract_cells(np.flatnonzero(mesh.cell_centers().points[:, 2] < 0.3))
        mesh = mesh.extract_surface(algorithm="dataset_surface").triangulate()
    V = np.asarray(mesh.points, dtype=float)
    F = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    got = {tuple(e) for e in silhouette_edges(V, F, np.array(direction)).tolist()}
    assert got == _brute_silhouette(V, F, np.array(direction))
    if not open_mesh:  # a sphere's outline is its great circle across the view
        d = np.array(direction) / np.linalg.norm(direction)
        E = np.array(sorted(got))
        assert np.abs(V[E.reshape(-1)] @ d).max() < 0.25


@settings(max_examples=15, deadline=None)
@given(du=st.floats(-30, 30), dv=st.floats(-30, 30))
def test_deleting_and_adding_a_point_moves_its_target(models, with_sidecars, du, dv):
    """Deleting a front point takes the front view out of its target (the other front+side
    targets stay exactly); adding it back at its pixel gives the target back; adding it
    (du, dv) px away moves the target as a drag does (du / s in x, -dv / (2 s) in y)."""
    a = models[0]
    pc = _copy(with_sidecars)
    before, rep = pc.targets(a)
    fp = min((i for i, src in rep.source.items() if src == "front+side"), key=fp_sort_key)
    u, v = pc.photos["front"].points[fp]
    pc.delete_point("front", fp)
    assert fp not in pc.photos["front"].points
    assert fp in pc.overlay("front", a)["addable"]
    gone, rep_gone = pc.targets(a)
    assert rep_gone.source.get(fp) != "front+side"
    for i, src in rep.source.items():
        if src == "front+side" and i != fp:
            np.testing.assert_allclose(gone[i], before[i], atol=1e-12 * a.size)
    assert pc.add_point("front", fp, u, v, a) == (u, v)
    back, rep_back = pc.targets(a)
    assert rep_back.source[fp] == "front+side"
    np.testing.assert_allclose(back[fp], before[fp], atol=1e-12 * a.size)
    pc.delete_point("front", fp)
    pc.add_point("front", fp, u + du, v + dv, a)
    moved, _ = pc.targets(a)
    s = pc.photos["front"].camera.scale
    np.testing.assert_allclose(moved[fp] - before[fp], [du / s, -dv / (2 * s), 0.0],
                               atol=1e-9 * a.size)


def test_a_point_the_default_start_lacks_can_be_added_and_calibrated(models, photos):
    a = models[0]
    pc = _loaded(photos, a, sidecars=False)
    front = pc.photos["front"]
    addable = pc.overlay("front", a)["addable"]
    assert addable == sorted(set(a.feature_points) - set(front.points), key=fp_sort_key)
    assert addable  # the default front start lacks the points that face away
    fp = addable[0]
    w, h = front.size
    assert pc.add_point("front", fp, w + 10, -5, a) == (float(w), 0.0)  # kept on the photo
    assert fp not in pc.overlay("front", a)["addable"]
    assert {"id": fp, "u": float(w), "v": 0.0} in pc.overlay("front", a)["points"]
    # refusals name the point and leave the points as they were
    points = dict(front.points)
    with pytest.raises(WorkbenchError, match="already: drag it"):
        pc.add_point("front", fp, 1, 1, a)
    with pytest.raises(WorkbenchError, match=r"generic-a has no feature point '2\.99'"):
        pc.add_point("front", "2.99", 1, 1, a)
    with pytest.raises(WorkbenchError, match="must be finite"):
        pc.add_point("side", fp if fp not in pc.photos["side"].points else addable[-1],
                     float("nan"), 1, a)
    with pytest.raises(WorkbenchError, match="has no point 2.99"):
        pc.delete_point("front", "2.99")
    assert pc.photos["front"].points == points
    # the calibration takes the added point, and an edit after it makes it stale
    pc.calibrate(a)
    assert pc.result.photos["front"].points[fp] == (float(w), 0.0)
    assert not pc.stale
    pc.delete_point("front", fp)
    assert pc.stale


def test_save_refuses_a_missing_or_unwritable_directory_and_writes_nothing(
        models, with_sidecars, tmp_path, monkeypatch):
    pc = _copy(with_sidecars)
    pc.calibrate(models[0])
    missing = tmp_path / "missing"
    with pytest.raises(WorkbenchError, match="no such directory"):
        pc.save(missing)
    assert not missing.exists()
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    with pytest.raises(WorkbenchError, match="not a directory"):
        pc.save(a_file)
    with pytest.raises(WorkbenchError, match="give the directory"):
        check_output_dir("  ")
    if Path("/proc").is_dir():  # not writable, not even for root
        with pytest.raises(WorkbenchError, match="^/proc: cannot write there"):
            check_output_dir("/proc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]
    # a relative path is taken from the working directory
    (tmp_path / "out").mkdir()
    monkeypatch.chdir(tmp_path)
    assert check_output_dir("out") == tmp_path / "out"
    written = pc.save("out")
    assert all(p.parent == tmp_path / "out" for p in written) and len(written) == 7


@pytest.mark.parametrize("view", ["front", "side"])
def test_fit_to_landmarks_places_the_other_points(models, photos, view):
    """generic-b's photo loaded on generic-b without its sidecar: the points start from the
    default camera. Dragging only the landmarks onto their true pixels (the sidecar's, an
    exact orthographic projection) and fitting puts every other point on its true pixel."""
    from workbench.app.photocal import LANDMARKS

    b = models[1]
    truth = read_photo_points_bytes(photos[view][1]).points
    pc = PhotoCalibration()
    pc.load_photo(view, f"{view}.png", photos[view][0], b)
    photo = pc.photos[view]
    with pytest.raises(WorkbenchError, match="drag at least two points"):
        pc.fit_to_landmarks(view, b)
    for i in LANDMARKS[view]:
        pc.move_point(view, i, *truth[i])
    moved = pc.fit_to_landmarks(view, b)
    assert set(moved) == set(photo.points) - set(LANDMARKS[view])
    shared = [i for i in moved if i in truth]
    assert len(shared) > 20
    err = max(np.hypot(*np.subtract(photo.points[i], truth[i])) for i in shared)
    assert err < 1e-6 * SIZE[0]
    for i in LANDMARKS[view]:  # the placed points stay where they were put
        assert photo.points[i] == pytest.approx(truth[i])
