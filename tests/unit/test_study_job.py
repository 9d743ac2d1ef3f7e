"""The study job on two small synthetic faces: in process, on a 2-worker LocalCluster (the same
numbers), cached re-runs, failures reported, results.parquet columns."""

from __future__ import annotations

import math

import numpy as np
import pyarrow.parquet as pq
import pytest
from slit_face import slit_face

from workbench import methods
from workbench.io import save_model
from workbench.methods.base import MethodParam
from workbench.study import job
from workbench.study.run import COLUMNS, StudyPlan, run_study, write_results

FAPS = (4, 5, 12)  # lower_t_midlip (upper lip), raise_b_midlip (lower lip), a lip corner
METRICS = ("fp_error_fapu", "region_fraction", "flipped_triangles", "leakage", "dependence",
           "max_dihedral_change", "max_edge_strain")


@pytest.fixture(scope="module")
def faces(tmp_path_factory):
    d = tmp_path_factory.mktemp("faces")
    a, b = d / "coarse.wrl", d / "fine.wrl"
    save_model(slit_face(8.0, "/", name="coarse", accessories=False), a)
    save_model(slit_face(6.0, "alt", name="fine", accessories=False), b)
    return str(a), str(b)


def plan_for(faces, methods_=("paper", "workbench", "rbf")):
    return StudyPlan(models=faces, methods=methods_, faps=FAPS, reference=faces[0])


def table(result):
    return {(r["method"], r["model"], r["fap"]): r for r in result.rows}


@pytest.fixture(scope="module")
def inprocess(faces):
    return run_study(plan_for(faces), scheduler="inprocess", progress=False)


def test_every_method_moves_every_feature_point_exactly(inprocess):
    rows = inprocess.rows
    assert len(rows) == 3 * 2 * len(FAPS)
    assert all(r["status"] == "ok" for r in rows)
    assert max(r["fp_error_fapu"] for r in rows) <= 1e-9


def test_leakage_across_the_mouth(inprocess, faces):
    t = table(inprocess)
    for model in faces:
        # today's rig keeps the lips apart by topology; a thin-plate spline does not
        assert t[("workbench", model, 4)]["leakage"] < 1e-3
        assert t[("rbf", model, 4)]["leakage"] > 0.05
        assert math.isnan(t[("paper", model, 12)]["leakage"])  # a corner is on no side


def test_dependence_and_index(inprocess, faces):
    t = table(inprocess)
    for m in ("paper", "workbench", "rbf"):
        d = [t[(m, k, f)]["dependence"] for k in faces for f in FAPS]
        assert all(np.isfinite(d)) and all(x >= 0 for x in d)
        # two models: each is compared with the other, so the two numbers agree
        for f in FAPS:
            assert t[(m, faces[0], f)]["dependence"] == pytest.approx(
                t[(m, faces[1], f)]["dependence"])
        assert inprocess.index[m] == pytest.approx(np.mean(
            [t[(m, faces[0], f)]["dependence"] for f in FAPS]))


def test_results_parquet(inprocess, tmp_path):
    p = write_results(inprocess, tmp_path / "results.parquet")
    t = pq.read_table(p)
    assert t.column_names == list(COLUMNS)
    assert t.num_rows == len(inprocess.rows)
    assert set(t.column("method").to_pylist()) == {"paper", "workbench", "rbf"}


def test_a_two_worker_local_cluster_gives_the_same_numbers(inprocess, faces):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        on_dask = run_study(plan_for(faces), progress=False, client=client)
    a, b = table(inprocess), table(on_dask)
    assert a.keys() == b.keys()
    for k in a:
        for c in METRICS:
            assert a[k][c] == pytest.approx(b[k][c], rel=1e-12, abs=1e-15, nan_ok=True), (k, c)


class Boom:
    name = "boom"
    description = "raises, for the test"
    parameters = (MethodParam("x", "float", 1.0),)

    def weights(self, model, base, x=1.0):
        raise RuntimeError("kaboom")


def test_a_unit_that_raises_is_reported(faces, monkeypatch):
    monkeypatch.setitem(methods._LOADED, "boom", Boom())
    plan = StudyPlan(models=(*faces, "/nonexistent/face.wrl"), methods=("boom", "workbench"),
                     faps=(4,), reference=faces[0])
    r = run_study(plan, scheduler="inprocess", progress=False)
    failures = {f["unit"]: f for f in r.failures()}
    assert "kaboom" in failures[f"boom on {faces[0]}"]["error"]
    assert failures["model /nonexistent/face.wrl"]["status"] == "failed"
    statuses = {(row["method"], row["model"]): row["status"] for row in r.rows}
    assert statuses[("boom", faces[1])] == "failed"
    assert statuses[("workbench", faces[1])] == "ok"
    assert statuses[("workbench", "/nonexistent/face.wrl")] == "failed"


def test_identical_inputs_reuse_the_cache(faces, tmp_path, monkeypatch):
    plan = StudyPlan(models=faces, methods=("paper",), faps=(4,), reference=faces[0])
    first = run_study(plan, scheduler="inprocess", cache_dir=tmp_path, progress=False)

    def never(*args):
        raise AssertionError("a cached unit was recomputed")

    monkeypatch.setattr(job, "method_unit", never)
    monkeypatch.setattr(job, "model_unit", never)
    again = run_study(plan, scheduler="inprocess", cache_dir=tmp_path, progress=False)
    a, b = table(first), table(again)
    assert a.keys() == b.keys()
    assert all(a[k][c] == b[k][c] for k in a for c in ("fp_error_fapu", "dependence"))
    # a different FAP is a different unit: computed, so here it fails loudly
    with pytest.raises(AssertionError):
        run_study(StudyPlan(models=faces, methods=("paper",), faps=(5,), reference=faces[0]),
                  scheduler="inprocess", cache_dir=tmp_path, progress=False)


def test_fap_file_frames_are_posed_and_compared(faces, tmp_path):
    from workbench.animation.fap import FapStream, frame_from_values
    from workbench.animation.fapfile import write_fap

    path = tmp_path / "smile.fap"
    frames = [frame_from_values({"stretch_l_cornerlip": 20.0 * k, "lower_t_midlip": 10.0 * k},
                                number=k) for k in range(10)]
    write_fap(path, FapStream("2.1", "smile", 25.0, len(frames)), frames)
    picked = job.fap_file_frames(path, 3)
    assert [k for k, _ in picked] == ["smile.fap#1", "smile.fap#5", "smile.fap#9"]
    r = run_study(StudyPlan(models=faces, methods=("paper",), faps=(), fap_files=(str(path),),
                            reference=faces[0]), scheduler="inprocess", progress=False)
    assert len(r.rows) == 2 * job.FRAMES_PER_FILE  # 9 non-neutral frames, 6 taken
    for row in r.rows:
        assert row["status"] == "ok" and row["fap"] == 0 and row["source"].startswith("smile")
        assert row["fp_error_fapu"] <= 1e-9 and np.isfinite(row["dependence"])
        assert math.isnan(row["leakage"])
