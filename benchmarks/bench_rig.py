"""Speed of the rig (workbench.animation.rig): build time and time per frame, against baselines.

Meshes: the synthetic slit face of the tests (``tests/unit/slit_face.py``: a face-like
height field with a slit mouth, eye holes, eyeballs, teeth and tongue) generated at
1.0 mm and 0.45 mm spacing, about 20k and 100k skin vertices, plus the embedded
``generic-b`` model when it is installed. Frames: 200 held frames cycling through
the library's visemes and expressions with some low-level FAPs and head and eye
rotations on top.

Build: ``build_rig`` from scratch (rig cache off, best of 3) and from the rig cache
(a temporary cache folder), next to the floor measured in the same run — one
``sibson_coordinates`` call on all skin vertices with all the rig's sites — as a ratio,
in wall-clock time and in process CPU time (all threads; steadier on a shared machine),
with the load average and the kernel threads the build used (one when the load says the
other core is busy, see ``workbench.geometry.sibson.kernel_threads``).
Goal (idle 2-core machine): generic-b <= 0.3 s, the 96k-vertex face (0.45 mm) <= 1 s.

Per frame it times, in the same run:

- ``rig.pose(motion)``: the sparse product ``V + W @ D`` plus the rigid part
  transforms and the head rotation (the motion precomputed);
- ``rig.pose(frame)``: the full pose including FAP arithmetic (viseme/expression
  blending, motion);
- baseline 1: the same skin product with W as a dense (n, K) numpy matrix;
- baseline 2: a naive per-vertex Python loop over the dense rows.

and prints milliseconds and the ratios baseline / rig. Goal: <= 0.3 ms per frame
(pose of a motion) at 20k skin vertices. Each frame's result is dropped before the
next, as in playback; the best of five passes over the frames counts. The load
average is printed before and after: the machine is shared.

    python benchmarks/bench_rig.py [--frames 200] [--sizes 1.0 0.45] [--build-only]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "unit"))  # the synthetic face of the tests

from slit_face import slit_face  # noqa: E402
from timing import best_of  # noqa: E402

from workbench.animation.fap import ExpressionParam, VisemeParam, frame_from_values, iter_held  # noqa: E402
from workbench.animation.rig import build_rig  # noqa: E402
from workbench.geometry.sibson import kernel_threads, sibson_coordinates  # noqa: E402


def frames(n: int, seed: int = 0):
    """n held frames: visemes and expressions cycling, some FAPs and rotations on top."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        low = {int(k): float(rng.integers(-150, 150)) for k in
               rng.choice([4, 5, 8, 9, 12, 13, 19, 20, 31, 32, 33, 34, 41, 42, 59, 60], 6)}
        low.update({48: 3000.0 * np.sin(i / 9), 49: 5000.0 * np.sin(i / 13),
                    23: 8000.0 * np.sin(i / 7), 24: 8000.0 * np.sin(i / 7)})
        out.append(frame_from_values(
            low, number=i, viseme=VisemeParam(i % 15, (i + 1) % 15, int(rng.integers(0, 64))),
            expression=ExpressionParam(1 + i % 6, int(rng.integers(0, 64)))))
    return list(iter_held(out))


def play(fn, items) -> None:
    """Call ``fn`` on each item and drop the result, as a player does (a list of all
    results would time the allocation of fresh pages for every frame instead)."""
    for x in items:
        fn(x)


def wall_and_cpu(fn, repeat: int) -> tuple[float, float]:
    """Best wall-clock and best process CPU time (all threads) of ``repeat`` runs, seconds:
    on a loaded machine the CPU time says what the work costs, the wall time what a user
    waits."""
    wall, cpu = [], []
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return min(wall), min(cpu)


def bench(model, held, label: str, build_only: bool = False) -> None:
    os.environ["FACEWB_CACHE"] = "off"
    rig = build_rig(model)
    load = os.getloadavg()[0]
    threads = kernel_threads()
    build, build_cpu = wall_and_cpu(lambda: build_rig(model), repeat=3)
    floor, floor_cpu = wall_and_cpu(lambda: sibson_coordinates(rig.sites, model.skin.vertices),
                                    repeat=3)
    if build_only:
        print(f"\n{label}: {model.skin.n_vertices} skin vertices (load {load:.2f}, "
              f"{threads} kernel threads)")
        print(f"  build_rig (no cache)           {build:8.3f} s   "
              f"ratio {build / floor:5.1f}x the floor; cpu {build_cpu:.3f} s, "
              f"{build_cpu / floor_cpu:.1f}x")
        print(f"  floor: one sibson_coordinates  {floor:8.3f} s   ({len(rig.sites)} sites); "
              f"cpu {floor_cpu:.3f} s")
        print(f"  load average now               {os.getloadavg()[0]:8.2f}")
        return
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.update(FACEWB_CACHE="on", FACEWB_CACHE_DIR=tmp)
        build_rig(model)  # writes the entry
        cached = best_of(lambda: build_rig(model), repeat=3)
    n = model.skin.n_vertices
    motions = [rig.motion(f) for f in held]
    V = model.skin.vertices
    Wd = rig.W.toarray()
    Ds = [m.displacement for m in motions]
    nf = len(held)

    t_motion = best_of(lambda: play(rig.pose, motions), repeat=5) / nf
    t_frame = best_of(lambda: play(rig.pose, held), repeat=5) / nf
    t_sparse = best_of(lambda: play(lambda D: V + rig.W @ D, Ds), repeat=5) / nf
    t_dense = best_of(lambda: play(lambda D: V + Wd @ D, Ds), repeat=5) / nf

    def naive(D):
        out = np.empty_like(V)
        for i in range(n):
            out[i] = V[i] + Wd[i] @ D
        return out

    few = Ds[:2]
    t_naive = best_of(lambda: play(naive, few), repeat=1) / len(few)
    # The sparse product and the loop agree (the baselines compute the same thing).
    assert np.allclose(naive(Ds[0]), V + rig.W @ Ds[0])

    total = sum(p.n_vertices for p in model.parts.values())
    print(f"\n{label}: {n} skin vertices ({total} in all parts), "
          f"W nnz {rig.W.nnz} ({rig.W.nnz / n:.1f} per vertex); load {load:.2f} at the "
          f"build, {threads} kernel threads")
    print(f"  build_rig (no cache)           {build:8.3f} s   "
          f"ratio {build / floor:5.1f}x the floor; cpu {build_cpu:.3f} s, "
          f"{build_cpu / floor_cpu:.1f}x")
    print(f"  floor: one sibson_coordinates  {floor:8.3f} s   "
          f"({len(rig.sites)} sites, {n} queries); cpu {floor_cpu:.3f} s")
    print(f"  build_rig from the rig cache   {cached:8.3f} s")
    print(f"  pose(motion)   per frame       {1e3 * t_motion:8.3f} ms  "
          f"ratio dense/pose {t_dense / t_motion:5.1f}x, loop/pose {t_naive / t_motion:5.0f}x")
    print(f"  pose(frame)    per frame       {1e3 * t_frame:8.3f} ms  (incl. FAP arithmetic)")
    print(f"  skin V + W @ D (sparse)        {1e3 * t_sparse:8.3f} ms")
    print(f"  baseline dense W @ D           {1e3 * t_dense:8.3f} ms  "
          f"ratio {t_dense / t_sparse:6.1f}x the sparse product")
    print(f"  baseline per-vertex loop       {1e3 * t_naive:8.1f} ms  "
          f"ratio {t_naive / t_sparse:6.0f}x the sparse product")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--sizes", type=float, nargs="+", default=[1.0, 0.45],
                    help="grid spacings of the synthetic face in mm")
    ap.add_argument("--build-only", action="store_true",
                    help="time the rig builds (and their floor) only, no frames")
    args = ap.parse_args()
    print("load average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))
    held = frames(args.frames)
    os.environ["FACEWB_CACHE"] = "off"
    build_rig(slit_face(4.0))  # warm up (numba kernel load)
    try:
        from workbench.datasets import resolve_model

        for name in ("generic-a", "generic-b"):
            bench(resolve_model(name), held, name, args.build_only)
    except ImportError as exc:  # the datasets are optional for this script
        print(f"generic faces skipped: {exc}")
    for h in args.sizes:
        bench(slit_face(h, "alt"), held, f"slit face at {h} mm", args.build_only)
    print("\nload average (1, 5, 15 min): {:.2f} {:.2f} {:.2f}".format(*os.getloadavg()))


if __name__ == "__main__":
    main()
