"""Speed of exact Sibson coordinates (workbench.geometry.sibson) against baselines, same run.

Sites: 84 face-like feature points (an ellipsoid cap, mirror-symmetric like a real
face, so the triangulation has co-circular ties) plus the enclosing cage of the
head. Queries: head-surface points (where mesh vertices are). Prints microseconds
per query for 10k and the requested number of queries, the first-call time (numba
cache load, and a cold compile in a subprocess with an empty cache), and ratios
against (i) the brute-force Voronoi-volume reference on a few hundred queries and
(ii) scipy's thin-plate RBFInterpolator fitted on the same sites.

    python benchmarks/bench_sibson.py [--queries 100000] [--oracle-queries 200]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from timing import best_of

COLD = """
import time, numpy as np
t = time.perf_counter()
from workbench.geometry.sibson import sibson_coordinates
p = np.random.default_rng(0).random((30, 3))
sibson_coordinates(p, p.mean(0)[None])
print(time.perf_counter() - t)
"""


def face_sites(seed: int = 0) -> np.ndarray:
    """84 points on an ellipsoid cap in mm, left/right mirror pairs."""
    rng = np.random.default_rng(seed)
    th = rng.uniform(0.0, 1.0, 42)
    ph = rng.uniform(-0.5 * np.pi, 0.5 * np.pi, 42)
    half = np.c_[
        75 * np.sin(th) * np.abs(np.cos(ph)) + 1.0, 110 * np.sin(th) * np.sin(ph), 95 * np.cos(th)
    ]
    return np.vstack([half, half * [-1, 1, 1]])


def head_points(n: int, seed: int = 1) -> np.ndarray:
    """n points on the front two thirds of a head-sized ellipsoid, +-2 mm."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(n, 3))
    u[:, 2] = np.abs(u[:, 2]) - 0.3 * np.abs(u[:, 2]).mean()
    u /= np.linalg.norm(u, axis=1)[:, None]
    return u * [75.0, 110.0, 95.0] + rng.normal(scale=2.0, size=(n, 3))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--queries", type=int, default=100_000, help="large query count")
    ap.add_argument("--oracle-queries", type=int, default=200, help="brute-force sample")
    ap.add_argument("--no-cold", action="store_true", help="skip the cold-compile subprocess")
    args = ap.parse_args()

    t0 = time.perf_counter()
    import numba
    from scipy.interpolate import RBFInterpolator

    from workbench.geometry.cage import enclosing_cage
    from workbench.geometry.sibson import (
        sibson_coordinates,
        sibson_coordinates_bruteforce,
        triangulate,
    )

    fps = face_sites()
    q_all = head_points(args.queries)
    sites = np.vstack([fps, enclosing_cage(np.vstack([fps, q_all]))])
    print(
        f"sites: {len(fps)} feature points + {len(sites) - len(fps)} cage points; "
        f"threads: {numba.get_num_threads()}"
    )

    t = time.perf_counter()
    tri = triangulate(sites)
    t_tri = time.perf_counter() - t
    t = time.perf_counter()
    sibson_coordinates(sites, q_all[:10], tri=tri)
    t_first = time.perf_counter() - t
    print(
        f"triangulate: {t_tri * 1e3:.1f} ms ({tri.nsimplex} tetrahedra); first call "
        f"(numba cache load or compile, + tables): {t_first:.2f} s"
    )
    if not args.no_cold:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            out = subprocess.run(
                [sys.executable, "-c", COLD], env=env, capture_output=True, text=True, check=True
            )
        print(f"cold compile (empty numba cache, import + first call): {float(out.stdout):.2f} s")

    results = {}
    for n in sorted({min(10_000, args.queries), args.queries}):
        q = q_all[:n]
        dt = best_of(lambda q=q: sibson_coordinates(sites, q, tri=tri))
        results[n] = dt / n * 1e6
        W = sibson_coordinates(sites, q, tri=tri)
        print(
            f"sibson_coordinates, {n:>7} queries, random order: {results[n]:6.2f} us/query "
            f"({W.nnz / n:.1f} neighbours/query)"
        )
    n = args.queries
    q = q_all[:n]
    # Mesh vertices come in spatially coherent order, which shortens the walks.
    cell = np.floor((q - q.min(0)) / (np.ptp(q, axis=0) / 16 + 1e-12)).astype(int)
    q_mesh = q[np.lexsort((cell[:, 2], cell[:, 1], cell[:, 0]))]
    coherent = best_of(lambda: sibson_coordinates(sites, q_mesh, tri=tri)) / n * 1e6
    print(f"sibson_coordinates, {n:>7} queries, mesh-like order: {coherent:6.2f} us/query")
    nthreads = numba.get_num_threads()
    numba.set_num_threads(1)
    one = best_of(lambda: sibson_coordinates(sites, q, tri=tri)) / n * 1e6
    numba.set_num_threads(nthreads)
    print(f"sibson_coordinates, {n:>7} queries, 1 thread, random order: {one:6.2f} us/query")

    W = sibson_coordinates(sites, q, tri=tri)
    disp = np.random.default_rng(2).normal(size=(len(sites), 3))
    apply = best_of(lambda: W @ disp) / n * 1e6
    print(f"apply weights (W @ displacements), {n} queries: {apply:.3f} us/query")

    m = min(args.oracle_queries, n)
    t = time.perf_counter()
    ref = np.array([sibson_coordinates_bruteforce(sites, x) for x in q[:m]])
    brute = (time.perf_counter() - t) / m * 1e6
    err = np.abs(W[:m].toarray() - ref).max()
    print(
        f"brute-force Voronoi volumes, {m} queries: {brute:9.1f} us/query "
        f"(max |difference| {err:.1e})"
    )

    t = time.perf_counter()
    rbf = RBFInterpolator(sites, disp, kernel="thin_plate_spline")
    fit = time.perf_counter() - t
    rbf_eval = best_of(lambda: rbf(q)) / n * 1e6
    print(
        f"RBFInterpolator thin-plate, {n} queries: fit {fit * 1e3:.1f} ms, "
        f"evaluate {rbf_eval:.2f} us/query"
    )

    ours = results[n]
    print(f"ratio brute-force / sibson (random order): {brute / ours:8.0f}x")
    print(f"ratio RBF evaluate / sibson (random order): {rbf_eval / ours:8.2f}x")
    print(
        f"ratio RBF fit + evaluate per frame / applying Sibson weights: "
        f"{(fit * 1e6 / n + rbf_eval) / apply:8.1f}x"
    )
    print(f"total benchmark time: {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
