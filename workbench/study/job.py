"""The study's units of work and how they run: in this process, or as Dask tasks.

Units
-----
- :func:`model_unit` (one per model): load it, list the single-point FAPs it can show, and
  calibrate it onto the common reference face with the Sibson DFFD
  (:func:`workbench.prepare.calibrate.calibrate`), which gives the map that carries its
  displacement fields onto the reference (:func:`workbench.study.metrics.carry_over`).
- :func:`method_unit` (one per method and model): build the rig with the method, pose every
  FAP (and ``.fap`` frame) of the study, measure it (:mod:`workbench.study.metrics`) and carry
  the field over. A method the model cannot take (``direct`` without per-vertex units) gives
  status ``"not applicable"``; anything else that raises gives ``"failed"`` with the error:
  both are reported, never dropped.
- :func:`workbench.study.report.render_unit` (one per picture) renders with PyVista.

Then the client computes the cross-model dependence from the carried fields
(:func:`workbench.study.metrics.dependence`).

Running
-------
:func:`run_units` runs a list of calls in process (``scheduler="inprocess"``), on a
``distributed.LocalCluster`` (``"local"``, the default: 2 single-threaded worker processes)
or on a user's scheduler (``"tcp://HOST:PORT"``), with a rich progress bar. Results are cached
on disk by a key over the unit's inputs and the code that computes them
(:func:`cache_key`), so a re-run with the same inputs only computes what changed. Inside
workers numba runs single-threaded (several numba pools on two shared cores slow down
several-fold, see ``docs/study.md``).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import WorkbenchError
from workbench.model import FaceModel
from workbench.study import metrics

#: FAP value of a single-FAP unit, FAPU (about a fifth of the unit's base distance).
DEFAULT_VALUE = 200.0
#: The common reference face every model is calibrated onto.
DEFAULT_REFERENCE = "generic-a"
#: Frames taken from each ``.fap`` file (evenly spaced over its non-neutral frames).
FRAMES_PER_FILE = 6
#: Default schedulers: this process, or a LocalCluster of this many workers.
LOCAL_WORKERS = 2
#: Where third-party models live relative to the repository (``FACEWB_SHARED`` overrides).
THIRD_PARTY = "data/third_party"
#: The study's models: label -> dataset name or path under ``../shared/data/third_party``.
MODELS: dict[str, str] = {
    "generic-a": "generic-a",
    "generic-b": "generic-b",
    "song": "crystal_ttvs/song.WRL",
    "greta": "greta_cpp/greta_vertices.vtx",
    "candide3": "candide3/candide3.wfm",
    "mediapipe": "mediapipe/canonical_face_model.obj",
    "surrey": "eos_sfm/sfm_reference.obj",
}
#: The methods of the full study (``direct`` applies to CANDIDE-3 only: add it by name).
STUDY_METHODS = ("paper", "workbench", "raised-cosine", "rbf", "geodesic")
#: Modules whose source decides a unit's result (part of the cache key).
_CODE = ("workbench.methods", "workbench.study.metrics", "workbench.study.job",
         "workbench.animation", "workbench.geometry", "workbench.prepare", "workbench.io")


def shared_root() -> Path:
    """``$FACEWB_SHARED`` or the ``shared`` folder next to the repository."""
    env = os.environ.get("FACEWB_SHARED")
    return Path(env) if env else Path(__file__).resolve().parents[2].parent / "shared"


def model_spec(name: str) -> str:
    """What to load for a model name: a study label (:data:`MODELS`), a dataset or a path."""
    spec = MODELS.get(name, name)
    if spec != name and "/" in spec:
        return str(shared_root() / THIRD_PARTY / spec)
    return spec


def available_models() -> list[str]:
    """Labels of :data:`MODELS` whose files are present."""
    return [k for k, v in MODELS.items() if "/" not in v or Path(model_spec(k)).exists()]


_MODELS: dict[str, FaceModel] = {}


def load(spec: str) -> FaceModel:
    """A model by dataset name or path (cached per process, so a worker loads it once)."""
    if spec not in _MODELS:
        from workbench.datasets import resolve_model
        from workbench.io import load_model

        _MODELS[spec] = load_model(spec) if Path(spec).exists() else resolve_model(spec)
    return _MODELS[spec]


def single_point_faps(model: FaceModel, kin) -> list[int]:
    """Translation FAPs of one feature point that the model can show, by number."""
    from workbench import mpeg4
    from workbench.animation.fap import FIRST_LOW_LEVEL

    return [f.number for f in mpeg4.faps()[FIRST_LOW_LEVEL - 1:]
            if f.translation is not None and f.fp is not None and f.number in kin.supported]


# -- units --------------------------------------------------------------------------


@dataclass(frozen=True)
class ModelFacts:
    """What :func:`model_unit` found out about a model (plain data, picklable)."""

    label: str
    spec: str
    name: str
    n_vertices: int
    faps: tuple[int, ...]
    carry: metrics.CarryOver | None
    calibration: dict[str, Any] = field(default_factory=dict)
    status: str = "ok"
    error: str = ""
    seconds: float = 0.0


@dataclass(frozen=True)
class Evaluation:
    """One posed FAP or frame: its metrics row and its field carried onto the reference."""

    key: str                     # "fap:4" or "file.fap#12"
    fap: int                     # FAP number, 0 for a frame
    row: dict[str, Any]
    field: np.ndarray | None     # (n_ref, 3) float32 FAPU, NaN where not covered
    motion: float                # feature-point motion, FAPU


@dataclass(frozen=True)
class UnitResult:
    """What :func:`method_unit` returns for one (method, model)."""

    method: str
    model: str
    status: str                  # "ok", "failed", "not applicable"
    error: str = ""
    evaluations: tuple[Evaluation, ...] = ()
    seconds_rig: float = 0.0
    seconds: float = 0.0


def _in_worker() -> bool:
    import sys

    if "distributed" not in sys.modules:  # importing it only to ask costs seconds
        return False
    try:
        from distributed import get_worker

        get_worker()
        return True
    except (ImportError, ValueError):
        return False


def _prepare_process() -> None:
    """Settings for a unit inside a Dask worker: single-threaded numba, EGL rendering."""
    if _in_worker():
        import numba

        numba.set_num_threads(1)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def model_unit(label: str, spec: str, reference: str) -> ModelFacts:
    """Load a model, list its single-point FAPs, calibrate it onto the reference.

    Never raises: a failure is a :class:`ModelFacts` with status ``"failed"``.
    """
    _prepare_process()
    t0 = time.perf_counter()
    try:
        from workbench.animation.motion import kinematics
        from workbench.prepare.calibrate import calibrate, targets_from_model

        model = load(spec)
        faps = tuple(single_point_faps(model, kinematics(model)))
        ref = load(reference)
        if model is ref:
            carry = metrics.carry_over(ref.skin.vertices, ref.skin.vertices, np.eye(3),
                                       _es0(ref))
            cal: dict[str, Any] = {"reference": True}
        else:
            calibrated, report = calibrate(model, targets_from_model(ref))
            carry = metrics.carry_over(calibrated.skin.vertices, ref.skin.vertices,
                                       report.similarity.rotation, _es0(ref))
            cal = {"flipped_faces": report.flipped_faces,
                   "max_relative_residual": report.max_relative_residual,
                   "covered": float(carry.covered.mean())}
        return ModelFacts(label, spec, model.name, model.skin.n_vertices, faps, carry, cal,
                          seconds=time.perf_counter() - t0)
    except Exception as exc:  # reported in the report, never dropped
        return ModelFacts(label, spec, label, 0, (), None, status="failed",
                          error=_describe(exc), seconds=time.perf_counter() - t0)


def _es0(model: FaceModel) -> float:
    from workbench.methods.base import ES_PER_SIZE

    try:
        es = model.fapu().base("ES")
    except WorkbenchError:
        es = None
    return float(es) if es else ES_PER_SIZE * model.size


def _describe(exc: BaseException) -> str:
    if isinstance(exc, WorkbenchError):
        return f"{type(exc).__name__}: {exc}"
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" ({Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


_RIGS: dict[tuple, Any] = {}
#: Rigs a process keeps (a study's renders need every method on every model).
RIGS_KEPT = 64


def rig_for(spec: str, method: str, params: Mapping[str, Any]):
    """The rig of a model under a method (cached per process: renders reuse it)."""
    from workbench import methods

    key = (spec, method, tuple(sorted(params.items())))
    if key not in _RIGS:
        if len(_RIGS) >= RIGS_KEPT:
            _RIGS.pop(next(iter(_RIGS)))
        _RIGS[key] = methods.build(load(spec), method, **params)
    return _RIGS[key]


def method_unit(method: str, params: Mapping[str, Any], label: str, spec: str,
                faps: Sequence[int], frames: Sequence[tuple[str, np.ndarray]],
                carry: metrics.CarryOver | None, value: float = DEFAULT_VALUE) -> UnitResult:
    """Build one method's rig on one model and measure every FAP and frame.

    Parameters
    ----------
    method, params
        Registry name and parameters.
    label, spec
        The model's study label and what to load.
    faps
        Single-point FAP numbers to pose, each at ``value`` FAPU.
    frames
        ``(key, (69,) FAP values)`` of ``.fap`` frames to pose.
    carry
        The model's map onto the reference (``None``: no dependence measured).

    Returns
    -------
    UnitResult
        Never raises: a failure is reported in ``status``/``error``.
    """
    from workbench.methods import MethodNotApplicable

    _prepare_process()
    t0 = time.perf_counter()
    try:
        rig = rig_for(spec, method, params)
        t_rig = time.perf_counter() - t0
        model = rig.model
        geom = metrics.SkinGeometry.of(model.skin.vertices, model.skin.faces)
        bands = metrics.contour_bands(model)
        evals = [_evaluate_fap(rig, geom, bands, carry, f, value) for f in faps]
        evals += [_evaluate_frame(rig, geom, carry, key, v) for key, v in frames]
        return UnitResult(method, label, "ok", "", tuple(evals), t_rig,
                          time.perf_counter() - t0)
    except MethodNotApplicable as exc:
        return UnitResult(method, label, "not applicable", str(exc),
                          seconds=time.perf_counter() - t0)
    except Exception as exc:  # reported in the report, never dropped
        return UnitResult(method, label, "failed", _describe(exc),
                          seconds=time.perf_counter() - t0)


def _pose(rig, values):
    m = rig.motion(values)
    posed = rig.pose(m, head=False, untangle=False)[rig.model.skin.name]  # the raw method
    asked = {k: m.displacement[i] for i, k in enumerate(rig.kinematics.fp_ids)}
    return m, posed, asked


def _measure(rig, geom, posed, asked, unit, motion) -> dict[str, Any]:
    V = rig.model.skin.vertices
    field_ = posed - V
    row = {"fp_error_fapu": metrics.feature_point_error(rig.model, posed, asked, unit),
           "region_fraction": metrics.region_fraction(geom, metrics.moved(field_, motion * unit))}
    row.update(metrics.smoothness(geom, V, posed))
    return row


def _evaluate_fap(rig, geom, bands, carry, fap: int, value: float) -> Evaluation:
    from workbench import mpeg4

    f = mpeg4.fap(fap)
    unit = float(rig.kinematics.unit[fap])
    motion = metrics.fap_motion(f.translation, value)
    _, posed, asked = _pose(rig, {fap: value})
    row = _measure(rig, geom, posed, asked, unit, motion)
    field_ = posed - rig.model.skin.vertices
    row["leakage"] = metrics.leakage(f.fp, field_, bands, motion, unit)
    row.update(fap_name=f.name, value=value, feature_point=f.fp, source="")
    carried = None if carry is None else metrics.carried_field(field_, unit, carry)
    return Evaluation(f"fap:{fap}", fap, row,
                      None if carried is None else carried.astype(np.float32), motion)


def _evaluate_frame(rig, geom, carry, key: str, values: np.ndarray) -> Evaluation:
    # A frame moves many points by different FAPUs: measured in ES FAPU (ES0 / 1024), the
    # motion being the largest feature-point displacement.
    unit = _es0(rig.model) / 1024.0
    m, posed, asked = _pose(rig, values)
    motion = float(np.linalg.norm(m.displacement, axis=1).max()) / unit
    row = _measure(rig, geom, posed, asked, unit, max(motion, 1e-12))
    row.update(leakage=float("nan"), fap_name="frame", value=float("nan"),
               feature_point="", source=key)
    field_ = posed - rig.model.skin.vertices
    carried = None if carry is None else metrics.carried_field(field_, unit, carry)
    return Evaluation(key, 0, row, None if carried is None else carried.astype(np.float32),
                      motion)


def fap_file_frames(path: str | Path, n: int = FRAMES_PER_FILE) -> list[tuple[str, np.ndarray]]:
    """Up to ``n`` frames of a ``.fap`` file, evenly spaced over its non-neutral frames.

    Returns ``[(f"{name}#{frame number}", (69,) values after the hold rule)]``.
    """
    from workbench.animation.fapfile import read_fap

    seq = read_fap(path)
    values = seq.values_held()
    live = np.flatnonzero(np.abs(values[:, 3:]).sum(axis=1) > 0)
    pick = live[np.unique(np.linspace(0, len(live) - 1, min(n, len(live))).round().astype(int))] \
        if len(live) else []
    first = seq.header.first_frame if getattr(seq.header, "first_frame", None) else 0
    return [(f"{Path(path).name}#{first + int(i)}", values[int(i)]) for i in pick]


# -- caching ------------------------------------------------------------------------


def code_fingerprint() -> str:
    """Hash of the source of the modules that decide a unit's result."""
    import importlib

    h = hashlib.sha256()
    for name in _CODE:
        mod = importlib.import_module(name)
        root = Path(mod.__file__)
        files = sorted(root.parent.glob("*.py")) if root.name == "__init__.py" else [root]
        for p in files:
            h.update(p.name.encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def input_fingerprint(spec: str) -> str:
    """A model's identity for the cache: a dataset name, or a file with its neighbours'
    sizes and times (the feature-point file beside a mesh counts)."""
    p = Path(spec)
    if not p.exists():
        return spec
    parts = [str(p.resolve())]
    for q in sorted(p.parent.glob(p.stem + "*")):
        st = q.stat()
        parts.append(f"{q.name}:{st.st_size}:{st.st_mtime_ns}")
    return "|".join(parts)


def cache_key(kind: str, *inputs: Any) -> str:
    """Key of a unit: its kind, inputs (JSON-able) and the code fingerprint."""
    blob = json.dumps([kind, code_fingerprint(), *inputs], sort_keys=True, default=str)
    return f"{kind}-{hashlib.sha256(blob.encode()).hexdigest()[:24]}"


class Cache:
    """Unit results on disk (pickles written atomically), one file per key."""

    def __init__(self, folder: str | Path | None) -> None:
        self.folder = Path(folder) if folder is not None else None

    def get(self, key: str) -> Any | None:
        if self.folder is None:
            return None
        p = self.folder / f"{key}.pkl"
        if not p.exists():
            return None
        try:
            with open(p, "rb") as fh:
                return pickle.load(fh)
        except (OSError, pickle.UnpicklingError, EOFError, AttributeError):
            return None  # a stale or broken entry is recomputed

    def put(self, key: str, value: Any) -> None:
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_write(self.folder / f"{key}.pkl", "wb") as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)


# -- running ------------------------------------------------------------------------


@dataclass
class Call:
    """One unit to run: a key (cache and task name), a function and its arguments."""

    key: str
    fn: Callable[..., Any]
    args: tuple = ()
    label: str = ""


def run_units(calls: Sequence[Call], scheduler: str = "local", cache: Cache | None = None,
              progress: bool = True, description: str = "study",
              client: Any = None) -> dict[str, Any]:
    """Run calls (cached ones are read back) and return ``{key: result}``.

    Parameters
    ----------
    calls
        The units.
    scheduler
        ``"inprocess"``, ``"local"`` (a LocalCluster of :data:`LOCAL_WORKERS` single-threaded
        processes) or a scheduler address ``"tcp://HOST:PORT"``.
    cache
        Where results are kept between runs (``None``: nothing kept).
    client
        A ``distributed.Client`` to use instead of making one (then ``scheduler`` is unused).

    A unit whose task dies (worker lost, result unpicklable) is returned as the exception's
    text under its key, so the caller reports it.
    """
    cache = cache or Cache(None)
    out: dict[str, Any] = {}
    todo = []
    for c in calls:
        hit = cache.get(c.key)
        if hit is not None:
            out[c.key] = hit
        else:
            todo.append(c)
    if not todo:
        return out
    with _progress(progress) as bar:
        task = bar.add_task(f"{description} ({len(calls) - len(todo)} cached)", total=len(todo))
        if client is None and scheduler == "inprocess":
            for c in todo:
                out[c.key] = c.fn(*c.args)
                cache.put(c.key, out[c.key])
                bar.advance(task)
            return out
        with dask_client(scheduler, client) as cl:
            from distributed import as_completed

            futures = {cl.submit(c.fn, *c.args, key=f"{c.key}-{time.time_ns()}", pure=False): c
                       for c in todo}
            for fut in as_completed(futures):
                c = futures[fut]
                try:
                    out[c.key] = fut.result()
                    cache.put(c.key, out[c.key])
                except Exception as exc:  # a lost task is reported, not dropped
                    out[c.key] = f"task failed: {_describe(exc)}"
                bar.advance(task)
    return out


class _progress:
    def __init__(self, show: bool) -> None:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

        self.bar = Progress("[progress.description]{task.description}", BarColumn(),
                            MofNCompleteColumn(), TimeElapsedColumn(), disable=not show,
                            transient=False)

    def __enter__(self):
        self.bar.__enter__()
        return self.bar

    def __exit__(self, *exc):
        return self.bar.__exit__(*exc)


class dask_client:
    """A distributed client on a LocalCluster or a given scheduler, closed afterwards.

    ``with dask_client("local") as client:`` gives a client (``None`` for ``"inprocess"``);
    pass it to :func:`run_units` calls so that one cluster serves a whole study and its
    workers keep their loaded models and rigs for the renders.
    """

    def __init__(self, scheduler: str, given: Any = None) -> None:
        self.scheduler, self.given = scheduler, given
        self.cluster = self.client = None

    def __enter__(self):
        if self.given is not None or self.scheduler == "inprocess":
            return self.given
        from distributed import Client, LocalCluster

        if self.scheduler == "local":
            self.cluster = LocalCluster(n_workers=LOCAL_WORKERS, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        elif self.scheduler.startswith(("tcp://", "tls://", "inproc://")):
            try:
                self.client = Client(self.scheduler, timeout="20s")
            except OSError as exc:
                raise WorkbenchError(f"option --scheduler: cannot reach {self.scheduler}: "
                                     f"{exc}") from None
        else:
            raise WorkbenchError(f"option --scheduler: {self.scheduler!r} is not 'local', "
                                 "'inprocess' or tcp://HOST:PORT")
        return self.client

    def __exit__(self, *exc):
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def evaluations_by(results: Iterable[UnitResult]) -> dict[tuple[str, str], dict[str, Evaluation]]:
    """``{(method, model): {evaluation key: Evaluation}}`` of the units that ran."""
    return {(r.method, r.model): {e.key: e for e in r.evaluations} for r in results
            if isinstance(r, UnitResult)}
