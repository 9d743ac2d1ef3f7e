"""Render the five pictures of ``docs/animation.md`` with the current rig.

- ``docs/img/animation-library.png``: visemes (PP, aa, ou, an aa/ou blend) and expressions
  (joy, sadness, anger, surprise) of the workbench's library posed on generic-b;
- ``animation-regions.png``: feature point 8.5 on generic-b — its edge distance (the rig's
  metric, up to the rig's depth), its natural-neighbour region, and its influence region
  coloured by the rig's weight (the ``influence-regions`` and ``sibson-weights`` plugins);
- ``animation-displacement.png``: the left mouth corner raised and stretched (FAPs 12/59 and
  6/53) on generic-b, neutral and posed, coloured by the displacement (the
  ``fap-displacement`` plugin);
- ``animation-models.png``: one frame (jaw open, lips apart, eyelids half closed, eyes and
  head turned) on generic-a and generic-b;
- ``animation-corners.png``: close-ups of the mouth on generic-b for the corner frame above,
  the library's joy and viseme ou, with the number of skin triangles each turns over.

Everything comes from the datasets shipped with the repository (no ``../shared``).
Run from the repository:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow .venv/bin/python docs/make_animation_figures.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.animation.fap import VisemeParam, frame_from_values
from workbench.api import Workbench
from workbench.datasets import resolve_model
from workbench.geometry.topology import flipped_faces_against
from workbench.mpeg4 import library
from workbench.view import render
from workbench.view.plugin import load_plugin, run_plugin
from workbench.view.session import Session

HERE = Path(__file__).resolve().parent
IMG = HERE / "img"

#: Grey of the skin outside a region, or where nothing moves.
GREY = (0.8, 0.8, 0.78)
#: Colour of the natural-neighbour region (the workbench's first category colour).
REGION_BLUE = render.CATEGORY_COLORS[1]
#: The feature point's marker (the red of ``render.add_feature_point_labels``, larger).
MARKER = (0.85, 0.1, 0.1)

#: The library panels: (title, frame). Single shapes straight from the library's
#: low-level values; the blend through FAP 1 (``viseme_blend`` 31 of 63: about half aa).
LIBRARY = [
    ("viseme PP", frame_from_values(library.viseme_faps("PP"))),
    ("viseme aa", frame_from_values(library.viseme_faps("aa"))),
    ("viseme ou", frame_from_values(library.viseme_faps("ou"))),
    ("aa/ou blend 31", frame_from_values({}, viseme=VisemeParam(10, 14, blend=31))),
    ("joy", frame_from_values(library.expression_faps("joy"))),
    ("sadness", frame_from_values(library.expression_faps("sadness"))),
    ("anger", frame_from_values(library.expression_faps("anger"))),
    ("surprise", frame_from_values(library.expression_faps("surprise"))),
]

#: The left mouth corner up (FAPs 12 inner, 59 outer; MNS) and out (6, 53; MW).
RAISE, STRETCH = 300, 150
CORNER = {12: RAISE, 59: RAISE, 6: STRETCH, 53: STRETCH}

#: One frame for both generic faces, FAPU (AU = 1e-5 rad for the angles). The outer lip
#: contour follows the inner one by the lip-pair rule (section 1 of animation.md).
MODELS_FRAME = {
    "open_jaw": 400,  # MNS: the chin down
    "lower_t_midlip": -120, "lower_t_lip_lm": -90, "lower_t_lip_rm": -90,  # upper lip up
    "raise_b_midlip": -420, "raise_b_lip_lm": -360, "raise_b_lip_rm": -360,  # lower lip down
    "close_t_l_eyelid": 512, "close_t_r_eyelid": 512,  # IRISD: upper lids half way down
    "yaw_l_eyeball": 30000, "yaw_r_eyeball": 30000,  # gaze 0.3 rad further to the left
    "head_yaw": 25000, "head_pitch": 6000,  # head turned 0.25 rad to its left, slightly down
}


def look_at(pl, centre, height: float, azimuth: float = 0.0, elevation: float = 0.0) -> None:
    """Point the current subplot's camera at ``centre`` (model units) so that ``height``
    model units fill the picture's height at that depth; ``azimuth`` (towards +x, the
    face's left) and ``elevation`` in degrees from the front view, +y up."""
    az, el = np.radians(azimuth), np.radians(elevation)
    direction = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    distance = height / 2 / np.tan(np.radians(render.VIEW_ANGLE_DEG) / 2)
    centre = np.asarray(centre, dtype=np.float64)
    pl.camera.focal_point = tuple(centre)
    pl.camera.position = tuple(centre + distance * direction)
    pl.camera.up = (0.0, 1.0, 0.0)
    pl.camera.view_angle = render.VIEW_ANGLE_DEG
    pl.camera.clipping_range = (0.05 * distance, 10.0 * distance)


def bar(title: str, below: str | None = None, above: str | None = None) -> dict:
    """Scalar-bar settings: horizontal, under the face, black text, the two ends labelled (a
    middle label would sit under the title); ``below`` / ``above``
    label the grey swatch of the values under / over the range (skin outside a region)."""
    swatch = {k: v for k, v in (("below_label", below), ("above_label", above)) if v}
    return dict(title=title, color="black", vertical=False, position_x=0.15, position_y=0.07,
                width=0.7, height=0.11, title_font_size=16, label_font_size=14, n_labels=2,
                fmt="%.3g", **swatch)


def library_figure(wb: Workbench) -> Path:
    """4 x 2 panels: the library's visemes (top) and expressions (bottom) on generic-b."""
    model, rig = wb.session.model, wb.session.rig()
    centre = (0.0, 4.0, model.position("9.3")[2] - 20.0)
    cols = 4
    pl = render.make_plotter((450 * cols, 500 * 2), shape=(2, cols))
    try:
        for k, (title, frame) in enumerate(LIBRARY):
            pl.subplot(*divmod(k, cols))
            render.add_model(pl, model, vertices=rig.pose(frame))
            look_at(pl, centre, 148.0)
            pl.add_text(title, position="upper_left", font_size=12, color="black")
        return render.write_png(render.snapshot(pl), IMG / "animation-library.png")
    finally:
        pl.close()


def regions_figure(wb: Workbench) -> Path:
    """Three panels for 8.5 on generic-b: edge distance, natural neighbours, rig weight."""
    fp = "8.5"
    model = wb.session.model
    regions = wb.layer("influence-regions", fp=fp)
    data = regions.meshes[0].dataset.field_data
    distance = np.asarray(data["surface distance"], dtype=np.float64)
    depth = wb.session.rig().extents[fp][0]
    natural = np.asarray(data["natural-neighbour region"]).astype(bool)
    influence = np.asarray(data["influence region"]).astype(bool)
    weight = np.asarray(wb.layer("sibson-weights", fp=fp).meshes[0].dataset
                        .point_data[f"weight of {fp}"])
    unit = model.units
    # Outside a region the scalar is below the colour range and drawn grey: the colour
    # changes where the interpolated value crosses the range, half-way along the edges
    # from a vertex in the region to one outside (NaN would grey every triangle touching
    # an outside vertex, and a single feature-point vertex would show as a hole).
    panels = [
        (f"edge distance from {fp} (< {depth:.3g} {unit}, the rig's depth)",
         np.where(distance < depth, distance, 2.0 * depth),
         dict(cmap="plasma", clim=(0.0, depth), above_color=GREY,
              scalar_bar_args=bar(unit, above="beyond"))),
        (f"natural-neighbour region of {fp} ({int(natural.sum())} vertices)",
         np.where(natural, 1.0, -1.0),
         dict(cmap=[REGION_BLUE], clim=(0.0, 1.0), below_color=GREY, show_scalar_bar=False)),
        (f"weight of {fp} in its influence region ({int(influence.sum())} vertices)",
         np.where(influence, weight, -1.0),
         dict(cmap="viridis", clim=(0.0, 1.0), below_color=GREY,
              scalar_bar_args=bar("weight", below="outside"))),
    ]
    p = model.position(fp)
    centre = (0.5 * p[0], p[1] - 4.0, p[2])
    pl = render.make_plotter((600 * len(panels), 640), shape=(1, len(panels)))
    try:
        for c, (title, scalars, kw) in enumerate(panels):
            pl.subplot(0, c)
            render.add_model(pl, model, skin_scalars=scalars, **kw)
            pl.add_points(p[None], color=MARKER, point_size=14, render_points_as_spheres=True)
            look_at(pl, centre, 95.0)
            pl.add_text(title, position="upper_left", font_size=10, color="black")
        return render.write_png(render.snapshot(pl), IMG / "animation-regions.png")
    finally:
        pl.close()


def displacement_figure(wb: Workbench) -> Path:
    """Neutral mouth | the left corner raised and stretched, coloured by displacement."""
    session: Session = wb.session.replace(frame=frame_from_values(CORNER))  # same rig
    model = session.model
    layer = run_plugin(load_plugin("fap-displacement"), session, use_session_frame=True)
    magnitude = np.asarray(layer.meshes[0].dataset.point_data["magnitude"])
    # Vertices outside every moving point's region keep their position exactly; the
    # tolerance only absorbs rounding.
    moved = magnitude > 1e-9 * model.size
    top = float(magnitude.max())
    posed = session.pose()
    print(f"  corner: {int(moved.sum())} skin vertices move, at most {top:.2f} {model.units}")
    for row in layer.table:
        if row["fp"] in ("2.4", "8.3"):
            print(f"  {row['fp']} moves by ({row['dx']:.2f}, {row['dy']:.2f}, {row['dz']:.2f}) "
                  f"{model.units}")
    # The whole moving region: from the midline to the cheek, the nose to the chin.
    centre = (22.0, -25.0, model.position("8.3")[2])
    pl = render.make_plotter((1400, 680), shape=(1, 2))
    try:
        pl.subplot(0, 0)
        render.add_model(pl, model)
        look_at(pl, centre, 88.0)
        pl.add_text("neutral", position="upper_left", font_size=12, color="black")
        pl.subplot(0, 1)
        render.add_model(pl, model, vertices=posed, skin_scalars=np.where(moved, magnitude,
                                                                          -top),
                         cmap="viridis", clim=(0.0, top), below_color=GREY,
                         scalar_bar_args=bar(f"displacement ({model.units})", below="still"))
        look_at(pl, centre, 88.0)
        pl.add_text(f"FAPs 12, 59 = {RAISE} (MNS), 6, 53 = {STRETCH} (MW): left corner up "
                    "and out",
                    position="upper_left", font_size=10, color="black")
        return render.write_png(render.snapshot(pl), IMG / "animation-displacement.png")
    finally:
        pl.close()


def models_figure(wb: Workbench) -> Path:
    """One frame on generic-a and generic-b, the same camera on both."""
    coarse = resolve_model("generic-a")
    # generic-b's rig, already built, is kept by the new session (Session.replace).
    session = wb.session.replace(models=(coarse, wb.session.model),
                                 frame=frame_from_values(MODELS_FRAME))
    pl = render.make_plotter((700 * 2, 700), shape=(1, 2))
    try:
        for c, model in enumerate(session.models):
            pl.subplot(0, c)
            render.add_model(pl, model, vertices=session.pose(c))
            look_at(pl, (0.0, 8.0, 60.0), 205.0)
            pl.add_text(f"{model.name}: {len(model.skin.vertices)} skin vertices",
                        position="lower_left", font_size=12, color="black")
        return render.write_png(render.snapshot(pl), IMG / "animation-models.png")
    finally:
        pl.close()


def corners_figure(wb: Workbench) -> Path:
    """Close-ups of the mouth on generic-b: the left corner raised and stretched, joy, ou."""
    model, rig = wb.session.model, wb.session.rig()
    skin = model.skin
    panels = [(f"left corner up and out (12, 59 = {RAISE}; 6, 53 = {STRETCH})",
               frame_from_values(CORNER)),
              ("joy", frame_from_values(library.expression_faps("joy"))),
              ("viseme ou", frame_from_values(library.viseme_faps("ou")))]
    pl = render.make_plotter((560 * len(panels), 460), shape=(1, len(panels)))
    try:
        for c, (title, frame) in enumerate(panels):
            posed = rig.pose(frame)
            flipped = len(flipped_faces_against(skin.vertices, posed[skin.name], skin.faces))
            print(f"  {title}: {flipped} skin triangles turned over")
            pl.subplot(0, c)
            render.add_model(pl, model, vertices=posed)
            look_at(pl, (12.0, -22.0, model.position("8.3")[2]), 55.0)
            pl.add_text(f"{title}\n{flipped} triangles turned over", position="upper_left",
                        font_size=10, color="black")
        return render.write_png(render.snapshot(pl), IMG / "animation-corners.png")
    finally:
        pl.close()


def main() -> None:
    wb = Workbench("generic-b", fp="8.5")
    for figure in (library_figure, regions_figure, displacement_figure, models_figure,
                   corners_figure):
        print(f"wrote {figure(wb)}")


if __name__ == "__main__":
    main()
