"""Render docs/img/contact-sheet.png: real .fap files played on every head we can read.

Rows are files from five MPEG-4 tool chains (Xface, VREng, Crystal TTVS, Greta, SEMAINE),
columns are models (the generic faces, song.WRL, Greta, CANDIDE-3, MediaPipe, Surrey);
each cell shows the frame where the file's FAPs are most active, so a joy file should
smile and an anger file frown. Needs ``../shared`` (the files are third-party and are
never copied into the repository).

Also writes ``docs/img/contact-sheet-flips.json`` and prints it as a markdown table: per
model, the triangles turned over against the neutral face (all parts) under each of the
standard's expressions and visemes at full intensity, and the most over all frames of
each real file.

Also renders the region-border figures of ``docs/animation.md``: Crystal TTVS
"emotions" frame 4 on generic-b's cheek with the border rule and with the Sibson
weights cut at the same borders (``docs/img/animation-border.png``), and the vertical
displacement along the cheek through 5.3 for both (``animation-border-profile.png``).

Run: ``.venv/bin/python docs/make_contact_sheet.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from workbench.animation.fapfile import read_fap
from workbench.animation.rig import build_rig
from workbench.atomic import atomic_path
from workbench.datasets import resolve_model
from workbench.io import load_model
from workbench.view import render

HERE = Path(__file__).resolve().parent
THIRD = HERE.parents[1] / "shared" / "data" / "third_party"
FILES = [
    ("xface/joy.fap", "Xface joy"),
    ("xface/anger.fap", "Xface anger"),
    ("vreng/surp.fap", "VREng surprise"),
    ("crystal_ttvs/7_basic_emotion.fap", "Crystal TTVS emotions"),
    ("greta_cpp/bari21_1.fap", "Greta (bari21_1)"),
    ("semaine/example2.fap", "SEMAINE example2"),
]
CELL = (240, 260)
#: The heads: (label, mesh, feature points or None for the file's own / a known binding).
HEADS = [
    ("generic-a", None, None),
    ("generic-b", None, None),
    ("song", "crystal_ttvs/song.WRL", "crystal_ttvs/song.fdp"),
    ("Greta", "greta_cpp/greta_vertices.vtx", None),
    ("CANDIDE-3", "candide3/candide3.wfm", None),
    ("MediaPipe", "mediapipe/canonical_face_model.obj", None),
    ("Surrey", "eos_sfm/sfm_reference.obj", None),
]


def heads() -> list:
    """The models of :data:`HEADS`, named by their label."""
    import warnings

    out = []
    for label, mesh, points in HEADS:
        if mesh is None:
            m = resolve_model(label)
        else:
            with warnings.catch_warnings():  # MediaPipe names a .mtl it does not ship
                warnings.simplefilter("ignore", UserWarning)
                m = load_model(THIRD / mesh, None if points is None else THIRD / points)
        out.append(m.replace(name=label))
    return out


def flip_table(models, rigs) -> dict[str, dict[str, int]]:
    """Model -> {expression / viseme / file: flipped triangles (all parts)}."""
    from workbench import mpeg4
    from workbench.animation.fap import ExpressionParam, VisemeParam, frame_from_values
    from workbench.animation.quality import pose_changes

    def flips(model, posed) -> int:
        return sum(c.flipped_triangles for c in pose_changes(model, posed).values())

    shapes = [(e.name, {"expression": ExpressionParam(e.number, 63)})
              for e in mpeg4.expressions() if e.number]
    shapes += [(v.name, {"viseme": VisemeParam(v.number, 0, 63)})
               for v in mpeg4.visemes() if v.number]
    files = [(title, read_fap(THIRD / rel).values_held()) for rel, title in FILES]
    table: dict[str, dict[str, int]] = {}
    for model, rig in zip(models, rigs, strict=True):
        row = {name: flips(model, rig.pose(frame_from_values(v))) for name, v in shapes}
        for title, held in files:
            row[title] = max(flips(model, rig.pose(values)) for values in held)
        table[model.name] = row
    return table


def markdown(table: dict[str, dict[str, int]]) -> str:
    cols = list(next(iter(table.values())))
    lines = ["| model | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    lines += [f"| {m} | " + " | ".join(str(row[c]) for c in cols) + " |"
              for m, row in table.items()]
    return "\n".join(lines)
BORDER_FILE = ("crystal_ttvs/7_basic_emotion.fap", 4)


def most_active(seq) -> tuple[int, np.ndarray]:
    """Index and held values of the frame with the largest total |FAP| (FAPU)."""
    held = seq.values_held()
    k = int(np.argmax(np.abs(held[:, 3:]).sum(axis=1)))
    return k, held[k]


def main() -> int:
    if not THIRD.exists():
        print(f"needs {THIRD} (absent)", file=sys.stderr)
        return 1
    models = heads()
    rigs = [build_rig(m) for m in models]
    rows, cols = len(FILES), len(models)
    pl = render.make_plotter((CELL[0] * cols, CELL[1] * rows), shape=(rows, cols))
    try:
        for r, (rel, title) in enumerate(FILES):
            seq = read_fap(THIRD / rel)
            k, values = most_active(seq)
            for c, (model, rig) in enumerate(zip(models, rigs, strict=True)):
                pl.subplot(r, c)
                render.add_model(pl, model, vertices=rig.pose(values), textures=True)
                render.set_view(pl, model, "front", zoom=1.25)
                pl.add_text(f"{title}, frame {k}\n{model.name}", position="upper_left",
                            font_size=8, color="black")
        out = HERE / "img" / "contact-sheet.png"
        render.write_png(render.snapshot(pl), out)
    finally:
        pl.close()
    print(f"wrote {out}")
    import json

    table = flip_table(models, rigs)
    path = HERE / "img" / "contact-sheet-flips.json"
    with atomic_path(path, suffix=".json") as tmp:
        tmp.write_text(json.dumps(table, indent=1) + "\n")
    print(f"wrote {path}\n\n{markdown(table)}\n")
    for path in border_figures(models[1]):
        print(f"wrote {path}")
    return 0


def border_figures(model) -> list[Path]:
    """The border rule against a plain cut on one frame (two PNGs under docs/img)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rel, k = BORDER_FILE
    values = read_fap(THIRD / rel).values_held()[k]
    rigs = {"border rule": build_rig(model), "Sibson weights cut at the border":
            build_rig(model, border="cut")}
    skin = model.skin
    es = rigs["border rule"].kinematics.fapu.base("ES")
    centre = model.position("5.3") + np.array([-6.0, -4.0, 0.0])
    pl = render.make_plotter((1500, 560), shape=(1, 3))
    out = []
    try:
        for c, (title, rig) in enumerate(rigs.items()):
            pl.subplot(0, c)
            render.add_model(pl, model, vertices=rig.pose(values, head=False, untangle=False))
            pl.add_text(f"{title}\nCrystal TTVS emotions, frame {k}", position="upper_left",
                        font_size=9, color="black")
        pl.subplot(0, 2)
        w = rigs["border rule"].weights("5.3")
        render.add_model(pl, model, skin_scalars=np.where(w > 0, w, np.nan), cmap="viridis",
                         clim=(0.0, 1.0), nan_color="lightgrey",
                         scalar_bar_args={"title": "weight of 5.3", "color": "black"})
        pl.add_text("weight of 5.3 (grey: outside its region)", position="upper_left",
                    font_size=9, color="black")
        for c in range(3):
            pl.subplot(0, c)
            pl.camera.focal_point = tuple(centre)
            pl.camera.position = tuple(centre + np.array([0.35, 0.0, 1.0]) * 1.7 * es)
            pl.camera.up = (0.0, 1.0, 0.0)
            pl.camera.view_angle = 30.0
            pl.camera.clipping_range = (0.05 * es, 10 * es)
        out.append(render.write_png(render.snapshot(pl), HERE / "img" / "animation-border.png"))
    finally:
        pl.close()

    # Vertical displacement along a vertical strip of the cheek through 5.3 (front side).
    V = skin.vertices
    p = model.position("5.3")
    strip = np.flatnonzero((np.abs(V[:, 0] - p[0]) < 1.5) & (V[:, 2] > p[2] - 15.0)
                           & (np.abs(V[:, 1] - p[1]) < 45.0))
    strip = strip[np.argsort(V[strip, 1])]
    fig, (ax, aw) = plt.subplots(1, 2, figsize=(12, 3.8))
    for (title, rig), style in zip(rigs.items(), ("-", "--"), strict=True):
        dy = rig.pose(values, head=False, untangle=False)[skin.name][strip, 1] - V[strip, 1]
        ax.plot(V[strip, 1] - p[1], dy, style, label=title)
        aw.plot(V[strip, 1] - p[1], rig.weights("5.3")[strip], style, label=title)
    ax.set_xlabel("height above 5.3 (mm), x = x(5.3)")
    ax.set_ylabel("vertical displacement (mm)")
    aw.set_xlabel("height above 5.3 (mm), x = x(5.3)")
    aw.set_ylabel("weight of 5.3")
    ax.set_title(f"Crystal TTVS emotions frame {k} on {model.name}")
    aw.set_title("weight of 5.3 along the same strip")
    for a in (ax, aw):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    path = HERE / "img" / "animation-border-profile.png"
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100)
    plt.close(fig)
    out.append(path)
    return out


if __name__ == "__main__":
    raise SystemExit(main())
