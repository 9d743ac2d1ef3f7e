"""The model-dependence study as one job: what to run, the units, the results table.

:func:`run_study` plans the units (:mod:`workbench.study.job`), runs them in process or on
Dask, computes the cross-model dependence from the carried fields and returns a
:class:`StudyResult`: one row per (method, model, FAP or frame) with the metrics and a
status, every failed or inapplicable unit among them (never dropped), and the
model-dependence index per method. :func:`write_results` writes ``results.parquet``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.atomic import atomic_path
from workbench.errors import WorkbenchError
from workbench.study import job, metrics

#: Columns of ``results.parquet``, in order (the first eight are the issue's contract).
COLUMNS = ("method", "model", "fap", "fp_error_fapu", "region_fraction", "flipped_triangles",
           "leakage", "dependence", "fap_name", "feature_point", "source", "value",
           "max_dihedral_change", "max_edge_strain", "status", "error", "params",
           "seconds_rig")
_METRICS = ("fp_error_fapu", "region_fraction", "flipped_triangles", "leakage",
            "max_dihedral_change", "max_edge_strain")


@dataclass(frozen=True)
class StudyPlan:
    """What a study runs.

    Parameters
    ----------
    models
        Model labels (:data:`workbench.study.job.MODELS`), dataset names or paths.
    methods
        Method names (:func:`workbench.methods.discover`), optionally with parameters as
        ``NAME:KEY=VALUE,KEY=VALUE`` (``paper:depth=4``), so that one method can take part
        with several settings.
    faps
        FAP numbers or names to pose, each at ``value`` FAPU (``None``: every single-point
        FAP each model can show; ``()`` none, e.g. with ``fap_files`` only).
    fap_files
        ``.fap`` files whose frames are posed too (:func:`workbench.study.job.fap_file_frames`).
    params
        Method (as written in ``methods``) -> parameters, added to those in the name.
    value
        FAP value, FAPU.
    reference
        The common face every model is calibrated onto.
    """

    models: tuple[str, ...]
    methods: tuple[str, ...]
    faps: tuple[int, ...] | None = None
    fap_files: tuple[str, ...] = ()
    params: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    value: float = job.DEFAULT_VALUE
    reference: str = job.DEFAULT_REFERENCE


@dataclass
class StudyResult:
    """Rows, per-model facts, unit results and the index per method."""

    plan: StudyPlan
    rows: list[dict[str, Any]]
    models: dict[str, job.ModelFacts]
    units: dict[tuple[str, str], job.UnitResult]
    index: dict[str, float]
    fields: dict[tuple[str, str, str], np.ndarray]  # (method, model, key) -> carried field
    seconds: float = 0.0

    def failures(self) -> list[dict[str, Any]]:
        """Every unit that did not run: ``{"unit", "status", "error"}``."""
        out = [{"unit": f"model {k}", "status": f.status, "error": f.error}
               for k, f in self.models.items() if f.status != "ok"]
        out += [{"unit": f"{m} on {k}", "status": u.status, "error": u.error}
                for (m, k), u in self.units.items() if u.status != "ok"]
        return out


def method_call(plan: StudyPlan, label: str) -> tuple[str, dict[str, Any]]:
    """The registry name and parameters of a method as written in a plan."""
    name, _, rest = label.partition(":")
    params: dict[str, Any] = {}
    for pair in filter(None, rest.split(",")):
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            raise WorkbenchError(f"option --methods: {label!r}: parameters are KEY=VALUE")
        params[key.strip()] = value.strip()
    params.update(plan.params.get(label, {}))
    return name, params


def _plan_faps(plan: StudyPlan) -> tuple[int, ...] | None:
    if plan.faps is None:
        return None
    from workbench import mpeg4

    out = []
    for f in plan.faps:
        rec = mpeg4.fap(f)
        if rec.translation is None or rec.fp is None:
            raise WorkbenchError(f"option --faps: FAP {rec.number} {rec.name} does not "
                                 "translate one feature point (the study poses those)")
        out.append(rec.number)
    return tuple(out)


def run_study(plan: StudyPlan, scheduler: str = "local", cache_dir: str | Path | None = None,
              progress: bool = True, client: Any = None) -> StudyResult:
    """Run the study (see the module docstring).

    Parameters
    ----------
    plan
        What to run.
    scheduler, client
        As for :func:`workbench.study.job.run_units`.
    cache_dir
        Folder of cached unit results (``None``: none kept).
    """
    import time

    from workbench import methods as registry

    t0 = time.perf_counter()
    for m in plan.methods:
        name, params = method_call(plan, m)
        registry.resolve_params(registry.load_method(name), params)  # fail here, by name
    faps = _plan_faps(plan)
    frames = [fr for p in plan.fap_files for fr in job.fap_file_frames(p)]
    cache = job.Cache(cache_dir)
    ref = job.model_spec(plan.reference)
    specs = {label: job.model_spec(label) for label in plan.models}
    calls = [job.Call(job.cache_key("model", job.input_fingerprint(s),
                                    job.input_fingerprint(ref)),
                      job.model_unit, (label, s, ref), label)
             for label, s in specs.items()]
    done = job.run_units(calls, scheduler, cache, progress, "models", client)
    facts: dict[str, job.ModelFacts] = {}
    for c in calls:
        r = done[c.key]
        facts[c.label] = r if isinstance(r, job.ModelFacts) else job.ModelFacts(
            c.label, specs[c.label], c.label, 0, (), None, status="failed", error=str(r))

    unit_calls = []
    for m in plan.methods:
        name, params = method_call(plan, m)
        for label, f in facts.items():
            if f.status != "ok":
                continue
            use = f.faps if faps is None else tuple(x for x in faps if x in f.faps)
            key = job.cache_key("unit", name, params, job.input_fingerprint(f.spec), list(use),
                                [k for k, _ in frames], [v.tolist() for _, v in frames],
                                plan.value, job.input_fingerprint(ref))
            unit_calls.append(job.Call(key, job.method_unit,
                                       (name, params, label, f.spec, use, frames, f.carry,
                                        plan.value), f"{m}|{label}"))
    done = job.run_units(unit_calls, scheduler, cache, progress, "methods x models", client)
    units: dict[tuple[str, str], job.UnitResult] = {}
    for c in unit_calls:
        m, label = c.label.split("|")
        r = done[c.key]
        units[(m, label)] = r if isinstance(r, job.UnitResult) else job.UnitResult(
            m, label, "failed", str(r))
    return _assemble(plan, facts, units, faps, time.perf_counter() - t0)


def _domains(plan: StudyPlan, keys: set[str]) -> dict[str, np.ndarray]:
    """Comparison domain of each single-FAP key on the reference face
    (:func:`workbench.study.metrics.comparison_domain`); frames have none."""
    from workbench import mpeg4

    ref = job.load(job.model_spec(plan.reference))
    skin = ref.skin
    radius = metrics.DOMAIN * job._es0(ref)
    out = {}
    for key in keys:
        if not key.startswith("fap:"):
            continue
        fp = ref.feature_points.get(mpeg4.fap(int(key[4:])).fp)
        if fp is not None and fp.part == skin.name:
            out[key] = metrics.comparison_domain(skin.vertices, skin.vertices[fp.vertex], radius)
    return out


def _assemble(plan, facts, units, faps, seconds) -> StudyResult:
    dep: dict[tuple[str, str, str], float] = {}
    fields: dict[tuple[str, str, str], np.ndarray] = {}
    keys = {e.key for u in units.values() for e in u.evaluations}
    domains = _domains(plan, keys) if keys else {}
    for m in plan.methods:
        by_key: dict[str, dict[str, np.ndarray]] = {}
        for (mm, label), u in units.items():
            if mm != m or u.status != "ok":
                continue
            for e in u.evaluations:
                if e.field is not None and e.motion > 0:
                    by_key.setdefault(e.key, {})[label] = e.field / e.motion
                    fields[(m, label, e.key)] = e.field
        for key, fl in by_key.items():
            for label, d in metrics.dependence(fl, 1.0, domains.get(key)).items():
                dep[(m, label, key)] = d
    rows = []
    for (m, label), u in units.items():
        params = json.dumps(method_call(plan, m)[1], sort_keys=True, default=str)
        if u.status == "ok":
            for e in u.evaluations:
                rows.append({"method": m, "model": label, "fap": e.fap, **e.row,
                             "dependence": dep.get((m, label, e.key), math.nan),
                             "status": "ok", "error": "", "params": params,
                             "seconds_rig": u.seconds_rig})
        else:
            f = facts[label]
            for fap in (f.faps if faps is None else [x for x in faps if x in f.faps]):
                rows.append(_empty_row(m, label, fap, u.status, u.error, params))
    for label, f in facts.items():
        if f.status != "ok":
            for m in plan.methods:
                rows.append(_empty_row(m, label, 0, f.status, f.error, "{}"))
    return StudyResult(plan, rows, facts, units, method_index(rows, plan.methods), fields,
                       seconds)


def method_index(rows: Sequence[Mapping[str, Any]], methods: Sequence[str]) -> dict[str, float]:
    """The model-dependence index per method: the mean over FAPs of the mean over models of
    the dependence (single-FAP rows with a finite dependence)."""
    index = {}
    for m in methods:
        per_fap: dict[int, list[float]] = {}
        for r in rows:
            if r["method"] == m and r["fap"] and np.isfinite(r["dependence"]):
                per_fap.setdefault(r["fap"], []).append(r["dependence"])
        index[m] = float(np.mean([np.mean(v) for v in per_fap.values()])) if per_fap \
            else math.nan
    return index


def load_results(path: str | Path) -> StudyResult:
    """A :class:`StudyResult` from a ``results.parquet`` (rows and index; no fields, no
    per-model facts), for plots and one's own analysis."""
    import pyarrow.parquet as pq

    rows = pq.read_table(path).to_pylist()
    plan = StudyPlan(models=tuple(dict.fromkeys(r["model"] for r in rows)),
                     methods=tuple(dict.fromkeys(r["method"] for r in rows)))
    return StudyResult(plan, rows, {}, {}, method_index(rows, plan.methods), {})


def _empty_row(method, model, fap, status, error, params) -> dict[str, Any]:
    row = {c: math.nan for c in COLUMNS}
    row.update(method=method, model=model, fap=int(fap), status=status, error=error,
               params=params, fap_name="", feature_point="", source="")
    return row


def results_table(result: StudyResult):
    """The rows as a ``pyarrow.Table`` with :data:`COLUMNS`."""
    import pyarrow as pa

    cols = {c: [r.get(c) for r in result.rows] for c in COLUMNS}
    types = {"method": pa.string(), "model": pa.string(), "fap": pa.int64(),
             "flipped_triangles": pa.float64(), "fap_name": pa.string(),
             "feature_point": pa.string(), "source": pa.string(), "status": pa.string(),
             "error": pa.string(), "params": pa.string()}
    return pa.table({c: pa.array(v, type=types.get(c, pa.float64())) for c, v in cols.items()})


def write_results(result: StudyResult, path: str | Path) -> Path:
    """Write ``results.parquet`` (pyarrow) atomically."""
    import pyarrow.parquet as pq

    path = Path(path)
    with atomic_path(path) as tmp:
        pq.write_table(results_table(result), tmp)
    return path


def summary(result: StudyResult) -> dict[str, Any]:
    """JSON summary: index per method, worst feature-point error, failures, timing."""
    ok = [r for r in result.rows if r["status"] == "ok"]
    worst = {m: max((r["fp_error_fapu"] for r in ok if r["method"] == m), default=math.nan)
             for m in result.plan.methods}
    return {"index": result.index, "max_fp_error_fapu": worst,
            "rows": len(result.rows), "failures": result.failures(),
            "models": {k: {"status": f.status, "faps": len(f.faps), "vertices": f.n_vertices,
                           **f.calibration} for k, f in result.models.items()},
            "seconds": result.seconds}


def method_order(names: Sequence[str]) -> list[str]:
    """The study's methods in :data:`workbench.study.job.STUDY_METHODS` order, others after."""
    known = [m for m in job.STUDY_METHODS if m in names]
    return known + [m for m in names if m not in known]
