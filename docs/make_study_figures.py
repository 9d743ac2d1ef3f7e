"""The pictures of ``docs/study.md``, from a study report folder.

If ``REPORT/results.parquet`` is missing, the study is run first (every model present, the five
methods plus ``direct`` and the paper at depths 4 and 16, on a LocalCluster; about ten minutes
on a busy 2-core machine). Then, from the results and the report's renders:

- ``docs/img/study-index-by-fap.png``: the dependence per FAP and method;
- ``study-heatmap-dependence.png``, ``study-heatmap-leakage.png``,
  ``study-heatmap-region_fraction.png``, ``study-heatmap-flipped_triangles.png``: method x model;
- ``study-fap4-<method>.png`` and ``study-fap19-<method>.png``: FAP 4 (lower_t_midlip) and 19
  (close_t_l_eyelid) on every model under each of the five methods (the report's renders, made
  by ``workbench.study.report.render_unit`` through ``workbench.view.render``).

Run from the repository:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow .venv/bin/python docs/make_study_figures.py
[REPORT]`` (default ``report/``).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

from workbench.study import job, report
from workbench.study.run import StudyPlan, load_results, run_study

HERE = Path(__file__).resolve().parent
IMG = HERE / "img"
METHODS = (*job.STUDY_METHODS, "direct", "paper:depth=4", "paper:depth=16")
HEATMAPS = ("dependence", "leakage", "region_fraction", "flipped_triangles")
RENDERED = (4, 19)


def ensure_report(folder: Path) -> Path:
    """The report's results, running the study when there are none."""
    results = folder / "results.parquet"
    if not results.exists():
        plan = StudyPlan(models=tuple(job.available_models()), methods=METHODS)
        with job.dask_client("local") as client:
            result = run_study(plan, cache_dir=folder / "cache", client=client)
            report.write_report(result, folder, client=client)
    return results


def main(folder: Path) -> None:
    result = load_results(ensure_report(folder))
    IMG.mkdir(exist_ok=True)
    report.plot_index_by_fap(result, IMG / "study-index-by-fap.png")
    titles = dict(report.HEATMAPS)
    for metric in HEATMAPS:
        report.plot_heatmap(result, metric, titles[metric], IMG / f"study-heatmap-{metric}.png")
    for fap in RENDERED:
        for m in job.STUDY_METHODS:
            src = folder / f"fap-{fap}-{m}.png"
            if src.exists():
                shutil.copyfile(src, IMG / f"study-fap{fap}-{m}.png")
    print(f"wrote docs/img/study-*.png from {folder}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("report"))
