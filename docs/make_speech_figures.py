"""Render the pictures of ``docs/speech.md``.

- ``docs/img/speech-tracks-en.png`` / ``speech-tracks-zh.png``: the ``fap-tracks`` plugin on
  generic-a for an English and a Mandarin sentence, co-articulated beside plain ramps;
- ``speech-visemes.png``: the mouth of each English target shape (the 15 MPEG-4 visemes of
  the workbench library, and the closed lips solved for /p b m/) on generic-a, generic-b and
  song.WRL;
- ``speech-groups.png``: the 16 Mandarin group shapes (8 initial, 6 simple-final and 2
  ending groups of ``mandarin_shapes.csv``) on the same three faces;
- ``speech-filmstrip.png``: "Bob may pay Pam" on generic-a, one close-up per phoneme centre
  with the inner-lip gap in MNS0.

song.WRL is third-party (``../shared``); without it the sheets show the two generic faces.
Run from the repository:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow .venv/bin/python docs/make_speech_figures.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from make_animation_figures import look_at

from workbench import mpeg4
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.io import load_model
from workbench.speech.closure import closed_lips
from workbench.speech.mandarin import mandarin_shapes, mandarin_units
from workbench.speech.say import say
from workbench.view import render
from workbench.view.plugin import load_plugin, run_plugin
from workbench.view.session import Session
from workbench.view.speechvideo import lip_gaps

HERE = Path(__file__).resolve().parent
IMG = HERE / "img"
SONG = HERE.parents[1] / "shared" / "data" / "third_party" / "crystal_ttvs" / "song.WRL"
CELL = (200, 170)


def faces() -> list:
    """generic-a, generic-b and (when ../shared is there) song.WRL, with their rigs."""
    models = [resolve_model("generic-a"), resolve_model("generic-b")]
    if SONG.exists():
        models.append(load_model(SONG))
    return [(m, build_rig(m)) for m in models]


def mouth_view(pl, model) -> None:
    """Camera on the mouth: centred between the lip corners and the lip midpoints, the
    height of the picture about twice the mouth width."""
    c = np.mean([model.position(i) for i in ("2.2", "2.3", "8.3", "8.4")], axis=0)
    mw = float(np.linalg.norm(model.position("8.3") - model.position("8.4")))
    look_at(pl, c, 1.9 * mw)


def sheet(path: Path, shapes: list[tuple[str, np.ndarray | None]], rigs: list,
          columns: int = 8) -> Path:
    """A contact sheet: a block of rows per face, ``columns`` shapes (FAP values; ``None``:
    the closed lips solved on that face) per row."""
    per_face = -(-len(shapes) // columns)
    rows = per_face * len(rigs)
    pl = render.make_plotter((CELL[0] * columns, CELL[1] * rows), shape=(rows, columns))
    try:
        for f, (model, rig) in enumerate(rigs):
            for i, (title, values) in enumerate(shapes):
                v = closed_lips(model)[0] if values is None else values
                pl.subplot(f * per_face + i // columns, i % columns)
                render.add_model(pl, model, vertices=rig.pose(v))
                mouth_view(pl, model)
                gap = lip_gaps(rig, [v])[0]
                pl.add_text(f"{title}\n{model.name}, gap {gap:.2f}", position="upper_left",
                            font_size=8, color="black")
        return render.write_png(render.snapshot(pl), path)
    finally:
        pl.close()


def tracks(path: Path, text: str, lang: str, size=(1400, 560)) -> Path:
    session = Session.of(resolve_model("generic-a"))
    layer = run_plugin(load_plugin("fap-tracks"), session, text=text, lang=lang, compare=True)
    return render.write_png(render.layer_image(layer, session.models, size, "front"), path)


def filmstrip(path: Path, model, rig, text: str = "Bob may pay Pam") -> Path:
    """One mouth close-up per phoneme centre of ``text`` (its nearest frame)."""
    utt = say(model, text)
    picks = []
    for u in utt.units:
        k = int(round(u.centre_ms * utt.fps / 1000.0))
        if not u.is_pause and k < len(utt.frames) and k not in [p[0] for p in picks]:
            picks.append((k, u))
    gaps = lip_gaps(rig, [utt.frames[k] for k, _ in picks])
    columns = 6
    rows = -(-len(picks) // columns)
    pl = render.make_plotter((CELL[0] * columns, CELL[1] * rows), shape=(rows, columns))
    try:
        for i, ((k, u), gap) in enumerate(zip(picks, gaps, strict=True)):
            pl.subplot(i // columns, i % columns)
            render.add_model(pl, model, vertices=rig.pose(utt.frames[k]))
            mouth_view(pl, model)
            pl.add_text(f"{utt.times_ms[k]:.0f} ms  {u.phoneme} "
                        f"({mpeg4.viseme(u.viseme).name})\ngap {gap:.3f} MNS0",
                        position="upper_left", font_size=8, color="black")
        return render.write_png(render.snapshot(pl), path)
    finally:
        pl.close()


def main() -> None:
    rigs = faces()
    visemes = [(f"{v.number} {v.name}", mpeg4.viseme_matrix()[v.number])
               for v in mpeg4.visemes()]
    visemes.append(("p b m closed (solved)", None))
    groups = sorted({u.group for u in mandarin_units().values()
                     if u.kind in ("initial", "simple", "ending")},
                    key=lambda g: ("ISE".index(g[0]), g))
    shapes = mandarin_shapes()
    written = [
        tracks(IMG / "speech-tracks-en.png", "Bob may pay Pam, ah!", "en"),
        tracks(IMG / "speech-tracks-zh.png", "爸爸妈妈不怕。", "zh"),
        sheet(IMG / "speech-visemes.png", visemes, rigs),
        sheet(IMG / "speech-groups.png", [(g, shapes[g]) for g in groups], rigs),
        filmstrip(IMG / "speech-filmstrip.png", *rigs[0]),
    ]
    for p in written:
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
