"""The study's cost per unit and what Dask buys on this machine.

Builds each method's rig on generic-a and poses its single-point FAPs (one study unit each),
in this process, and prints each against the workbench rig's unit (the baseline, measured in
the same run); then runs the same units as a study on a LocalCluster of 2 workers and in
process, and prints the ratio. Quote the figures with the load average (``uptime``).

Run: ``NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/bench_study.py``.
"""

from __future__ import annotations

import os
import time

from timing import best_of

from workbench.study import job
from workbench.study.run import StudyPlan, run_study

MODEL = "generic-a"


def unit_seconds(method: str, faps) -> float:
    job._RIGS.clear()  # a fresh rig each time (the base rig stays cached, as in a worker)
    return best_of(lambda: job.method_unit(method, {}, MODEL, MODEL, faps, [], None), 2)


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.2f} (1 min)")
    model = job.load(MODEL)
    from workbench import methods

    faps = job.single_point_faps(model, methods.base_rig(model).kinematics)
    base = unit_seconds("workbench", faps)
    print(f"unit = rig + {len(faps)} FAPs on {MODEL}: workbench {base:.2f} s (baseline)")
    for m in ("paper", "raised-cosine", "rbf", "geodesic"):
        t = unit_seconds(m, faps)
        print(f"  {m:14s} {t:6.2f} s  x{t / base:.2f}")
    plan = StudyPlan(models=("generic-a", "generic-b"), methods=job.STUDY_METHODS,
                     faps=tuple(faps[:12]))
    t0 = time.perf_counter()
    run_study(plan, scheduler="inprocess", progress=False)
    inproc = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_study(plan, scheduler="local", progress=False)
    dask = time.perf_counter() - t0
    print(f"study of 2 models x 5 methods x 12 FAPs: in process {inproc:.1f} s, "
          f"LocalCluster(2) {dask:.1f} s (x{inproc / dask:.2f}, cluster start included)")


if __name__ == "__main__":
    main()
