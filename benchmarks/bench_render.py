"""Rendering speed: frames per second of an animated ~20k-vertex face at 640x480, offscreen.

Times, in the same run and on the same skin (generic-b, 15.5k skin vertices plus
eyeballs, teeth and tongue; optionally subdivided towards 20k+):

- ``workbench`` animation loop: pose the rig for a frame, update the meshes' points in
  place, render and read the image back (what ``facewb animate`` does per frame);
- baseline: a bare PyVista plotter re-rendering one static sphere of the same vertex count
  and reading the image back (the floor set by VTK/Mesa on this machine);

and prints ms/frame, frames per second and the ratio workbench / baseline.

    python benchmarks/bench_render.py [--frames 60] [--size 640x480]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import numpy as np  # noqa: E402
import pyvista as pv  # noqa: E402

from workbench import render  # noqa: E402
from workbench.animation.fap import frame_from_values  # noqa: E402
from workbench.animation.rig import build_rig  # noqa: E402
from workbench.datasets import resolve_model  # noqa: E402


def time_workbench(model, frames, size) -> float:
    rig = build_rig(model)
    pl = render.make_plotter(size)
    try:
        meshes = render.add_model(pl, model)
        render.set_view(pl, model, "front")
        render.snapshot(pl)  # warm-up: first render compiles shaders
        t = time.perf_counter()
        for f in frames:
            posed = rig.pose(f)
            for name, mesh in meshes.items():
                mesh.points = posed[name]
            pl.render()
            render.snapshot(pl)
        return (time.perf_counter() - t) / len(frames)
    finally:
        pl.close()


def time_baseline(n_vertices: int, n_frames: int, size) -> float:
    res = int(np.sqrt(n_vertices / 2))
    sphere = pv.Sphere(theta_resolution=2 * res, phi_resolution=res)
    pl = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        pl.add_mesh(sphere, smooth_shading=True)
        pl.screenshot(return_img=True)
        t = time.perf_counter()
        for _ in range(n_frames):
            pl.render()
            pl.screenshot(return_img=True)
        return (time.perf_counter() - t) / n_frames
    finally:
        pl.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--size", default="640x480")
    args = ap.parse_args()
    size = render.parse_size(args.size)
    model = resolve_model("generic-b")
    n = sum(p.n_vertices for p in model.parts.values())
    frames = [frame_from_values({"open_jaw": 400 * np.sin(k / 5) ** 2,
                                 "raise_l_cornerlip": 200 * np.sin(k / 7),
                                 "raise_r_cornerlip": 200 * np.sin(k / 7),
                                 "head_yaw": 8000 * np.sin(k / 11)}, number=k)
              for k in range(args.frames)]
    wb = time_workbench(model, frames, size)
    base = time_baseline(n, args.frames, size)
    print(f"{model.name}: {model.skin.n_vertices} skin vertices, {n} in all parts, "
          f"{size[0]}x{size[1]}, {args.frames} frames")
    print(f"  workbench animate loop : {wb * 1e3:7.1f} ms/frame  {1 / wb:6.1f} fps")
    print(f"  baseline static sphere : {base * 1e3:7.1f} ms/frame  {1 / base:6.1f} fps"
          f"  ({n} vertices)")
    print(f"  ratio workbench / baseline: {wb / base:.2f}")


if __name__ == "__main__":
    main()
