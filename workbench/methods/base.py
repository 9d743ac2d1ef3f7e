"""The contract of a deformation method, its parameters, and the rig it becomes.

A method turns a neutral :class:`~workbench.model.FaceModel` into skin weights: a sparse
(n_skin, K) matrix ``W`` whose column j says how far each skin vertex follows feature
point j (``kinematics.fp_ids`` order), so that ``V_skin + W @ D`` is the deformed skin for
feature-point displacements ``D`` (K, 3), model units. Everything else of the rig — the jaw
group, eyeballs, teeth and tongue, the FAP arithmetic — is today's rig
(:func:`workbench.animation.rig.build_rig`) unchanged: :func:`rig_from_weights` puts the
method's ``W`` into it. A method therefore only decides how the skin follows its feature
points, which is the question the model-dependence study asks.

Every rig made here moves each skin feature point by exactly its displacement: the rows of
the vertices that carry feature points are set to the unit row (shared equally by points on
one vertex), as the workbench rig does; :attr:`Rig.row_error` says how far the method's own
row was from it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Protocol, runtime_checkable

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from workbench.animation import rig as rig_module
from workbench.animation.rig import Rig
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.model import FaceModel

__all__ = [
    "ES_PER_SIZE",
    "Method",
    "MethodNotApplicable",
    "MethodParam",
    "base_rig",
    "eye_separation",
    "feature_sites",
    "moving_columns",
    "moving_points",
    "resolve_params",
    "rig_from_weights",
    "skin_points",
    "weight_matrix",
]

#: ES0 over the skin's bounding-box diagonal on the generic faces: stands in for ES0 where a
#: model's points cannot measure it (Greta has no pupils), as the workbench rig does.
ES_PER_SIZE = 0.165
#: Feature points closer than this fraction of the face size make one site.
COINCIDENT = 1e-9
#: Parameter kinds a method may declare.
PARAM_KINDS = ("float", "int", "str", "choice")


class MethodNotApplicable(WorkbenchError):
    """The method needs something this model does not carry (e.g. per-vertex FAP units)."""


@dataclass(frozen=True)
class MethodParam:
    """One parameter of a method.

    Parameters
    ----------
    name
        Keyword of :meth:`Method.weights`.
    kind
        One of :data:`PARAM_KINDS`.
    default
        Value used when none is given.
    help
        One line, with the unit (hops, ES0, ...).
    choices
        Allowed values of a ``"choice"``.
    minimum
        Smallest allowed value of a number (inclusive), optional.
    """

    name: str
    kind: str
    default: Any
    help: str = ""
    choices: tuple[str, ...] = ()
    minimum: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in PARAM_KINDS:
            raise WorkbenchError(f"parameter {self.name}: unknown kind {self.kind!r}")

    def parse(self, value: Any) -> Any:
        """Convert a given value (text from a command line, or a number) and check it.

        Raises
        ------
        WorkbenchError
            Naming the parameter, the value and what was expected.
        """
        try:
            if self.kind == "float":
                out: Any = float(value)
                ok = np.isfinite(out)
            elif self.kind == "int":
                out = int(value)
                ok = float(value) == out
            else:
                out, ok = str(value), True
        except (TypeError, ValueError):
            ok, out = False, value
        if not ok:
            raise WorkbenchError(f"parameter {self.name}: {value!r} is not a finite {self.kind}")
        if self.kind == "choice" and out not in self.choices:
            raise WorkbenchError(
                f"parameter {self.name}: {out!r} is not one of {', '.join(self.choices)}")
        if self.minimum is not None and self.kind in ("float", "int") and out < self.minimum:
            raise WorkbenchError(f"parameter {self.name}: {out} is below {self.minimum:g}")
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON form (``facewb methods --json``)."""
        d = {"name": self.name, "kind": self.kind, "default": self.default, "help": self.help}
        if self.choices:
            d["choices"] = list(self.choices)
        return d


@runtime_checkable
class Method(Protocol):
    """What a deformation method provides (registered in entry-point group ``facewb.methods``).

    Attributes
    ----------
    name
        Registry name (``"paper"``).
    description
        One line for ``facewb methods``.
    parameters
        Its :class:`MethodParam` s.
    """

    name: str
    description: str
    parameters: tuple[MethodParam, ...]

    def weights(self, model: FaceModel, base: Rig, **params: Any) -> sp.csr_matrix:
        """(n_skin, K) skin weights of ``model`` (columns in ``base.kinematics.fp_ids`` order).

        ``base`` is the workbench rig of the same model (its kinematics, sites, skin weights),
        for methods that start from it. Raise :class:`MethodNotApplicable` when the model
        lacks what the method needs.
        """
        ...


# -- the base rig ----------------------------------------------------------------------

_BASE: dict[int, tuple[FaceModel, Rig]] = {}
_BASE_KEEP = 8


def base_rig(model: FaceModel) -> Rig:
    """The workbench rig of ``model`` (built once per model object and process).

    Methods reuse its rigid parts, tongue and kinematics, and some its weights or sites; a
    study builds every method on a model from the same one.
    """
    entry = _BASE.get(id(model))
    # The entry holds its model: a collected model's id may be reused by a new one.
    if entry is None or entry[0] is not model:
        if len(_BASE) >= _BASE_KEEP:
            _BASE.pop(next(iter(_BASE)))
        entry = (model, rig_module.build_rig(model))
        _BASE[id(model)] = entry
    return entry[1]


def eye_separation(model: FaceModel, base: Rig) -> float:
    """ES0 of the model, model units, or :data:`ES_PER_SIZE` of its size where unmeasurable."""
    try:
        es = base.kinematics.fapu.base("ES")
    except FeaturePointError:
        es = None
    if es is None or not np.isfinite(es) or es <= 0:
        es = ES_PER_SIZE * model.size
    return float(es)


def skin_points(model: FaceModel, base: Rig) -> dict[int, list[int]]:
    """Skin vertex -> columns of the feature points bound to it (in kinematics order)."""
    skin = model.skin.name
    out: dict[int, list[int]] = {}
    for c, k in enumerate(base.kinematics.fp_ids):
        fp = model.feature_points[k]
        if fp.bound and fp.part == skin:
            out.setdefault(int(fp.vertex), []).append(c)
    return out


def feature_sites(model: FaceModel, fp_ids: tuple[str, ...]) -> tuple[np.ndarray, list[list[int]]]:
    """Sites of feature points, those on one spot merged (as calibration merges them).

    Returns
    -------
    (sites, owners)
        (M, 3) site positions, model units, and for each site the columns (indices into
        ``fp_ids``) of the feature points on it.
    """
    P = np.array([model.position(k) for k in fp_ids]).reshape(-1, 3)
    pairs = cKDTree(P).query_pairs(COINCIDENT * model.size, output_type="ndarray")
    G = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(P),) * 2)
    _, label = connected_components(G, directed=False)
    owners = [np.flatnonzero(label == g).tolist() for g in range(label.max() + 1)]
    return np.array([P[o[0]] for o in owners]), owners


def moving_points(model: FaceModel, base: Rig) -> list[tuple[int, int, int]]:
    """``(vertex, column, points on that vertex)`` of every skin feature point a FAP moves
    (the columns a method fills; points on one vertex share it)."""
    moves = moving_columns(base)
    return [(v, c, len(cols)) for v, cols in skin_points(model, base).items() for c in cols
            if moves[c]]


def weight_matrix(n: int, K: int, columns: Mapping[int, tuple[np.ndarray, np.ndarray]]
                  ) -> sp.csr_matrix:
    """(n, K) CSR from ``{column: (rows, weights)}`` (absent columns are zero)."""
    if not columns:
        return sp.csr_matrix((n, K))
    rows = np.concatenate([np.asarray(r, dtype=np.int64) for r, _ in columns.values()])
    data = np.concatenate([np.asarray(w, dtype=np.float64) for _, w in columns.values()])
    cols = np.concatenate([np.full(len(r), c) for c, (r, _) in columns.items()])
    return sp.csr_matrix((data, (rows, cols)), shape=(n, K))


def moving_columns(base: Rig) -> np.ndarray:
    """(K,) bool: feature points some FAP translates (the columns a skin weight may use)."""
    return np.abs(base.kinematics.basis).sum(axis=(0, 2)) > 0


def rig_from_weights(model: FaceModel, base: Rig, W: sp.spmatrix, method: str,
                     notes: tuple[str, ...] = ()) -> Rig:
    """Today's rig with the skin operator replaced by a method's weights.

    Parameters
    ----------
    model
        The neutral face.
    base
        Its workbench rig (:func:`base_rig`): jaw group, eyeballs, teeth, tongue and FAP
        arithmetic are kept as they are.
    W
        (n_skin, K) weights of the method.
    method
        Its name, for the notes.
    notes
        Remarks of the method.

    Returns
    -------
    Rig
        Weights of non-moving feature points dropped, feature-point rows set to the unit row,
        ``row_error`` the largest deviation of the method's own rows from it.

    Raises
    ------
    WorkbenchError
        ``W`` has the wrong shape or non-finite weights.
    """
    n, K = model.skin.n_vertices, len(base.kinematics.fp_ids)
    W = sp.csr_matrix(W, dtype=np.float64)
    if W.shape != (n, K):
        raise WorkbenchError(f"method {method}: weights are {W.shape}, the rig needs {(n, K)}")
    if not np.isfinite(W.data).all():
        raise WorkbenchError(f"method {method}: non-finite weights on model {model.name!r}")
    moves = moving_columns(base)
    W = sp.csr_matrix(W @ sp.diags(moves.astype(np.float64)))
    W = W.tolil()
    row_error = 0.0
    for v, cols in skin_points(model, base).items():
        want = np.zeros(K)
        for c in cols:
            if moves[c]:
                want[c] = 1.0 / len(cols)
        row_error = max(row_error, float(np.abs(W[v].toarray().ravel() - want).max()))
        W[v] = want
    W = sp.csr_matrix(W)
    W.eliminate_zeros()
    W.sort_indices()
    return dataclasses.replace(
        base, W=W, row_error=row_error, extents=MappingProxyType({}),
        notes=(f"deformation method {method}", *notes, *base.notes))


def resolve_params(method: Method, given: Mapping[str, Any]) -> dict[str, Any]:
    """Defaults filled in, given values parsed; an unknown name is refused by name."""
    known = {p.name: p for p in method.parameters}
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise WorkbenchError(
            f"method {method.name}: unknown parameter {unknown[0]!r} "
            f"(parameters: {', '.join(known) or 'none'})")
    return {name: p.parse(given[name]) if name in given else p.default
            for name, p in known.items()}
