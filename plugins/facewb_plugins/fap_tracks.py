"""FAP tracks of a spoken utterance: lip FAPs over time with the phonemes and visemes below."""

from __future__ import annotations

from typing import Any

import numpy as np

from workbench import mpeg4
from workbench.errors import WorkbenchError
from workbench.view.plugin import Label, Layer, LayerMesh, Param
from workbench.view.toolkit import fap_list, polylines

#: Default FAPs drawn: jaw, inner lip middles, a corner, lower-lip protrusion.
DEFAULT_FAPS = "3,4,5,6,16"
#: The renderer has ten category colours; 0 is grey (kept for nothing here).
MAX_TRACKS = 9
#: Chart area around the face's centre in units of its bounding-sphere radius (left, right,
#: bottom, top): the camera frames that sphere; the phoneme labels and the legend go below.
AREA = (-0.95, 0.95, -0.3, 0.85)
#: Height of the legend's first row below the centre, its row spacing and the length of its
#: line samples (radius units); entries per row.
LEGEND_Y, LEGEND_ROW, LEGEND_LINE = -0.72, 0.13, 0.1
LEGEND_COLUMNS = 3
#: Colours of the chart frame and of the unit boundaries / bilabial centres.
FRAME_COLOR = (0.35, 0.35, 0.35)
GRID_COLOR = (0.8, 0.8, 0.8)
CLOSURE_COLOR = (0.85, 0.2, 0.2)



def _ascii_text(text: str) -> str:
    """The text for picture titles: Chinese as its pinyin (the renderer's font has no CJK)."""
    if text.isascii():
        return text
    from workbench.speech.mandarin import read_text

    try:
        return " ".join(s.pinyin for s in read_text(text)[0])
    except WorkbenchError:
        return text.encode("ascii", "replace").decode()



class FapTracks:
    """The FAP tracks an utterance drives, over time, labelled with its phonemes.

    The session's model says the text (``workbench.speech.say``: espeak-ng phonemes ->
    MPEG-4 visemes for English, the seed paper's groups for Mandarin -> co-articulated FAP
    stream). The picture is a chart in front of the face: one coloured line per FAP (value
    in FAPU against time in ms, the legend names them), grey ticks at the unit boundaries,
    red ticks at the centres of /p b m/ (where the lips must close), and under the time
    axis each phoneme with its MPEG-4 viseme (Mandarin: the pinyin unit and its group).
    With ``compare=true`` a second chart shows the same text without co-articulation
    (plain linear ramps between the targets): undershoot, anticipation and the closure
    constraint side by side. The table has one row per timed unit.

    Why it matters: it is how a researcher checks the timing and the co-articulation
    (does the jaw anticipate the vowel, does the lip close on time, does a pause relax to
    neutral) before looking at a video.
    """

    name = "fap-tracks"
    title = "FAP tracks of an utterance"
    description = (
        "Lip FAP values (FAPU) over time for a spoken text, with the phonemes and their "
        "MPEG-4 visemes (or Mandarin groups) on the time axis; optionally beside the plain "
        "(no co-articulation) tracks."
    )
    #: docs/make_gallery.py
    gallery = {"model": "generic-a", "view": "front"}
    parameters = (
        Param("text", "str", "Bob may pay Pam", "what to say (English, 汉字 or pinyin)"),
        Param("lang", "choice", "en", "language", choices=("en", "en-us", "zh")),
        Param("faps", "str", DEFAULT_FAPS, f"FAP numbers or names, comma-separated (1 to "
                                           f"{MAX_TRACKS})"),
        Param("coarticulation", "bool", True, "dominance blending (false: plain ramps)"),
        Param("compare", "bool", False, "also show the other mode beside it"),
        Param("fps", "float", 25.0, "frames per second of the stream", minimum=1.0,
              maximum=1000.0),
        Param("labels", "bool", True, "phoneme / viseme labels under the time axis"),
    )

    def compute(self, session: Any, text: str = "Bob may pay Pam", lang: str = "en",
                faps: str = DEFAULT_FAPS, coarticulation: bool = True, compare: bool = False,
                fps: float = 25.0, labels: bool = True) -> Layer:
        """The chart layer (see the class docstring)."""
        from workbench.speech.say import say

        numbers = fap_list(faps, MAX_TRACKS)
        modes = [coarticulation, not coarticulation] if compare else [coarticulation]
        utts = [say(session.model, text, lang=lang, fps=fps, coarticulation=c) for c in modes]
        lo, hi = session.model.bounds
        vals = np.concatenate([u.values[:, numbers] for u in utts])
        vmin, vmax = min(0.0, float(vals.min())), max(0.0, float(vals.max()))
        if vmax - vmin < 1.0:
            vmax = vmin + 1.0
        shown = _ascii_text(text)
        layer = Layer(f"{self.title}: {shown}", [], n_viewports=len(utts),
                      titles=[f"{'co-articulated' if c else 'plain ramps'}: {shown}"
                              for c in modes])
        for v, utt in enumerate(utts):
            self._chart(layer, v, utt, numbers, (lo, hi), (vmin, vmax), labels)
        first = utts[0]
        layer.table = first.phoneme_rows()
        layer.notes = [f"{first.voice}: {first.duration_ms:.0f} ms, {len(first.frames)} frames "
                       f"at {fps:g} fps; values {vmin:.0f}..{vmax:.0f} FAPU"]
        return layer

    @staticmethod
    def _chart(layer: Layer, viewport: int, utt, numbers: list[int],
               bounds: tuple[np.ndarray, np.ndarray], vrange: tuple[float, float],
               labels: bool) -> None:
        """Add one chart (tracks, frame, ticks, labels) to ``layer`` in ``viewport``."""
        lo, hi = bounds
        c, r = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        x0, x1 = c[0] + AREA[0] * r, c[0] + AREA[1] * r
        y0, y1 = c[1] + AREA[2] * r, c[1] + AREA[3] * r
        z = c[2]
        vmin, vmax = vrange
        span = max(utt.duration_ms, 1.0)

        def at(t: np.ndarray, v: np.ndarray) -> np.ndarray:
            x = x0 + (np.asarray(t) / span) * (x1 - x0)
            y = y0 + (np.asarray(v) - vmin) / (vmax - vmin) * (y1 - y0)
            return np.column_stack([x, y, np.full(len(x), z)])

        # the tracks, and the legend's line samples drawn in the same categories (colours)
        names = [f"{f} {mpeg4.fap(f).name}" for f in numbers]
        step = (x1 - x0) / LEGEND_COLUMNS
        samples = []
        for k in range(len(numbers)):
            lx = x0 + (k % LEGEND_COLUMNS) * step
            ly = c[1] + (LEGEND_Y - LEGEND_ROW * (k // LEGEND_COLUMNS)) * r
            samples.append(np.array([[lx, ly, z], [lx + LEGEND_LINE * r, ly, z]]))
        tracks = polylines([at(utt.times_ms, utt.values[:, f]) for f in numbers] + samples)
        n = len(utt.times_ms)
        tracks.point_data["FAP"] = np.concatenate(
            [np.full(n, k + 1) for k in range(len(numbers))]
            + [np.full(2, k + 1) for k in range(len(numbers))])
        layer.meshes.append(LayerMesh(tracks, scalars="FAP",
                                      categories={k + 1: t for k, t in enumerate(names)},
                                      line_width=3.0, viewport=viewport, smooth_shading=False,
                                      show_scalar_bar=False))
        layer.labels.append(Label(np.array([p[1] + [0.02 * r, 0.0, 0.0] for p in samples]),
                                  names, viewport=viewport))
        frame = polylines([at(np.array([0.0, span, span, 0.0, 0.0]),
                           np.array([vmin, vmin, vmax, vmax, vmin])),
                        at(np.array([0.0, span]), np.zeros(2))])
        layer.meshes.append(LayerMesh(frame, color=FRAME_COLOR, line_width=1.5,
                                      viewport=viewport, smooth_shading=False))
        tick = 0.04 * (y1 - y0)
        edges = sorted({u.start_ms for u in utt.units} | {u.end_ms for u in utt.units})
        grid = [np.array([[p[0], y0 - tick, z], [p[0], y0, z]])
                for p in at(np.array(edges), np.full(len(edges), vmin))]
        if grid:
            layer.meshes.append(LayerMesh(polylines(grid), color=GRID_COLOR, line_width=1.0,
                                          viewport=viewport, smooth_shading=False))
        closures = [u.centre_ms for u in utt.units if u.klass == "bilabial"]
        if closures:
            marks = [np.array([[p[0], y0, z], [p[0], y1, z]])
                     for p in at(np.array(closures), np.full(len(closures), vmin))]
            layer.meshes.append(LayerMesh(polylines(marks), color=CLOSURE_COLOR, line_width=1.0,
                                          opacity=0.5, viewport=viewport, smooth_shading=False))
        if not labels:
            return
        speech = [u for u in utt.units if not u.is_pause]
        texts = [f"{u.phoneme}\n{u.group.split('_')[0] if u.group else u.viseme}"
                 for u in speech]
        rows = np.arange(len(speech)) % 2  # alternate two rows so neighbours do not overlap
        pts = at(np.array([u.centre_ms for u in speech]), np.full(len(speech), vmin))
        pts[:, 1] -= tick * (2.5 + 3.0 * rows)
        layer.labels.append(Label(pts, texts, viewport=viewport))
        ends = at(np.array([0.0, span]), np.array([vmax, vmax]))
        ends[:, 1] += tick
        layer.labels.append(Label(
            np.vstack([at(np.array([0.0]), np.array([0.0])), ends]),
            ["0 FAPU", f"{vmax:.0f} FAPU  (0 ms)", f"{span:.0f} ms"], color="dimgray",
            viewport=viewport))
