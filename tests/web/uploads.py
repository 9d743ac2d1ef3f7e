"""Helpers the import tests share (with and without a browser): defective models and the
bytes of their files as an upload. Imported by bare name (``from uploads import ...``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.io import save_model
from workbench.model import FaceModel, Part


def defective(model: FaceModel) -> FaceModel:
    """``model`` with skin defects that keep every existing vertex index: a repeated face, a
    vertex coincident with another and a face on it, and a vertex no face uses."""
    skin = model.skin
    V, F = skin.vertices, skin.faces
    a, b, c = (int(i) for i in F[0])
    n = len(V)
    V2 = np.vstack([V, V[a], V[a] + [0.0, 0.0, -500.0]])  # n: copy of a; n + 1: unused
    F2 = np.vstack([F, F[0], [[n, b, c]]])
    return model.with_part(Part(skin.name, V2, F2, role="skin", pivot=skin.pivot,
                                color=skin.color))


def upload_files(model: FaceModel, tmp_path: Path, name: str = "face.obj") -> dict[str, bytes]:
    """Write ``model`` as ``name`` (with its points) under ``tmp_path``; {file name: bytes}."""
    written = save_model(model, tmp_path / name)
    return {p.name: p.read_bytes() for p in written}
