"""Writing a generated model as an embedded dataset: VRML97, feature points, model card.

``datasets/<name>/<name>.wrl`` and ``<name>.fp.json`` come from
:func:`workbench.io.save_model` (byte-deterministic writers); ``README.md`` is
the model card (how it was made, counts, FAPU); the pictures (``front.png``,
``side.png``, ``three-quarter.png``, feature points labelled) are rendered only
on request, since they depend on the machine's OpenGL and are not checked
byte for byte.
"""

from __future__ import annotations

from pathlib import Path

from facewb_datasets.facegen.build import make_model
from facewb_datasets.facegen.variants import VARIANTS

from workbench.atomic import atomic_write
from workbench.errors import ModelError
from workbench.model import FaceModel

VIEWS = ("front", "side", "three-quarter")


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2f}"


def model_card(model: FaceModel) -> str:
    """The Markdown model card of a generated model (deterministic text)."""
    from workbench.mpeg4 import check_constraints, measure_fapu

    v = VARIANTS[model.name]
    pos = {k: fp.position for k, fp in model.feature_points.items()}
    fapu = measure_fapu(pos)
    report = check_constraints(pos, model.size)
    lo, hi = model.bounds
    p = v.proportions
    s = v.meshing.sampling
    kind = ("rows of vertices, odd rows shifted" if s.kind == "rows"
            else "blue noise, dart throwing on the surface")
    lines = [
        f"# {model.name}: a generated neutral MPEG-4 face",
        "",
        # the first line that is not a heading is the dataset's one-line description
        f"Generated neutral MPEG-4 face, {model.skin.n_vertices} skin vertices: "
        f"{v.description}.",
        "",
        "Made by code (`python -m facewb_datasets.facegen`, module `facewb_datasets.facegen`), "
        f"deterministic ({'fixed seed ' + str(s.seed) if s.kind == 'blue' else 'no randomness'}); "
        "regenerating gives byte-identical "
        f"`{model.name}.wrl` and `{model.name}.fp.json`. No third-party data went into it.",
        "",
        "## How it was made",
        "",
        "- Skin: a star-shaped head, `c + R(d) d` around a centre inside it. `R` is a smooth "
        "union of four superellipsoids (cranium, mid-face, jaw, neck) plus Gaussian bumps and "
        "ridges for brow, eye sockets, nose (bridge, tip, wings, columella), cheeks, philtrum, "
        "lips, mentolabial fold, chin, and a relief for each ear; around each eye the skin "
        "hugs an ellipsoid just outside the eyeball and keeps at least "
        f"{v.shape.eye.clearance} mm off the eyeball everywhere.",
        "- Parameter domain: the stereographic plane seen from the top of the head "
        "(conformal); the mouth and each eye are surrounded by rings of vertices (the inner "
        "lip contour and the lid margins are the innermost rings, i.e. boundary loops); "
        f"the rest is sampled ({kind}; {s.face} mm on the face, {s.back} mm elsewhere) and "
        "Delaunay-triangulated around the rings, the feature points and a seam of vertices "
        "along the hairline. The neck is cut open.",
        "- Neutral pose as MPEG-4 defines it: lips closed and touching (upper and lower inner "
        f"contour {v.mouth.gap} mm apart, not connected), lip line horizontal at the corners, "
        "eyelids tangent to the iris, teeth closed, gaze along +z.",
        f"- Proportions: width {p.width}, length {p.length}, lips {p.lips}, nose width "
        f"{p.nose_width} / length {p.nose_length} / projection {p.nose_projection}, mouth "
        f"width {p.mouth_width}, eye spacing {p.eye_spacing}, jaw {p.jaw}.",
        "- Colours are per-vertex (skin, red lips, brows and hair painted on, the hair's edge "
        "along the hairline seam; iris and pupil on the eyeballs).",
        "",
        "Units: millimetres; +x is the face's left, +y up, +z out of the face. Feature point "
        "7.1 (top of the spine, centre of head rotation) is free, at the origin.",
        "",
        "## Parts",
        "",
        "| part | role | vertices | triangles |",
        "| --- | --- | ---: | ---: |",
    ]
    for part in model.parts.values():
        lines.append(f"| {part.name} | {part.role} | {part.n_vertices} | {part.n_faces} |")
    lines += [
        "",
        f"Skin bounding box: x {lo[0]:.1f} .. {hi[0]:.1f}, y {lo[1]:.1f} .. {hi[1]:.1f}, "
        f"z {lo[2]:.1f} .. {hi[2]:.1f} mm.",
        "",
        "## Feature points",
        "",
        f"{len(model.feature_points)} of the 84 standard points: every point of groups 2-11 "
        "except 11.5 (top of the hair: the head has no hair volume). Pupils 3.5/3.6 are on "
        "the eyeballs, 9.8-9.11 on the teeth, 6.1-6.4 on the tongue, 7.1 is free, all others "
        "are skin vertices.",
        f"Location constraints (`workbench.mpeg4.check_constraints`): {len(report)} violated, "
        f"{len(report.satisfied)} satisfied, {len(report.unchecked)} not checkable.",
        "",
        "## FAPU (mm)",
        "",
        "| ES0 | IRISD0 | ENS0 | MNS0 | MW0 |",
        "| ---: | ---: | ---: | ---: | ---: |",
        f"| {_fmt(fapu.ES0)} | {_fmt(fapu.IRISD0)} | {_fmt(fapu.ENS0)} | {_fmt(fapu.MNS0)} | "
        f"{_fmt(fapu.MW0)} |",
        "",
        "## Pictures",
        "",
        "Rendered with `python -m facewb_datasets.facegen --pictures` (feature points labelled):",
        "",
    ]
    lines += [f"![{view}]({view}.png)" for view in VIEWS]
    lines.append("")
    return "\n".join(lines)


def render_pictures(model: FaceModel, folder: Path, size: tuple[int, int] = (800, 800)):
    """Front, side and three-quarter PNGs with the feature points labelled."""
    from workbench.view import render

    out = []
    for view in VIEWS:
        pl = render.make_plotter(size)
        try:
            render.add_model(pl, model)
            # the view first: only the points facing the camera get labels
            render.set_view(pl, model, view, zoom=1.25)
            render.add_feature_point_labels(pl, model, font_size=9)
            out.append(render.screenshot(pl, folder / f"{view}.png"))
        finally:
            pl.close()
    return out


def write_model(model: FaceModel, folder: str | Path, pictures: bool = False) -> list[Path]:
    """Write a generated model into ``folder`` (created if needed).

    Writes ``<name>.wrl`` and ``<name>.fp.json`` (:func:`workbench.io.save_model`)
    and the model card ``README.md``; with ``pictures``, also the card's PNGs.

    Returns
    -------
    The paths written.

    Raises
    ------
    ModelError
        When ``model`` is not one of the generated models (its name is not a
        variant: the card needs the variant's parameters).
    """
    from workbench.io import save_model

    if model.name not in VARIANTS:
        raise ModelError(f"facegen: {model.name!r} is not a generated model "
                         f"(known: {', '.join(VARIANTS)})")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = save_model(model, folder / f"{model.name}.wrl")
    card = folder / "README.md"
    with atomic_write(card, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(model_card(model))
    written.append(card)
    if pictures:
        written += render_pictures(model, folder)
    return written


def write_dataset(name: str, folder: str | Path, pictures: bool = False) -> list[Path]:
    """Generate model ``name`` (:func:`~.build.make_model`) and write it into ``folder``.

    See :func:`write_model` for what is written.
    """
    return write_model(make_model(name), folder, pictures=pictures)
