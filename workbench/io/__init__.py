"""Readers and writers, one module per file format.

Every reader parses its file into plain arrays and returns a
:class:`~workbench.model.FaceModel` (mesh formats) or a mapping of
:class:`~workbench.model.FeaturePoint` (feature-point formats). Errors name the
file and line (:class:`~workbench.errors.ParseError`).

:func:`load_model` is the one entry point the rest of the workbench uses: it
picks the mesh reader by extension and the feature points from ``points`` or
from a file next to the mesh with the same stem (``NAME.fp.json``, our format;
``NAME.fdp``, Xface).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench.errors import ModelError, WorkbenchError
from workbench.model import FaceModel

# extension -> "module:function"; modules are imported only when used so that
# reading an OBJ never pays for the VRML parser and vice versa.
MESH_READERS: dict[str, str] = {
    ".wrl": "workbench.io.vrml:read_vrml",
    ".vrml": "workbench.io.vrml:read_vrml",
    ".obj": "workbench.io.meshfile:read_mesh",
    ".ply": "workbench.io.meshfile:read_mesh",
    ".stl": "workbench.io.meshfile:read_mesh",
    ".wfm": "workbench.io.wfm:read_wfm",
    ".vtx": "workbench.io.greta:read_greta",
}

MESH_WRITERS: dict[str, str] = {
    ".wrl": "workbench.io.vrml:write_vrml",
    ".obj": "workbench.io.meshfile:write_obj",
}

# suffix (matched on the end of the file name) -> "module:function"; each
# function takes (path, model) and returns a mapping id -> FeaturePoint.
POINT_READERS: dict[str, str] = {
    ".fp.json": "workbench.io.points:read_points",
    ".fdp": "workbench.io.xface_fdp:read_fdp",
    "_fdps.txt": "workbench.io.greta:read_greta_points",
}

#: The suffix of our own feature-point file written next to a mesh.
POINTS_SUFFIX = ".fp.json"


def _resolve(spec: str) -> Callable:
    mod, _, fn = spec.partition(":")
    return getattr(importlib.import_module(mod), fn)


def _suffix(path: Path, table: dict[str, str]) -> str | None:
    name = path.name.lower()
    for suf in sorted(table, key=len, reverse=True):
        if name.endswith(suf):
            return suf
    return None


def points_file_for(mesh_path: str | Path) -> Path | None:
    """The feature-point file that sits next to a mesh, if there is one."""
    mesh_path = Path(mesh_path)
    stem = mesh_path.with_suffix("")
    for suf in (POINTS_SUFFIX, ".fdp", ".FDP"):
        cand = stem.with_name(stem.name + suf)
        if cand.exists():
            return cand
    return None


def read_points_file(path: str | Path, model: FaceModel) -> dict:
    """Read a feature-point file of any known format against ``model``."""
    path = Path(path)
    if not path.exists():
        raise WorkbenchError(f"{path}: no such feature-point file")
    suf = _suffix(path, POINT_READERS)
    if suf is None:
        raise WorkbenchError(
            f"{path}: unknown feature-point format (known: {', '.join(POINT_READERS)})"
        )
    return _resolve(POINT_READERS[suf])(path, model)


#: Largest coordinate magnitude a face model may have, model units: a face is about
#: 0.2 m, 200 mm or 2e5 um; 3e38 is a corrupt binary STL, not a face.
MAX_COORDINATE = 1e9


def _check_extent(path: Path, model: FaceModel) -> None:
    """Refuse a model whose coordinates no unit of length makes a face of."""
    for part in model.parts.values():
        if len(part.vertices) and np.abs(part.vertices).max() > MAX_COORDINATE:
            big = float(np.abs(part.vertices).max())
            raise ModelError(f"{path}: part {part.name!r} has coordinates up to {big:.3g} model "
                             f"units (more than {MAX_COORDINATE:g}): not a face in any unit; "
                             "a corrupt file?")


def load_model(path: str | Path, points: str | Path | None = None) -> FaceModel:
    """Read a face model and its feature points.

    Parameters
    ----------
    path
        Mesh file: VRML97 ``.wrl``, ``.obj``, ``.ply``, ``.stl``, CANDIDE
        ``.wfm`` or Greta ``.vtx``.
    points
        Feature-point file; by default the one next to the mesh
        (:func:`points_file_for`). Points the mesh file itself carries are
        kept unless the points file redefines them.

    Returns
    -------
    FaceModel
    """
    path = Path(path)
    if not path.exists():
        raise WorkbenchError(f"{path}: no such file")
    suf = _suffix(path, MESH_READERS)
    if suf is None:
        raise WorkbenchError(
            f"{path}: unknown mesh format {path.suffix!r} (known: {', '.join(MESH_READERS)})"
        )
    model = _resolve(MESH_READERS[suf])(path)
    _check_extent(path, model)
    pfile = Path(points) if points is not None else points_file_for(path)
    if pfile is not None:
        fps = dict(model.feature_points)
        fps.update(read_points_file(pfile, model))
        model = model.with_feature_points(fps)
        if pfile.name.lower().endswith(".fdp"):
            # An Xface .fdp header declares the FAPU distances; FaceModel.fapu()
            # uses them where the feature points cannot measure one.
            from workbench.io.xface_fdp import read_fdp_file

            model = model.replace(declared_fapu=read_fdp_file(pfile).fapu)
        elif pfile.name.lower().endswith(POINTS_SUFFIX):
            # our own file carries the FAPU the model's source declared (written by save_model)
            from workbench.io.points import parse_points

            declared = parse_points(pfile).fapu
            if declared:
                model = model.replace(declared_fapu={**model.declared_fapu, **declared})
    elif not model.feature_points:
        from workbench.io.known import known_points

        fps = known_points(model, path)
        if fps:
            model = model.with_feature_points(fps)
    return model


def save_model(model: FaceModel, path: str | Path, points: bool = True) -> list[Path]:
    """Write a model (``.wrl`` or ``.obj``) and, with ``points``, its ``.fp.json`` beside it.

    Returns the paths written. Each file is written atomically.
    """
    path = Path(path)
    suf = _suffix(path, MESH_WRITERS)
    if suf is None:
        raise WorkbenchError(
            f"{path}: cannot write {path.suffix!r} (writable: {', '.join(MESH_WRITERS)})"
        )
    _resolve(MESH_WRITERS[suf])(model, path)
    written = [path]
    if points:
        from workbench.io.points import write_points

        ppath = path.with_suffix("").with_name(path.stem + POINTS_SUFFIX)
        write_points(model, ppath)
        written.append(ppath)
    return written
