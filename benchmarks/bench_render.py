"""Rendering speed: ``facewb animate``'s frame rate at 640x480 against bare VTK loops, offscreen.

Times, in the same run, on generic-b (15.5k skin vertices plus eyeballs, teeth and tongue):

- ``animate --antialias none`` (the default) and ``fxaa``:
  :func:`workbench.view.render.animate` writing an MP4 of the frames (pose the rig in a
  second thread, update the meshes' points and normals in place, render without or with
  FXAA, read the image back, encode with H.264 in a third: everything ``facewb animate``
  does per frame);
- ``bare VTK, no MSAA``: a plotter with the workbench's lights re-rendering one static
  sphere of the same vertex count and reading the image back, multisampling off (the
  floor set by VTK/Mesa on this machine; PyVista's default five-light kit would add
  about half again);
- ``bare VTK, MSAA``: the same with PyVista's default multisampling (8 samples), the
  quality of the stills.

and prints ms/frame, frames per second and the ratios. Goal: animate >= 30 fps at 640x480
on an idle 2-core machine. The load average is printed before and after: the machine is
shared.

    python benchmarks/bench_render.py [--frames 120] [--size 640x480]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402
import pyvista as pv  # noqa: E402

from workbench.animation.fap import frame_from_values  # noqa: E402
from workbench.animation.rig import build_rig  # noqa: E402
from workbench.datasets import resolve_model  # noqa: E402
from workbench.view import render  # noqa: E402


def time_animate(rig, frames, size, **options) -> float:
    """Seconds per frame of :func:`render.animate` to an MP4 (after a short warm-up run)."""
    with tempfile.TemporaryDirectory() as tmp:
        render.animate(rig, frames[:5], Path(tmp) / "warm.mp4", size=size, progress=False)
        t = time.perf_counter()
        render.animate(rig, frames, Path(tmp) / "out.mp4", size=size, progress=False, **options)
        return (time.perf_counter() - t) / len(frames)


def time_bare(n_vertices: int, n_frames: int, size, multi_samples: int | None) -> float:
    """Seconds per frame of render + read-back of a static sphere of ``n_vertices``."""
    res = int(np.sqrt(n_vertices / 2))
    sphere = pv.Sphere(theta_resolution=2 * res, phi_resolution=res)
    pl = render.make_plotter(size)
    if multi_samples is not None:
        pl.ren_win.SetMultiSamples(multi_samples)  # before the first render
    try:
        pl.add_mesh(sphere, smooth_shading=True, specular=0.15, specular_power=12.0)
        render.snapshot(pl)
        t = time.perf_counter()
        for _ in range(n_frames):
            pl.render()
            render.snapshot(pl)
        return (time.perf_counter() - t) / n_frames
    finally:
        pl.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--size", default="640x480")
    args = ap.parse_args()
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    size = render.parse_size(args.size)
    model = resolve_model("generic-b")
    rig = build_rig(model)
    n = sum(p.n_vertices for p in model.parts.values())
    frames = [frame_from_values({"open_jaw": 400 * np.sin(k / 5) ** 2,
                                 "raise_l_cornerlip": 200 * np.sin(k / 7),
                                 "raise_r_cornerlip": 200 * np.sin(k / 7),
                                 "head_yaw": 8000 * np.sin(k / 11)}, number=k)
              for k in range(args.frames)]
    runs = {f"animate --antialias {aa}": time_animate(rig, frames, size, antialias=aa)
            for aa in ("none", "fxaa")}
    bare = time_bare(n, args.frames, size, 0)
    msaa = time_bare(n, args.frames, size, None)
    print(f"{model.name}: {model.skin.n_vertices} skin vertices, {n} in all parts, "
          f"{size[0]}x{size[1]}, {args.frames} frames (MP4, encoding included)")
    for label, wb in runs.items():
        print(f"  {label:27s}: {wb * 1e3:7.1f} ms/frame  {1 / wb:6.1f} fps"
              f"  ratio to bare {wb / bare:.2f}")
    print(f"  {'bare VTK loop, no MSAA':27s}: {bare * 1e3:7.1f} ms/frame  {1 / bare:6.1f} fps")
    print(f"  {f'bare VTK loop, MSAA ({pv.global_theme.multi_samples}x)':27s}: {msaa * 1e3:7.1f} "
          f"ms/frame  {1 / msaa:6.1f} fps")
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
