"""Level of detail for interactive pictures (``workbench.view.lod``).

Oracles: a brute-force walk over each point's triangles for the colour edges; for the
decimation, the surface it must stay on (a sphere: every point and every triangle's centre
close to it, every triangle facing out), the mesh's own boundary (a disc: the coarse
mesh's boundary edges are exactly the input's, so no crack opened at the kept triangles'
rim either), and the triangles it must keep verbatim; for the twins, the full mesh's
arrays at the kept points, and the pictures: an interactive picture of generic-b drawn
with the twins against the same picture drawn from the full meshes.
"""

from __future__ import annotations

import collections

import numpy as np
import pyvista as pv

from workbench.view import lod, render
from workbench.view.textures import set_part_points


def _triangles(mesh: pv.PolyData) -> np.ndarray:
    return np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]


def _sphere(n: int = 64) -> tuple[np.ndarray, np.ndarray]:
    s = pv.Sphere(radius=1.0, theta_resolution=n, phi_resolution=n).triangulate().clean()
    return np.asarray(s.points, np.float64), _triangles(s)


def _boundary_edges(triangles: np.ndarray) -> set[tuple[int, int]]:
    count = collections.Counter(tuple(sorted(e)) for t in triangles.tolist()
                                for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])))
    return {e for e, c in count.items() if c == 1}


def test_colour_edges_are_the_triangles_touching_a_colour_jump():
    points, tris = _sphere(12)
    rng = np.random.default_rng(0)
    colours = np.where(rng.random((len(points), 1)) < 0.1, 0.9, 0.5) * np.ones((1, 3))
    colours += rng.normal(0, 0.005, colours.shape)  # noise below the step
    got = lod.colour_edges(tris, colours)
    # brute force: a point is marked when an edge of one of its triangles jumps
    marked = set()
    for t in tris.tolist():
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            if np.abs(colours[a] - colours[b]).max() > lod.COLOUR_STEP:
                marked |= {a, b}
    expected = np.array([bool(marked & set(t)) for t in tris.tolist()])
    assert got.any() and not got.all()
    np.testing.assert_array_equal(got, expected)


def test_a_mesh_within_the_budget_has_no_twin():
    points, tris = _sphere(12)
    assert lod.coarse_triangles(points, tris, budget=len(tris)) is None


def test_coarse_sphere_stays_on_the_sphere_facing_out_near_the_budget():
    points, tris = _sphere(96)  # 18 k triangles
    coarse = lod.coarse_triangles(points, tris, budget=3000)
    assert coarse is not None
    assert 0.6 * 3000 <= len(coarse) <= 1.4 * 3000, len(coarse)
    assert coarse.min() >= 0 and coarse.max() < len(points)
    corners = points[coarse]
    np.testing.assert_allclose(np.linalg.norm(corners, axis=2), 1.0, atol=1e-9)  # none moved
    centres = corners.mean(axis=1)
    assert np.linalg.norm(centres, axis=1).min() > 0.97  # chords of a fine enough surface
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert (np.einsum("ij,ij->i", normals, centres) > 0).all()  # wound as the input
    assert not _boundary_edges(coarse)  # still closed


def test_boundary_and_kept_triangles_survive_and_leave_no_crack():
    disc = pv.Disc(inner=0.0, outer=1.0, r_res=40, c_res=120).triangulate().clean()
    points, tris = np.asarray(disc.points, np.float64), _triangles(disc)
    centres = points[tris].mean(axis=1)
    keep = np.abs(centres[:, 0] - 0.3) < 0.08  # a band of detail across the disc
    coarse = lod.coarse_triangles(points, tris, keep, budget=len(tris) // 5)
    assert coarse is not None and len(coarse) < len(tris) // 2
    assert _boundary_edges(coarse) == _boundary_edges(tris)  # the rim, and no new holes
    kept = {tuple(t) for t in tris[keep].tolist()}
    assert kept <= {tuple(t) for t in coarse.tolist()}  # verbatim


def _plotted_mesh(pl: pv.Plotter, points: np.ndarray, tris: np.ndarray):
    mesh = pv.PolyData(points.copy(), np.hstack([np.full((len(tris), 1), 3), tris]).ravel())
    mesh.point_data["rgb"] = (np.random.default_rng(1).random((len(points), 3)) * 255).astype(
        np.uint8)
    mesh.point_data.active_scalars_name = "rgb"
    mesh.active_texture_coordinates = points[:, :2] * 0.5 + 0.5
    render.smooth_normals(mesh)
    actor = pl.add_mesh(mesh, scalars="rgb", rgb=True, smooth_shading=True)
    render._draw_natively(actor, mesh)
    return mesh, actor


def test_twins_carry_the_meshes_arrays_and_follow_them_when_drawn():
    points, tris = _sphere(64)
    pl = render.make_plotter((160, 120))
    try:
        mesh, actor = _plotted_mesh(pl, points, tris)
        coarse = lod.coarse_triangles(points, tris, budget=1500)
        view = lod.add_coarse_twins(pl, {"ball": mesh, "none": pv.Sphere()}, {"ball": coarse})
        assert len(view.twins) == 1
        twin = view.twins[0]
        for name in ("rgb", "Normals"):
            np.testing.assert_array_equal(twin.coarse.point_data[name],
                                          np.asarray(mesh.point_data[name])[twin.kept])
        np.testing.assert_array_equal(twin.coarse.active_texture_coordinates,
                                      np.asarray(mesh.active_texture_coordinates)[twin.kept])
        # the twin's triangles are the coarse ones, on the kept points
        np.testing.assert_array_equal(twin.kept[_triangles(twin.coarse)], coarse)
        assert not twin.coarse_actor.GetVisibility() and actor.GetVisibility()

        moved = points * np.array([1.3, 0.8, 1.0])
        set_part_points(mesh, moved)
        with view.drawn_coarse():
            assert twin.coarse_actor.GetVisibility() and not actor.GetVisibility()
            np.testing.assert_array_equal(twin.coarse.points, moved[twin.kept])
            np.testing.assert_array_equal(twin.coarse.point_data["Normals"],
                                          np.asarray(mesh.point_data["Normals"])[twin.kept])
            pl.render()
        assert not twin.coarse_actor.GetVisibility() and actor.GetVisibility()
        with view.drawn_coarse(on=False):
            assert actor.GetVisibility() and not twin.coarse_actor.GetVisibility()
    finally:
        pl.close()


def test_part_decimation_is_cached_per_part():
    from workbench.datasets import resolve_model
    from workbench.view.textures import part_points

    skin = resolve_model("generic-b").skin
    mesh = render.part_to_polydata(skin)
    first = lod.part_coarse_triangles(skin, mesh, part_points(mesh, skin.vertices))
    again = lod.part_coarse_triangles(skin, mesh, part_points(mesh, skin.vertices))
    assert first is again and first is not None
    assert len(first) < 0.6 * len(skin.faces)


def test_interactive_picture_with_twins_is_close_to_the_full_one():
    """generic-b at half the page's view size, frame 60 of a lively pose: the picture drawn
    with the twins differs from the full meshes' by under two grey levels on average, and
    the twins are drawn (the pictures are not the same)."""
    from workbench.app.workspace import Workspace
    from workbench.view.render import window_pixels

    ws = Workspace("generic-b", size=(310, 270))
    try:
        ws.set_faps({3: 400.0, 12: 150.0, 13: 150.0, 31: 100.0, 32: 100.0})
        ws.draw()
        rw = ws.plotter.render_window
        rw.Render()
        full = window_pixels(rw).astype(float)
        with ws.drawn_coarse():
            rw.Render()
        coarse = window_pixels(rw).astype(float)
        diff = np.abs(coarse - full)[:, :, :3]
        assert 0.0 < diff.mean() < 2.0, diff.mean()
        ws.set_plugin("influence-regions")  # a plugin's layer is drawn as it is
        ws.draw()
        rw = ws.plotter.render_window
        rw.Render()
        layer = window_pixels(rw)
        with ws.drawn_coarse():
            rw.Render()
        np.testing.assert_array_equal(window_pixels(rw), layer)
    finally:
        ws.close()
