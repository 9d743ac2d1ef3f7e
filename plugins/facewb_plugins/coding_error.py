"""What the MPEG-4 FAP coder does to a stream: original vs decoded trajectories, the error,
and the face at the worst frame."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyvista as pv

from workbench import mpeg4
from workbench.animation.fap import FapSequence, FapStream, frame_from_values, iter_held
from workbench.view.plugin import Label, Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import fap_list, polylines

DEFAULT_FAPS = "3,4,5,12"
MAX_TRACKS = 6
#: Chart area around the face's centre in units of its bounding-sphere radius (left, right,
#: bottom, top) for the trajectories, and the error strip below them.
AREA = (-0.6, 0.6, 0.0, 0.8)
ERROR_AREA = (-0.6, 0.6, -0.5, -0.15)
#: Legend: first row below the centre, row spacing, line sample length (radius units).
LEGEND_Y, LEGEND_ROW, LEGEND_LINE, LEGEND_COLUMNS = -0.62, 0.11, 0.08, 2
FRAME_COLOR = (0.35, 0.35, 0.35)
#: The demo stream: visemes (visemes.csv numbers) in turn, each reached in RAMP frames and
#: held HOLD frames, at 25 fps.
DEMO_VISEMES = (0, 10, 1, 12, 0, 13, 4, 11, 0)
RAMP, HOLD = 5, 4


def demo_sequence() -> FapSequence:
    """A 25 fps viseme sequence from the standard's viseme table (integers, FAPU)."""
    m = mpeg4.library.viseme_matrix()
    keys = [m[v] for v in DEMO_VISEMES]
    rows = []
    for a, b in zip(keys, keys[1:], strict=False):
        for t in range(RAMP):
            rows.append(np.rint(a + (b - a) * (t / RAMP)))
        rows += [b] * HOLD
    used = np.flatnonzero(np.abs(np.array(rows)).max(axis=0) > 0)
    frames = [frame_from_values({int(k): float(r[k]) for k in used if k >= 3}, number=i)
              for i, r in enumerate(rows)]
    return FapSequence(FapStream("2.1", "viseme-demo", 25.0, len(frames), 0), frames)



class CodingError:
    """Per FAP, the original and the decoded trajectory of a FAP stream and their difference.

    The stream (a ``.fap`` file, or a built-in viseme sequence) is coded as an MPEG-4 FBA
    stream with the chosen fap_quant (step = the FAP's quant step x fap_quant) and decoded
    again. Left view: one colour per FAP, the original as a line and the decoded values as
    dots (FAPU against frames); below, the error decoded - original of each FAP, which stays
    within half a step. Right view: the face at the frame where the error is largest, posed
    with the decoded values and coloured by how far each skin vertex is from where the
    original values put it (model units). The table has a row per FAP shown: quant step,
    max and RMS error (FAPU); the notes give the bit rate.

    Why it matters: it shows what a bit rate costs on a face -- whether the error of a
    coarse quantiser is visible at the lips, and which FAPs it hits.
    """

    name = "coding-error"
    title = "FAP coding error"
    description = ("Original vs decoded FAP trajectories of an MPEG-4 FBA stream at a chosen "
                   "fap_quant, the error, and the face at the worst frame.")
    gallery = {"model": "generic-a", "params": {"quant": 16}, "view": "front"}
    parameters = (
        Param("file", "file", "", "the .fap file (empty: a built-in viseme sequence)"),
        Param("quant", "int", 8, "fap_quant 0..31 (step = quant step x fap_quant)",
              minimum=0, maximum=31),
        Param("faps", "str", DEFAULT_FAPS, f"FAP numbers or names to plot, comma-separated "
                                           f"(1 to {MAX_TRACKS})"),
        Param("auto_mask", "bool", False, "let the encoder drop FAPs it can hold or mirror"),
    )

    def compute(self, session: Any, file: str = "", quant: int = 8, faps: str = DEFAULT_FAPS,
                auto_mask: bool = False) -> Layer:
        """The layer (see the class docstring)."""
        from workbench.animation.fapfile import read_fap
        from workbench.coding.decode import decode
        from workbench.coding.encode import EncodeOptions, encode
        from workbench.coding.report import coding_report, error_matrix

        numbers = fap_list(faps, MAX_TRACKS)
        seq = read_fap(Path(file)) if file else demo_sequence()
        if not len(seq):
            raise PluginParamError(f"parameter file: {file} has no frames")
        enc = encode(seq, EncodeOptions(quant=quant, auto_mask=auto_mask, fps=25.0))
        dec = decode(enc.data)
        rep = coding_report(seq, enc, dec)
        err, used = error_matrix(seq, dec)
        orig = np.stack([f.values for f in iter_held(seq.frames)])
        back = np.stack([f.values for f in iter_held(dec.frames)])
        worst = int(np.argmax(err[:, used].max(axis=1))) if used.any() else 0

        layer = Layer(f"{self.title}: fap_quant {quant}", [], n_viewports=2,
                      titles=[f"FAPs over {len(seq)} frames: original (lines), decoded "
                              "(dots), error below",
                              f"decoded face at frame {seq.frames[worst].number} (worst)"])
        self._chart(layer, session.model.bounds, numbers, orig, back, worst)
        self._face(layer, session, seq, dec, worst)
        layer.table = [{"FAP": k, "name": mpeg4.fap(k).name,
                        "step (FAPU)": mpeg4.fap(k).quant_step * quant if quant else 1,
                        "max error (FAPU)": float(err[:, k].max()),
                        "RMS error (FAPU)": float(np.sqrt(np.mean(err[:, k] ** 2)))}
                       for k in map(int, np.flatnonzero(used))]
        layer.notes = [f"{rep['kbit_s']:.2f} kbit/s at {enc.fps:g} fps, "
                       f"{rep['bits_per_frame']:.1f} bits per frame, {rep['intra_frames']} intra "
                       f"frames; lip RMS error {rep['lip_rms_error_fapu'] or 0:.2f} FAPU"]
        return layer

    @staticmethod
    def _chart(layer: Layer, bounds, numbers: list[int], orig: np.ndarray, back: np.ndarray,
               worst: int) -> None:
        lo, hi = bounds
        c, r = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        z = c[2]
        n = len(orig)
        t = np.arange(n, dtype=float)

        def mapper(area, vmin, vmax):
            x0, x1 = c[0] + area[0] * r, c[0] + area[1] * r
            y0, y1 = c[1] + area[2] * r, c[1] + area[3] * r

            def at(tt, v):
                x = x0 + np.asarray(tt) / max(n - 1, 1) * (x1 - x0)
                y = y0 + (np.asarray(v) - vmin) / (vmax - vmin) * (y1 - y0)
                return np.column_stack([x, y, np.full(len(x), z)])
            return at

        vals = np.concatenate([orig[:, numbers], back[:, numbers]])
        vmin, vmax = min(0.0, float(vals.min())), max(0.0, float(vals.max()))
        vmax = vmax if vmax - vmin >= 1 else vmin + 1
        at = mapper(AREA, vmin, vmax)
        diff = back[:, numbers] - orig[:, numbers]
        emax = max(float(np.abs(diff).max()), 0.5)
        at_err = mapper(ERROR_AREA, -emax, emax)
        names = {k + 1: f"{f} {mpeg4.fap(f).name}" for k, f in enumerate(numbers)}
        width = (AREA[1] - AREA[0]) * r / LEGEND_COLUMNS
        samples = []
        for k in range(len(numbers)):
            lx = c[0] + AREA[0] * r + (k % LEGEND_COLUMNS) * width
            ly = c[1] + (LEGEND_Y - LEGEND_ROW * (k // LEGEND_COLUMNS)) * r
            samples.append(np.array([[lx, ly, z], [lx + LEGEND_LINE * r, ly, z]]))
        lines = polylines([at(t, orig[:, f]) for f in numbers]
                       + [at_err(t, diff[:, k]) for k in range(len(numbers))] + samples)
        lines.point_data["FAP"] = np.concatenate(
            [np.tile(np.repeat(np.arange(1, len(numbers) + 1), n), 2),
             np.repeat(np.arange(1, len(numbers) + 1), 2)])
        layer.labels.append(Label(np.array([p[1] + [0.02 * r, 0.0, 0.0] for p in samples]),
                                  list(names.values())))
        layer.meshes.append(LayerMesh(lines, scalars="FAP", categories=names, line_width=2.5,
                                      show_scalar_bar=False, smooth_shading=False))
        dots = pv.PolyData(np.concatenate([at(t, back[:, f]) for f in numbers]))
        dots.point_data["FAP"] = np.repeat(np.arange(1, len(numbers) + 1), n)
        layer.meshes.append(LayerMesh(dots, scalars="FAP", categories=names, style="points",
                                      point_size=5.0, show_scalar_bar=False))
        frames = polylines([at(np.array([0, n - 1, n - 1, 0, 0]),
                            np.array([vmin, vmin, vmax, vmax, vmin])),
                         at_err(np.array([0, n - 1]), np.zeros(2)),
                         at(np.array([worst, worst]), np.array([vmin, vmax]))])
        layer.meshes.append(LayerMesh(frames, color=FRAME_COLOR, line_width=1.0,
                                      smooth_shading=False))
        layer.labels.append(Label(np.vstack([at(np.array([0]), np.array([vmax])),
                                             at_err(np.array([0]), np.array([emax]))]),
                                  [f"{vmax:.0f} FAPU", f"error +/-{emax:.1f} FAPU"],
                                  color="dimgray"))

    @staticmethod
    def _face(layer: Layer, session: Any, seq: FapSequence, dec, worst: int) -> None:
        held_in = list(iter_held(seq.frames))[worst]
        held_out = list(iter_held(dec.frames))[worst]
        want = session.pose(frame=held_in)
        got = session.pose(frame=held_out)
        for name, part in session.model.parts.items():
            mesh = pv.PolyData.from_regular_faces(np.asarray(got[name]), np.asarray(part.faces))
            if part.role == "skin":
                d = np.linalg.norm(np.asarray(got[name]) - np.asarray(want[name]), axis=1)
                mesh.point_data["error"] = d
                top = float(d.max())
                layer.meshes.append(LayerMesh(
                    mesh, scalars="error", cmap="Reds", clim=(0.0, top if top > 0 else 1.0),
                    scalar_bar_title="decoded - original (model units)", viewport=1))
            else:
                layer.meshes.append(LayerMesh(mesh, color=(0.8, 0.8, 0.8), viewport=1))
