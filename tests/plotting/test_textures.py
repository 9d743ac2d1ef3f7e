"""Texture images drawn on parts (issue 14.5): orientation on a hand-made checker, song's
textured render against the untextured one and a baseline."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.model import FaceModel, FeaturePoint, Part
from workbench.view import render
from workbench.view.textures import VERTEX_INDEX, set_part_points, textured_polydata

SIZE = (400, 400)


def _checker_quad(tmp_path) -> FaceModel:
    """A unit square facing +z, textured with a 2x2 image: red top-left, green top-right,
    blue bottom-left, white bottom-right (top row first, as image files store them)."""
    from PIL import Image

    img = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], np.uint8)
    path = tmp_path / "checker.png"
    Image.fromarray(img).resize((64, 64), Image.NEAREST).save(path)
    V = np.array([[-1.0, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0.0, 0], [1, 0], [1, 1], [0, 1]])  # v up: (0, 1) is the image's top
    part = Part("quad", V, F, role="skin", texcoords=uv[F], texture=str(path))
    return FaceModel([part], [FeaturePoint("7.1", position=(0.0, 0.0, -1.0))], name="quad")


def _shot(model: FaceModel, textures: bool) -> np.ndarray:
    pl = render.make_plotter((200, 200))
    try:
        render.add_model(pl, model, textures=textures)
        pl.camera_position = [(0, 0, 6), (0, 0, 0), (0, 1, 0)]
        return render.snapshot(pl)
    finally:
        pl.close()


def test_image_lands_the_right_way_up(tmp_path):
    img = _shot(_checker_quad(tmp_path), True).astype(float)
    q = {"top-left": img[70, 70], "top-right": img[70, 130],
         "bottom-left": img[130, 70], "bottom-right": img[130, 130]}
    assert q["top-left"][0] > 2 * max(q["top-left"][1:])
    assert q["top-right"][1] > 2 * max(q["top-right"][[0, 2]])
    assert q["bottom-left"][2] > 2 * max(q["bottom-left"][:2])
    assert min(q["bottom-right"]) > 0.8 * max(q["bottom-right"])
    plain = _shot(_checker_quad(tmp_path), False).astype(float)
    assert np.abs(plain[70, 70] - plain[130, 130]).max() < 3  # untextured: one colour


def test_seams_split_points_and_poses_follow():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    F = np.array([[0, 1, 2], [1, 3, 2]])
    tc = np.array([[[0, 0], [1, 0], [0, 1]], [[0.5, 0], [1, 1], [0, 1]]])  # vertex 1 on a seam
    part = Part("p", V, F, texcoords=tc, texture="x.png")
    mesh = textured_polydata(part)
    vid = np.asarray(mesh.field_data[VERTEX_INDEX])
    assert mesh.n_points == 5 and sorted(vid.tolist()) == [0, 1, 1, 2, 3]
    np.testing.assert_array_equal(mesh.points, V[vid])
    set_part_points(mesh, V + 2.0)
    np.testing.assert_array_equal(mesh.points, V[vid] + 2.0)


def _pixel(pl, p) -> tuple[int, int]:
    r = pl.renderer
    r.SetWorldPoint(*p, 1.0)
    r.WorldToDisplay()
    x, y, _ = r.GetDisplayPoint()
    return int(round(SIZE[1] - y)), int(round(x))


def test_song_textured_differs_in_eyes_and_skin_and_matches_baseline(third_party,
                                                                     image_regression):
    from workbench.io import load_model

    m = load_model(third_party("crystal_ttvs", "song.WRL"), third_party("crystal_ttvs",
                                                                         "song.fdp"))
    shots, where = {}, {}
    for textured in (False, True):
        pl = render.make_plotter(SIZE)
        try:
            render.add_model(pl, m, textures=textured)
            render.set_view(pl, m, "front")
            pl.render()
            where = {k: _pixel(pl, m.position(k)) for k in ("3.5", "5.1")}
            shots[textured] = render.snapshot(pl).astype(float)
        finally:
            pl.close()
    diff = np.abs(shots[True] - shots[False]).mean(axis=2)
    # untextured, the renders are identical pixel for pixel (0): the pupil turns from
    # grey to a dark iris, the cheek from the material's flat colour to the skin map
    least = {"3.5": 40.0, "5.1": 3.0}
    for k, (r, c) in where.items():
        patch = diff[r - 3:r + 4, c - 3:c + 4]
        assert patch.mean() > least[k], (k, patch.mean())
    image_regression("textures-song-front", shots[True].astype(np.uint8))


@pytest.mark.parametrize("name", ["generic-a"])
def test_untextured_models_render_as_before(name):
    from workbench.datasets import resolve_model

    m = resolve_model(name)
    a = render.model_image(m, (160, 120), textures=True)
    b = render.model_image(m, (160, 120), textures=False)
    np.testing.assert_array_equal(a, b)


def test_plugins_draw_textured_parts_when_the_session_asks(tmp_path):
    # accessory_meshes (the parts a plugin draws plainly) on the checker model's textured
    # "eye": with textures the layer carries the image, and the picture shows its colours
    from workbench.view.session import Session
    from workbench.view.toolkit import accessory_meshes

    quad = _checker_quad(tmp_path).parts["quad"]
    eye = Part("eye", quad.vertices, quad.faces, role="eyeball_l", texcoords=quad.texcoords,
               texture=quad.texture)
    skin = Part("skin", quad.vertices - [0, 0, 1], quad.faces, role="skin")
    model = FaceModel([skin, eye], [FeaturePoint("7.1", position=(0.0, 0.0, -2.0))], name="m")
    plain, = accessory_meshes(model)
    textured, = accessory_meshes(model, textures=True)
    assert plain.texture is None and textured.texture is not None
    assert Session((model,), textures=True).textures

    def picture(lm):
        from workbench.view.plugin import Layer

        pl = render.make_plotter((200, 200))
        try:
            render.add_layer(pl, Layer("t", [lm]))
            pl.camera_position = [(0, 0, 6), (0, 0, 0), (0, 1, 0)]
            return render.snapshot(pl).astype(float)
        finally:
            pl.close()

    img, flat = picture(textured), picture(plain)
    assert img[70, 70][0] > 2 * max(img[70, 70][1:])  # the red quarter, top left
    assert img[130, 70][2] > 2 * max(img[130, 70][:2])  # blue, bottom left
    assert np.abs(flat[70, 70] - flat[130, 130]).max() < 3  # plain: one colour
