"""Offscreen rendering: the one module that knows VTK/PyVista settings.

Everything that becomes a picture goes through here, so that screenshots are
deterministic: fixed window size, camera (computed from the model's bounds
only), lights, colours and no anti-aliasing tricks that vary between runs.

Views
-----
``front``
    Camera on +z looking at the face (gaze direction reversed), +y up.
``side``
    Camera on +x (the face's left) looking along -x: the left profile.
``three-quarter``
    Camera rotated 35 degrees from the front towards the face's left and
    10 degrees up.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from workbench import interrupts
from workbench.atomic import atomic_path, temporary_folder
from workbench.errors import WorkbenchError
from workbench.model import FaceModel, Part
from workbench.view.meshes import part_to_polydata
from workbench.view.normals import mesh_normals, set_point_normals
from workbench.view.textures import part_points, part_texture, textured_polydata

# VTK otherwise tries an X display first and logs "bad X server connection". Set here
# only: every plotter comes from make_plotter, and VTK reads the variable when it makes
# the first render window (not when pyvista is imported).
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import pyvista as pv  # noqa: E402

VIEWS: dict[str, tuple[float, float]] = {
    # name: (azimuth towards +x in degrees, elevation in degrees)
    "front": (0.0, 0.0),
    "side": (90.0, 0.0),
    "three-quarter": (35.0, 10.0),
}

#: Default colours per part role (RGB in [0, 1]).
ROLE_COLORS: dict[str, tuple[float, float, float]] = {
    "skin": (0.93, 0.77, 0.66),
    "eyeball_l": (0.97, 0.97, 0.95),
    "eyeball_r": (0.97, 0.97, 0.95),
    "teeth_upper": (0.96, 0.94, 0.86),
    "teeth_lower": (0.96, 0.94, 0.86),
    "tongue": (0.80, 0.42, 0.45),
    "glasses": (0.15, 0.15, 0.18),
    "hair": (0.25, 0.17, 0.10),
    "other": (0.70, 0.70, 0.70),
}

#: Parts hidden behind the lips in a neutral face (their points are not labelled).
#: Suffixes :func:`animate` writes as a video; other media suffixes are refused.
VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv")
_MEDIA_SUFFIXES = frozenset({".avi", ".gif", ".webm", ".wmv", ".flv", ".mpg", ".mpeg", ".png",
                             ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp"}) | set(
    VIDEO_SUFFIXES)

INTERIOR_ROLES = frozenset({"teeth_upper", "teeth_lower", "tongue"})

#: The inside of the skin seen through the mouth or the neck: a dark mouth cavity.
CAVITY_COLOR = (0.22, 0.07, 0.07)

BACKGROUND = (1.0, 1.0, 1.0)
DEFAULT_SIZE = (800, 600)
VIEW_ANGLE_DEG = 30.0


def parse_size(text: str) -> tuple[int, int]:
    """``"800x600"`` -> ``(800, 600)``; raises ValueError on anything else."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit() or int(w) < 16 or int(h) < 16:
        raise ValueError(f"size must look like 800x600, got {text!r}")
    return int(w), int(h)


def make_plotter(
    size: tuple[int, int] = DEFAULT_SIZE, shape=(1, 1), off_screen: bool = True
) -> pv.Plotter:
    """A plotter (offscreen by default) with the workbench's fixed background and lights."""
    pl = pv.Plotter(off_screen=off_screen, window_size=list(size), shape=shape, lighting="none")
    pl.set_background(BACKGROUND)
    _add_lights(pl)  # Plotter.add_light lights every subplot's renderer
    pl.subplot(0, 0)
    return pl


def _add_lights(pl: pv.Plotter) -> None:
    # A key light from the upper left front, a fill from the right and a
    # weak back light; camera lights so every view is lit the same way.
    for pos, intensity in (((-0.6, 0.7, 1.0), 0.75), ((0.8, 0.1, 0.8), 0.35), ((0, 0.3, -1), 0.2)):
        light = pv.Light(
            position=pos, focal_point=(0, 0, 0), intensity=intensity, light_type="camera light"
        )
        light.positional = False
        pl.add_light(light)


def part_color(part: Part) -> tuple[float, float, float]:
    return (
        part.color if part.color is not None else ROLE_COLORS.get(part.role, ROLE_COLORS["other"])
    )


def add_model(
    pl: pv.Plotter,
    model: FaceModel,
    vertices: dict[str, np.ndarray] | None = None,
    opacity: float = 1.0,
    skin_scalars: np.ndarray | None = None,
    textures: bool = False,
    **scalar_kw,
) -> dict[str, pv.PolyData]:
    """Add every part of ``model`` to the current subplot; returns the meshes by part name.

    Parameters
    ----------
    vertices
        Optional deformed positions by part name (a pose).
    skin_scalars
        Optional per-vertex scalars drawn on the skin (keywords go to ``add_mesh``).
    textures
        Draw the parts' texture images (:mod:`workbench.view.textures`); a textured
        part's mesh is then split at its seams, so move it with
        :func:`workbench.view.textures.set_part_points`.
    """
    meshes = {}
    for part in model.parts.values():
        posed = None if vertices is None else vertices.get(part.name)
        image = (part_texture(part) if textures and not (
            part.role == "skin" and skin_scalars is not None) else None)
        mesh = (textured_polydata(part, posed) if image is not None
                else part_to_polydata(part, posed))
        if part.role == "skin" and skin_scalars is not None:
            mesh.point_data["scalars"] = np.asarray(skin_scalars)
            mesh.point_data.active_scalars_name = "scalars"
        elif image is None and "rgb" in mesh.point_data:
            mesh.point_data.active_scalars_name = "rgb"
        smooth_normals(mesh)
        kw = dict(smooth_shading=True, specular=0.15, specular_power=12.0, opacity=opacity)
        if part.role == "skin" and skin_scalars is not None:
            actor = pl.add_mesh(mesh, scalars="scalars", **kw, **scalar_kw)
        elif image is not None:
            actor = pl.add_mesh(mesh, texture=image, color="white", **kw)
        elif "rgb" in mesh.point_data:
            actor = pl.add_mesh(mesh, scalars="rgb", rgb=True, **kw)
        else:
            actor = pl.add_mesh(mesh, color=part_color(part), **kw)
        if part.role == "skin" and faces_outward(part):
            draw_inside_as_cavity(actor)
        _draw_natively(actor, mesh)
        meshes[part.name] = mesh
    return meshes


def _draw_natively(actor, mesh: pv.PolyData) -> None:
    """Feed ``actor``'s mapper straight from ``mesh`` (which carries its own normals).

    ``add_mesh`` puts PyVista's Python stages (smooth shading, active scalars) between
    the mesh and the mapper; they re-run in Python on every frame that moves the
    points, for each part (a fifth of an animation frame), while all they do once the
    mapper is set up is pass the mesh on. The mapper keeps the colour settings
    ``add_mesh`` gave it, and colours by the mesh's active scalars (:func:`add_model`
    makes the coloured array the active one).
    """
    actor.GetMapper().SetInputData(mesh)


def draw_inside_as_cavity(actor) -> None:
    """Draw the back faces of ``actor`` (the skin's inside) as the dark mouth cavity.

    Through the open mouth, eyes or neck one sees the skin's inside, which should read
    as a cavity, not as lit skin. VTK ignores a backface property's colour when the
    mesh has RGB scalars or a texture, so the fragment shader colours the back faces
    itself (ambient 0.25, diffuse 0.6 of :data:`CAVITY_COLOR`, no specular, no
    texture): one actor and one vertex buffer instead of a second, front-culled
    actor over the same mesh, which cost a sixth of an animation frame.
    """
    ambient = ", ".join(f"{0.25 * c:.6f}" for c in CAVITY_COLOR)
    diffuse = ", ".join(f"{0.6 * c:.6f}" for c in CAVITY_COLOR)
    shaders = actor.GetShaderProperty()
    # "before" replacements keep VTK's own tag inside, so its code lands within the block.
    shaders.AddFragmentShaderReplacement(
        "//VTK::Light::Impl", True,
        "if (!gl_FrontFacing) {\n"
        f"  ambientColor = vec3({ambient});\n"
        f"  diffuseColor = vec3({diffuse});\n"
        "  specularColor = vec3(0.0);\n"
        "}\n//VTK::Light::Impl\n", False)
    shaders.AddFragmentShaderReplacement(
        "//VTK::TCoord::Impl", True, "if (gl_FrontFacing) {\n//VTK::TCoord::Impl\n}\n", False)


def smooth_normals(mesh: pv.PolyData) -> pv.PolyData:
    """Give ``mesh`` the point normals smooth shading draws from; returns ``mesh``.

    The normals are :func:`workbench.view.normals.vertex_normals` (what
    :meth:`pyvista.PolyData.compute_normals` gives without splitting), kept on the mesh
    as its active normals; :func:`workbench.view.textures.set_part_points` recomputes
    them when it moves the mesh. That replaces PyVista's Python stage and VTK's
    ``vtkPolyDataNormals`` on every frame, which walk the cell links again each time
    (a fifth of an animation frame, then another fifth).

    The normals follow the triangles' winding, so the winding is made consistent once
    here, by ``vtkPolyDataNormals``'s traversal: ``mesh``'s triangles are replaced by the
    consistently wound ones (the same triangles when they already were, as on the
    generated faces).
    """
    from vtkmodules.vtkFiltersCore import vtkPolyDataNormals

    once = vtkPolyDataNormals()
    once.ComputeCellNormalsOff()
    once.SplittingOff()
    once.ConsistencyOn()
    once.NonManifoldTraversalOn()
    once.AutoOrientNormalsOff()
    once.SetInputData(mesh)
    once.Update()
    mesh.SetPolys(once.GetOutput().GetPolys())
    set_point_normals(mesh)
    return mesh


def faces_outward(part: Part) -> bool:
    """Whether ``part``'s triangles are wound with their normals pointing out of it.

    True when the area-weighted normals point away from the part's centroid on
    the whole (open meshes such as a face with an open mouth and neck count);
    a mesh wound the other way, or inconsistently, gives False, and its inside
    is then drawn like its outside. Cached per part (parts are immutable and
    hashed by identity), since every redraw asks.
    """
    V, F = np.asarray(part.vertices), np.asarray(part.faces)
    if len(F) == 0:
        return False
    T = V[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])  # length = 2 x area
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    out = T.mean(axis=1) - V[used].mean(axis=0)
    return float(np.einsum("ij,ij->", n, out)) > 0.0


def facing_cosines(model: FaceModel, eye: np.ndarray) -> dict[str, float]:
    """Per feature point, the cosine between its surface normal and the direction to ``eye``.

    The normal of a skin point is the skin's vertex normal there (turned round
    when the skin is wound inward, :func:`faces_outward`); a point on a rigid
    part (eyeball) uses the direction from the part's pivot. Free points (inside
    the head, like 7.1) and points on the teeth and tongue, which sit behind the
    closed lips of a neutral face, are left out. ``eye`` in model units.
    """
    skin = model.skin
    normals = np.asarray(
        part_to_polydata(skin)
        .compute_normals(cell_normals=False, split_vertices=False, auto_orient_normals=False)
        .point_data["Normals"]
    )
    if not faces_outward(skin):
        normals = -normals
    out: dict[str, float] = {}
    for fp_id, fp in model.feature_points.items():
        if fp.part is None:
            continue
        part = model.part(fp.part)
        if part.role in INTERIOR_ROLES:
            continue
        n = normals[fp.vertex] if part.role == "skin" else fp.position - part.pivot
        to_eye = np.asarray(eye, np.float64) - fp.position
        scale = float(np.linalg.norm(n) * np.linalg.norm(to_eye))
        if scale > 0:
            out[fp_id] = float(np.dot(n, to_eye)) / scale
    return out


def facing_feature_points(model: FaceModel, eye: np.ndarray) -> list[str]:
    """Feature points whose surface faces a camera at ``eye`` (:func:`facing_cosines` > 0).

    Used so that labels on the far side of the head do not clutter a side or
    three-quarter view.
    """
    return [i for i, c in facing_cosines(model, eye).items() if c > 0]


def add_feature_point_labels(
    pl: pv.Plotter,
    model: FaceModel,
    ids: Iterable[str] | None = None,
    font_size: int = 10,
    texts: bool = True,
) -> None:
    """Mark feature points with small spheres and their ids.

    By default only the points facing the current camera are labelled
    (:func:`facing_feature_points`); call after :func:`set_view`.
    """
    if ids is None:
        ids = facing_feature_points(model, np.array(pl.camera.position))
    ids = list(ids)
    if not ids:
        return
    P = np.array([model.position(i) for i in ids])
    pl.add_points(P, color=(0.85, 0.1, 0.1), point_size=7, render_points_as_spheres=True)
    if not texts:
        return
    pl.add_point_labels(
        P,
        ids,
        font_size=font_size,
        point_size=1,
        shape_opacity=0.55,
        always_visible=True,
        text_color="black",
        shape_color="white",
    )


def set_view(pl: pv.Plotter, model: FaceModel, view: str = "front", zoom: float = 1.0) -> None:
    """Place the camera for a named view from the model's bounds only (deterministic)."""
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r} (one of {', '.join(VIEWS)})")
    az, el = np.radians(VIEWS[view])
    lo, hi = model.bounds
    centre = (lo + hi) / 2
    radius = float(np.linalg.norm(hi - lo)) / 2
    distance = radius / np.tan(np.radians(VIEW_ANGLE_DEG) / 2) * 1.05 / zoom
    direction = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    pl.camera.focal_point = tuple(centre)
    pl.camera.position = tuple(centre + distance * direction)
    pl.camera.up = (0.0, 1.0, 0.0)
    pl.camera.view_angle = VIEW_ANGLE_DEG
    pl.camera.clipping_range = (distance * 0.05, distance * 4)


def screenshot(pl: pv.Plotter, path: str | Path) -> Path:
    """Save the plotter's image as PNG, atomically; returns the path."""
    return write_png(snapshot(pl), path)


def snapshot(pl: pv.Plotter) -> np.ndarray:
    """The plotter's current image as an (h, w, 3) uint8 array, top row first.

    Read straight from the render window (:func:`window_pixels`). A plotter that has
    rendered shows its last render; one that never has renders first, through PyVista
    (whose first render sets the camera up).
    """
    if getattr(pl, "_first_time", True):
        return np.asarray(pl.screenshot(return_img=True))[..., :3].copy()
    return window_pixels(pl.ren_win)


def window_pixels(render_window) -> np.ndarray:
    """The last render of a VTK render window as an (h, w, 3) uint8 array, top row first.

    The pixels :meth:`pyvista.Plotter.screenshot` returns, without its image filter and
    copies: a quarter of the time, which counts at video rate.
    """
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonCore import vtkUnsignedCharArray

    w, h = render_window.GetSize()[:2]
    pixels = vtkUnsignedCharArray()
    # the front buffer: where a finished render is put (the back one may hold an older frame)
    render_window.GetPixelData(0, 0, w - 1, h - 1, 1, pixels, 0)  # RGB, bottom row first
    return vtk_to_numpy(pixels).reshape(h, w, 3)[::-1].copy()


def read_png(path: str | Path) -> np.ndarray:
    """(h, w, 3) uint8 RGB array of a PNG, top row first."""
    img = pv.read(str(path))
    arr = np.asarray(img.point_data[img.point_data.keys()[0]])
    w, h = img.dimensions[0], img.dimensions[1]
    return arr.reshape(h, w, -1)[::-1, :, :3].astype(np.uint8)


def write_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an (h, w, 3) uint8 array as PNG, atomically; ``path`` must end in ``.png``."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise WorkbenchError(f"{path}: pictures are written as PNG; give a .png file name")
    image = np.ascontiguousarray(np.asarray(image, dtype=np.uint8)[::-1])
    h, w = image.shape[:2]
    grid = pv.ImageData(dimensions=(w, h, 1))
    grid.point_data["rgb"] = image.reshape(-1, image.shape[2])
    with atomic_path(path, suffix=".png") as tmp:
        grid.save(str(tmp))
    return path


def model_image(
    model: FaceModel,
    size: tuple[int, int] = DEFAULT_SIZE,
    view: str = "front",
    labels: bool = False,
    vertices: dict[str, np.ndarray] | None = None,
    textures: bool = True,
) -> np.ndarray:
    """Render a model (optionally posed) to an (h, w, 3) uint8 image; see :func:`render_model`."""
    pl = make_plotter(size)
    try:
        add_model(pl, model, vertices=vertices, textures=textures)
        set_view(pl, model, view)
        if labels:
            add_feature_point_labels(pl, model)
        return snapshot(pl)
    finally:
        pl.close()


def render_model(
    model: FaceModel,
    path: str | Path,
    size: tuple[int, int] = DEFAULT_SIZE,
    view: str = "front",
    labels: bool = False,
    vertices: dict[str, np.ndarray] | None = None,
    textures: bool = True,
) -> Path:
    """Render a model (optionally posed) to a PNG file.

    Parameters
    ----------
    model
        The face model.
    path
        Output PNG; written atomically.
    size
        Window size in pixels (width, height).
    view
        One of :data:`VIEWS`.
    labels
        Draw the feature points with their ids.
    vertices
        Optional deformed vertex positions by part name.
    textures
        Draw the parts' texture images (song's .tga files, an OBJ's .mtl map_Kd).
    """
    return write_png(model_image(model, size, view, labels, vertices, textures), path)


# -- plugin layers -------------------------------------------------------------

#: Colours of integer categories (region plugins): outside, and up to 9 classes.
CATEGORY_COLORS = (
    "#d9d9d9",
    "#4c72b0",
    "#dd8452",
    "#55a868",
    "#c44e52",
    "#8172b3",
    "#937860",
    "#da8bc3",
    "#8c8c8c",
    "#ccb974",
)


def _scalar_bar_args(title: str, n_viewports: int) -> dict:
    # One viewport: a vertical bar at the right. Several: a horizontal bar under
    # each face, since a narrow viewport has no room at the side.
    common = dict(title=title, title_font_size=14, label_font_size=12, n_labels=5, fmt="%.3g")
    if n_viewports > 1:
        return dict(common, vertical=False, position_x=0.15, position_y=0.04, width=0.7,
                    height=0.08)
    return dict(common, vertical=True, position_x=0.86, position_y=0.15, height=0.7, width=0.06)


def add_layer(pl: pv.Plotter, layer) -> None:
    """Draw a :class:`workbench.view.plugin.Layer` into ``pl`` (one subplot per viewport)."""
    seen_titles: set[str] = set()
    for lm in layer.meshes:
        pl.subplot(0, lm.viewport)
        kw: dict = dict(
            opacity=lm.opacity,
            style=lm.style,
            point_size=lm.point_size,
            line_width=lm.line_width,
            smooth_shading=lm.smooth_shading and lm.style == "surface",
            specular=0.15 if lm.style == "surface" else 0.0,
        )
        if lm.style == "points":
            kw["render_points_as_spheres"] = True
        if lm.scalars is not None:
            title = lm.scalar_bar_title or lm.scalars
            # pyvista keys scalar bars by title: keep them unique per layer
            while title in seen_titles:
                title += " "
            seen_titles.add(title)
            kw.update(
                scalars=lm.scalars,
                show_scalar_bar=lm.show_scalar_bar,
                scalar_bar_args=_scalar_bar_args(title, layer.n_viewports),
            )
            if lm.categories:
                n = max(lm.categories) + 1
                kw.update(
                    categories=True,
                    cmap=list(CATEGORY_COLORS[:n]),
                    clim=(0, n - 1),
                    annotations={float(i): t for i, t in lm.categories.items()},
                    n_colors=n,
                )
                kw["scalar_bar_args"].update(n_labels=0)
            else:
                kw.update(cmap=lm.cmap or "viridis", clim=lm.clim)
        elif lm.texture is not None:
            kw.update(texture=lm.texture, color="white")
        else:
            kw["color"] = lm.color if lm.color is not None else ROLE_COLORS["skin"]
        pl.add_mesh(lm.dataset, **kw)
        if lm.vectors is not None:
            arrows = lm.dataset.glyph(
                orient=lm.vectors,
                scale=lm.vectors,
                factor=lm.arrow_scale,
                geom=pv.Arrow(shaft_radius=0.04, tip_radius=0.1),
            )
            pl.add_mesh(arrows, color=(0.1, 0.1, 0.1), smooth_shading=False)
    for lab in layer.labels:
        pl.subplot(0, lab.viewport)
        P = np.asarray(lab.points, dtype=np.float64).reshape(-1, 3)
        if len(P):
            pl.add_point_labels(
                P,
                list(lab.texts),
                font_size=10,
                point_size=1,
                shape_opacity=0.6,
                always_visible=True,
                text_color=lab.color,
                shape_color="white",
            )
    for v, title in enumerate(layer.titles or [layer.title]):
        if v < layer.n_viewports:
            pl.subplot(0, v)
            pl.add_text(title, position="upper_left", font_size=11, color="black")
    pl.subplot(0, 0)


def redraw_layer(pl: pv.Plotter, layer) -> None:
    """Draw ``layer`` into ``pl`` in place of what it shows (one viewport per subplot, as
    :func:`layer_plotter` made it), keeping its window, size and cameras.

    A played frame of a plugin's layer is drawn this way: a new plotter costs a new GL
    context, with every shader compiled again, and its first render took 120-150 ms of
    a frame on Mesa llvmpipe.
    """
    pl.clear()  # actors, texts, scalar bars and lights; the cameras stay
    _add_lights(pl)
    add_layer(pl, layer)


def layer_plotter(
    layer,
    models,
    size: tuple[int, int] = DEFAULT_SIZE,
    view: str = "front",
    off_screen: bool = True,
) -> pv.Plotter:
    """An offscreen plotter showing ``layer``; viewport ``v`` is framed on ``models[v]``.

    Several viewports get linked cameras.
    """
    n = max(1, layer.n_viewports)
    pl = make_plotter(size, shape=(1, n), off_screen=off_screen)
    add_layer(pl, layer)
    for v in range(n):
        pl.subplot(0, v)
        set_view(pl, models[min(v, len(models) - 1)], view)
    if n > 1:
        pl.link_views()
    pl.subplot(0, 0)
    return pl


def layer_image(
    layer, models, size: tuple[int, int] = DEFAULT_SIZE, view: str = "front"
) -> np.ndarray:
    """Render a layer offscreen to an (h, w, 3) uint8 image."""
    pl = layer_plotter(layer, models, size, view)
    try:
        return snapshot(pl)
    finally:
        pl.close()


# -- animation -----------------------------------------------------------------

#: Anti-aliasing of animation frames, fastest first (the default), the stills' last.
FRAME_ANTIALIASING = ("none", "fxaa", "msaa")


def set_frame_antialiasing(pl: pv.Plotter, antialias: str) -> None:
    """Set ``pl``'s anti-aliasing for frames at video rate (before its first render).

    Multisampling is most of a frame's cost on Mesa's llvmpipe (a 19k-vertex mesh at
    640x480: 15 ms without, 55 ms with 4 samples); stills keep the plotter's
    multisampling (``"msaa"``). FXAA smooths the edges in one screen pass, about as
    much CPU time again as drawing the face; ``"none"`` draws the edges as they fall.
    (VTK's own switch: PyVista's ``enable_anti_aliasing("fxaa")`` falls back to costly
    SSAA under EGL.)
    """
    if antialias == "msaa":
        return
    pl.ren_win.SetMultiSamples(0)
    for ren in pl.renderers:
        ren.SetUseFXAA(antialias == "fxaa")



def animate(
    rig,
    frames,
    output: str | Path,
    fps: float = 25.0,
    size: tuple[int, int] = (640, 480),
    view: str = "front",
    n_frames: int | None = None,
    progress: bool = True,
    antialias: str = "none",
) -> Path:
    """Render FAP frames on a rigged model to an MP4 file or a folder of PNGs.

    Parameters
    ----------
    rig
        A :class:`workbench.animation.rig.Rig`.
    frames
        Iterable of held :class:`workbench.animation.fap.FapFrame` (see
        :func:`workbench.animation.fap.iter_held`); consumed lazily, so a long ``.fap``
        stream is never loaded whole.
    output
        ``*.mp4`` (also ``.m4v``, ``.mov``, ``.mkv``: H.264 through imageio-ffmpeg's
        bundled ffmpeg, written to a temporary file and renamed at the end) or a
        folder (one ``frame_00000.png`` per frame). The frames go to a temporary
        folder beside it first; only a complete run replaces the folder's earlier
        ``frame_*.png`` (other files there are left alone), so a failed run leaves
        the folder as it was.
    fps
        Frames per second of the video.
    size
        (width, height) pixels; even numbers suit H.264.
    view
        One of :data:`VIEWS`; the camera is fixed on the neutral face.
    n_frames
        Number of frames, for the progress bar (optional).
    progress
        Show a rich progress bar.
    antialias
        One of :data:`FRAME_ANTIALIASING`: ``"none"`` (edges as they fall, at video
        rate), ``"fxaa"`` (smoothed edges; on llvmpipe about half the frame rate), or
        ``"msaa"`` (the stills' multisampling, slowest).

    Returns
    -------
    Path of the video or folder.
    """
    from rich.progress import Progress

    output = Path(output)
    suffix = output.suffix.lower()
    to_video = suffix in VIDEO_SUFFIXES
    if suffix in _MEDIA_SUFFIXES and not to_video:
        raise WorkbenchError(
            f"{output}: cannot write {suffix} (videos: {', '.join(VIDEO_SUFFIXES)}; "
            "or a folder name for PNG frames)")
    if not to_video and output.exists() and not output.is_dir():
        raise WorkbenchError(f"{output}: exists and is not a folder (PNG frames go in a folder)")
    if antialias not in FRAME_ANTIALIASING:
        raise WorkbenchError(f"antialias {antialias!r}: one of {', '.join(FRAME_ANTIALIASING)}")
    pl, prepare, draw = frame_scene(rig.model, tuple(size), view, antialias)
    try:
        # reading, posing and the normals of the next frames run in a thread while VTK
        # renders, which releases the GIL (so does the normals kernel): they cost no frame
        # time
        images = (draw(p) for p in _ahead(prepare(rig.pose(frame)) for frame in frames))
        with Progress(disable=not progress, transient=True) as bar:
            task = bar.add_task(f"rendering {output.name}", total=n_frames)
            if to_video:
                import imageio_ffmpeg

                with atomic_path(output) as tmp:
                    writer = imageio_ffmpeg.write_frames(
                        str(tmp), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                        macro_block_size=1,
                        output_params=["-loglevel", "error", "-preset", "veryfast"],
                    )
                    writer.send(None)
                    try:
                        _overlapped(images, lambda k, img: writer.send(img),
                                    lambda: bar.advance(task))
                    finally:
                        writer.close()
            else:
                # locked, so a later run removes it if this one is killed outright
                with temporary_folder(output) as tmp:
                    _overlapped(images, lambda k, img: write_png(img, tmp / f"frame_{k:05d}.png"),
                                lambda: bar.advance(task))
                    interrupts.check()  # a stop signal swallowed on the way replaces nothing
                    _replace_frames(tmp, output)
    finally:
        pl.close()
    return output


def frame_scene(model: FaceModel, size: tuple[int, int], view: str, antialias: str):
    """A plotter set up for animation frames of ``model`` and the two steps that draw one.

    Returns ``(plotter, prepare, draw)``. ``prepare(posed)`` turns vertex positions (by
    part name, model units) into each mesh's points and smooth-shading normals; it only
    reads the meshes, so it can run in another thread while the previous frame is drawn.
    ``draw(prepared)`` puts them in place, renders and returns the (h, w, 3) uint8 image.
    The camera is fixed on the neutral face.
    """
    pl = make_plotter(size)
    set_frame_antialiasing(pl, antialias)
    meshes = add_model(pl, model, textures=True)
    set_view(pl, model, view)
    pl.render()

    def prepare(posed: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        out = {}
        for name, mesh in meshes.items():
            points = np.ascontiguousarray(part_points(mesh, posed[name]), dtype=np.float64)
            out[name] = (points, mesh_normals(mesh, points))
        return out

    def draw(prepared: dict[str, tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        for name, mesh in meshes.items():
            points, normals = prepared[name]
            mesh.points = points
            set_point_normals(mesh, normals)
        pl.render()
        return snapshot(pl)

    return pl, prepare, draw


def _ahead(items: Iterable, depth: int = 2) -> Iterator:
    """``items`` in order, produced by a second thread up to ``depth`` ahead of the reader.

    An error on the producer's side is raised here at its place in the sequence; when
    the reader stops early (an error, a stop signal, ``close()``), the producer stops
    after the item it is on.
    """
    import queue
    import threading

    ready: queue.Queue = queue.Queue(maxsize=depth)
    stop = threading.Event()
    done = object()

    def produce() -> None:
        try:
            for item in items:
                while not stop.is_set():
                    try:
                        ready.put((item, None), timeout=0.05)
                        break
                    except queue.Full:
                        continue
                if stop.is_set():
                    return
            ready.put((done, None))
        except BaseException as exc:  # handed to the reader
            ready.put((done, exc))

    worker = threading.Thread(target=produce, name="frame-poser", daemon=True)
    worker.start()
    try:
        while True:
            item, exc = ready.get()
            if item is done:
                if exc is not None:
                    raise exc
                return
            yield item
    finally:
        stop.set()
        while worker.is_alive():  # let a producer blocked on a full queue see the stop
            try:
                ready.get(timeout=0.05)
            except queue.Empty:
                pass


def _overlapped(images: Iterable[np.ndarray], write, advance, depth: int = 4) -> None:
    """Write each image (``write(k, image)``) in a second thread while the next renders.

    Encoding (the pipe to ffmpeg, or PNG compression) then overlaps rendering instead of
    following it, so both cores work. At most ``depth`` frames wait; an error on either
    side stops both and is raised here.
    """
    import queue
    import threading

    todo: queue.Queue = queue.Queue(maxsize=depth)
    failed: list[BaseException] = []

    def drain() -> None:
        while (item := todo.get()) is not None:
            if failed:
                continue  # keep draining so the renderer never blocks on a full queue
            try:
                write(*item)
            except BaseException as exc:  # handed to the rendering thread
                failed.append(exc)

    worker = threading.Thread(target=drain, name="frame-writer", daemon=True)
    worker.start()
    try:
        for k, img in enumerate(images):
            if failed:
                break
            todo.put((k, np.ascontiguousarray(img)))
            advance()
    finally:
        todo.put(None)
        worker.join()
    if failed:
        raise failed[0]


def _replace_frames(new: Path, output: Path) -> None:
    """Put the complete frame folder ``new`` in place of ``output``'s ``frame_*.png``."""
    if not output.exists():
        os.replace(new, output)
        return
    for old in output.glob("frame_*.png"):
        old.unlink()
    for f in sorted(new.iterdir()):
        os.replace(f, output / f.name)
