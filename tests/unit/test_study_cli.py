"""``facewb methods`` and ``facewb study`` as a user runs them (a subprocess, JSON out)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pyarrow.parquet as pq
import pytest
from slit_face import slit_face

from workbench.errors import WorkbenchError
from workbench.io import save_model
from workbench.study.job import dask_client
from workbench.study.run import StudyPlan, run_study


def facewb(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, COLUMNS="200", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow",
               NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "workbench.cli", *args], capture_output=True,
                          text=True, env=env, timeout=600)


def test_methods_json_lists_name_description_parameters():
    res = facewb("methods", "--json")
    assert res.returncode == 0, res.stderr
    rows = {m["name"]: m for m in json.loads(res.stdout)}
    assert {"paper", "workbench", "raised-cosine", "rbf", "geodesic", "direct"} <= set(rows)
    assert rows["paper"]["parameters"][0] == {
        "name": "depth", "kind": "int", "default": 8,
        "help": "edge depth of the region, hops from the feature point's vertex"}
    assert all(m["error"] is None and m["description"] for m in rows.values())


def test_study_writes_index_html_and_results_parquet(tmp_path):
    a, b = tmp_path / "coarse.wrl", tmp_path / "fine.wrl"
    save_model(slit_face(8.0, "/", name="coarse", accessories=False), a)
    save_model(slit_face(6.0, "alt", name="fine", accessories=False), b)
    out = tmp_path / "report"
    res = facewb("study", "--models", f"{a},{b}", "--methods", "paper,paper:depth=2,rbf",
                 "--faps", "4", "--reference", str(a), "--scheduler", "inprocess",
                 "-o", str(out), "--json")
    assert res.returncode == 0, res.stderr
    s = json.loads(res.stdout)
    assert set(s["index"]) == {"paper", "paper:depth=2", "rbf"}
    assert s["failures"] == []
    t = pq.read_table(out / "results.parquet")
    for c in ("method", "model", "fap", "fp_error_fapu", "region_fraction", "flipped_triangles",
              "leakage", "dependence"):
        assert c in t.column_names
    assert t.num_rows == 3 * 2
    page = (out / "index.html").read_text()
    assert "fap-4-paper.png" in page and (out / "fap-4-paper.png").stat().st_size > 1000
    assert "render failed" not in page


def test_study_bad_option_is_a_one_line_error(tmp_path):
    res = facewb("study", "--models", "generic-a", "--methods", "nope", "-o", str(tmp_path / "r"))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert "no deformation method named 'nope'" in res.stderr


@pytest.mark.parametrize("plan, fragment", [
    ({"methods": ("paper:radius=3",)}, "unknown parameter 'radius'"),
    ({"methods": ("paper:depth",)}, "parameters are KEY=VALUE"),
    ({"methods": ("paper",), "faps": (48,)}, "does not translate one feature point"),
])
def test_bad_plans_are_refused_by_name(plan, fragment):
    with pytest.raises(WorkbenchError, match=fragment):
        run_study(StudyPlan(models=("generic-a",), **plan), scheduler="inprocess",
                  progress=False)
    with pytest.raises(WorkbenchError, match="option --scheduler"), dask_client("udp://x"):
        pass
