"""Render ``docs/img/web-lod.png`` for docs/web.md ("Speed"): the web page's interactive
picture of generic-b drawn from the full meshes and from their coarse twins
(``workbench.view.lod``), as the page shows it (rendered at half the view's size, stretched
over the view), and the twin's triangles with the colour edges kept at full resolution.

Each panel says its triangle count and the median CPU time of its render (20 renders,
Mesa llvmpipe); the figures depend on the machine. Run:
``.venv/bin/python docs/make_lod_figure.py``.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from workbench.app.workspace import Workspace
from workbench.view.lod import colour_edges
from workbench.view.render import window_pixels

HERE = Path(__file__).resolve().parent
VIEW = (620, 540)  # the page's view at 1280x800
SMALL = (310, 270)  # the interactive picture
#: A lively pose: jaw open, lip corners raised, brows raised (FAPU).
FAPS = {3: 400.0, 12: 150.0, 13: 150.0, 31: 100.0, 32: 100.0, 33: 80.0, 34: 80.0}


def _render(rw, coarse, ws) -> tuple[np.ndarray, float]:
    """The window's picture and the median CPU time of its render (ms)."""
    times = []
    for _ in range(20):
        with ws.drawn_coarse(coarse):
            rw.Modified()
            t = time.process_time()
            rw.Render()
            times.append(1000 * (time.process_time() - t))
    with ws.drawn_coarse(coarse):
        rw.Render()
    return window_pixels(rw)[:, :, :3], statistics.median(times)


def _titled(image: Image.Image, text: str) -> Image.Image:
    font = ImageFont.load_default(size=17)
    ImageDraw.Draw(image).multiline_text((12, 10), text, fill=(0, 0, 0), font=font, spacing=4)
    return image


def _wire(ws) -> Image.Image:
    """The twin's triangles (grey) and its colour-edge triangles (red), close to the eyes."""
    import pyvista as pv

    twin = ws._coarse.twins[0]
    tris = np.asarray(twin.coarse.faces).reshape(-1, 4)[:, 1:]
    edge = colour_edges(tris, np.asarray(twin.coarse.point_data["rgb"]) / 255.0)
    pl = pv.Plotter(off_screen=True, window_size=list(VIEW))
    pl.set_background("white")
    faces = lambda t: np.hstack([np.full((len(t), 1), 3), t]).ravel()  # noqa: E731
    pl.add_mesh(pv.PolyData(twin.coarse.points, faces(tris[~edge])), color="#d9d9d9",
                show_edges=True, edge_color="#606060", line_width=0.6)
    pl.add_mesh(pv.PolyData(twin.coarse.points, faces(tris[edge])), color="#f4a6a6",
                show_edges=True, edge_color="#b71c1c", line_width=0.6)
    pl.camera_position = ws.plotter.camera_position
    pl.camera.zoom(1.6)
    try:
        return Image.fromarray(pl.screenshot(return_img=True))
    finally:
        pl.close()


def main() -> int:
    ws = Workspace("generic-b", size=VIEW)
    try:
        ws.set_faps(FAPS)
        ws.draw()
        rw = ws.plotter.render_window
        full, full_ms = _render(rw, False, ws)
        rw.SetSize(*SMALL)
        small, small_ms = _render(rw, False, ws)
        twin, twin_ms = _render(rw, True, ws)
        rw.SetSize(*VIEW)
        n_full = ws._meshes[ws.model.skin.name].n_cells
        n_twin = ws._coarse.twins[0].coarse.n_cells
        diff = np.abs(twin.astype(float) - small.astype(float)).mean()
        stretch = lambda a: Image.fromarray(a).resize(VIEW, Image.BILINEAR)  # noqa: E731
        panels = [
            _titled(Image.fromarray(full), f"at rest: full size {VIEW[0]}x{VIEW[1]}\n"
                    f"skin {n_full} triangles, render {full_ms:.0f} ms CPU"),
            _titled(stretch(small), f"interactive, full meshes ({SMALL[0]}x{SMALL[1]})\n"
                    f"skin {n_full} triangles, render {small_ms:.0f} ms CPU"),
            _titled(stretch(twin), f"interactive, coarse twins ({SMALL[0]}x{SMALL[1]})\n"
                    f"skin {n_twin} triangles, render {twin_ms:.0f} ms CPU\n"
                    f"mean difference {diff:.2f} grey levels"),
            _titled(_wire(ws), "the skin's twin: colour edges (red)\nkept at full resolution"),
        ]
    finally:
        ws.close()
    sheet = Image.new("RGB", (2 * VIEW[0], 2 * VIEW[1]), "white")
    for k, panel in enumerate(panels):
        sheet.paste(panel, ((k % 2) * VIEW[0], (k // 2) * VIEW[1]))
    out = HERE / "img" / "web-lod.png"
    tmp = out.with_suffix(".tmp.png")
    sheet.save(tmp)
    tmp.replace(out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
