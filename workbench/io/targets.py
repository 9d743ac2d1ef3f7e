"""Calibration targets read from files: feature-point positions to deform a model onto.

Calibration (:mod:`workbench.prepare.calibrate`) takes targets as a mapping
from feature-point id to a position; this module is where they come from:

- our feature-point file ``*.fp.json`` (its stored positions; no mesh needed),
- an Xface ``.fdp`` (it holds vertex indices, so the rest mesh its
  ``<source>`` names, next to it, is read for the positions),
- any mesh file :func:`workbench.io.load_model` reads, with its feature points
  (:func:`targets_of_model`; an embedded dataset is resolved by
  :func:`workbench.datasets.resolve_model` first).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from workbench.errors import FeaturePointError, WorkbenchError
from workbench.model import FaceModel


@dataclass(frozen=True)
class TargetSet:
    """Calibration targets and where they came from.

    Attributes
    ----------
    points
        Target position by feature-point id, in the target's units.
    description
        Where they came from, for messages and reports (a path, a model name).
    model
        The target model when the targets come with a mesh (``None`` for a
        point file): calibration then measures the surface distance to its skin.
    """

    points: dict[str, np.ndarray]
    description: str
    model: FaceModel | None = None

    @property
    def surface(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(V, F)`` of the target's skin, or ``None`` without a mesh."""
        if self.model is None:
            return None
        return self.model.skin.vertices, self.model.skin.faces

    @property
    def units(self) -> str | None:
        """The target model's units, or ``None`` when a point file does not say."""
        return None if self.model is None else self.model.units


def targets_from_model(target: FaceModel) -> dict[str, np.ndarray]:
    """Another model's feature-point positions as calibration targets (its units)."""
    return {i: np.array(p) for i, p in target.positions().items()}


def targets_of_model(target: FaceModel, description: str | None = None) -> TargetSet:
    """A model's feature points as a :class:`TargetSet` (its skin for surface distances)."""
    return TargetSet(targets_from_model(target), description or target.name, target)


def read_targets(path: str | Path) -> TargetSet:
    """Targets from a ``.fp.json``, an Xface ``.fdp`` or a mesh file (see the module docstring).

    Raises
    ------
    WorkbenchError
        No such file; an ``.fdp`` whose mesh is not next to it.
    FeaturePointError
        A ``.fp.json`` point without a stored position.
    ParseError
        From the readers, naming file and line.
    """
    path = Path(path)
    if not path.exists():
        raise WorkbenchError(f"{path}: no such file")
    name = path.name.lower()
    if name.endswith(".fp.json"):
        from workbench.io.points import parse_points

        doc = parse_points(path)
        missing = [r.id for r in doc.points if r.position is None]
        if missing:
            raise FeaturePointError(
                f"{path}: points {', '.join(missing)} have no position; use the mesh instead"
            )
        return TargetSet({r.id: np.asarray(r.position, dtype=np.float64) for r in doc.points},
                         str(path))
    from workbench.io import load_model

    if name.endswith(".fdp"):
        from workbench.io.xface_fdp import read_fdp_file

        fdp = read_fdp_file(path)
        meshes = [f for e in fdp.entities if e.alias.lower() == "rest" for f, _ in e.meshes]
        meshes = meshes or [f for e in fdp.entities for f, _ in e.meshes]
        mesh = next((path.parent / f for f in meshes if (path.parent / f).exists()), None)
        if mesh is None:
            raise WorkbenchError(
                f"{path}: an .fdp holds vertex indices, not positions, and its mesh "
                f"({', '.join(meshes) or 'none named'}) is not next to it"
            )
        return targets_of_model(load_model(mesh, points=path), f"{path} on {mesh.name}")
    return targets_of_model(load_model(path), str(path))
