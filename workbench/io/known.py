"""Feature points for well-known third-party meshes that come without any.

Some public face meshes have documented vertex semantics but no MPEG-4
feature-point file. The workbench ships a binding for each, in its own format
(:mod:`workbench.io.points`), under ``workbench/io/bindings/``, and recognises
the mesh by its content, not its file name:

========================  =========================  ========  ==================================
binding                   mesh                       vertices  vertex semantics from
========================  =========================  ========  ==================================
``candide3.fp.json``      CANDIDE-3.1.6 ``.wfm``     113       visage|SDK ``candide3.fdp``,
                                                               Ahlberg's vertex list
``mediapipe_canonical``   MediaPipe canonical face   468       MediaPipe landmark numbering
``.fp.json``              (``Apple ModelIO`` export)           (see the file's ``source``)
``sfm_reference.fp.json`` Surrey Face Model          845       eos ``ibug_to_sfm.txt`` (iBUG 68)
                          ``sfm_reference.obj``
========================  =========================  ========  ==================================

Each file's ``source`` field states where every fact came from and each
point's ``note`` why its vertex was chosen. Points a mesh cannot carry (ears
of a face mask, tongue, teeth) are absent; pupils of meshes without eyeballs
are free points at the centre of the eye opening (flag ``"derived"``).

Recognition: :func:`mesh_fingerprint` of the skin's vertices, i.e. the vertex
count and a SHA-256 of the coordinates rounded to 1e-4 model units (so the
same file read by any of the workbench's readers, or re-saved with
:func:`~workbench.io.meshfile.write_obj`, matches; a scaled, posed or
re-ordered copy does not, because its numbering or shape may differ).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from importlib import resources
from os import PathLike
from typing import TYPE_CHECKING

import numpy as np

from workbench.io.points import parse_points, resolve_points
from workbench.model import FaceModel, FeaturePoint

if TYPE_CHECKING:
    from importlib.resources.abc import Traversable

__all__ = ["KnownMesh", "KNOWN_MESHES", "mesh_fingerprint", "identify", "known_points",
           "binding_file"]


@dataclass(frozen=True)
class KnownMesh:
    """A third-party mesh the workbench has a feature-point binding for.

    Attributes
    ----------
    key
        Short name, e.g. ``"candide3"``.
    title
        What the mesh is.
    binding
        File name of the binding under ``workbench/io/bindings/``.
    fingerprint
        :func:`mesh_fingerprint` of the mesh's vertices.
    """

    key: str
    title: str
    binding: str
    fingerprint: str


KNOWN_MESHES: tuple[KnownMesh, ...] = (
    KnownMesh("candide3", "CANDIDE-3.1.6 wireframe (J. Ahlberg), candide3.wfm",
              "candide3.fp.json", "113:73168bbcc095460c"),
    KnownMesh("mediapipe-canonical",
              "MediaPipe canonical face model as exported by Apple ModelIO (mirrored, posed, "
              "vertices not in landmark order), canonical_face_model.obj",
              "mediapipe_canonical.fp.json", "468:4cb981c37832252a"),
    KnownMesh("sfm-reference", "Surrey Face Model reference shape (eos), sfm_reference.obj",
              "sfm_reference.fp.json", "845:7523e28d07cb833b"),
)


def mesh_fingerprint(vertices: np.ndarray) -> str:
    """Content fingerprint of a vertex array.

    Parameters
    ----------
    vertices
        (n, 3) positions in model units, in the mesh's vertex order.

    Returns
    -------
    str
        ``"<n>:<16 hex digits>"``: the vertex count and the start of the
        SHA-256 of the coordinates rounded to multiples of 1e-4 (as
        little-endian int64, so ``-0.0`` and ``0.0`` agree).
    """
    V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    q = np.rint(np.clip(V, -1e12, 1e12) * 1e4).astype("<i8")
    return f"{len(V)}:{hashlib.sha256(q.tobytes()).hexdigest()[:16]}"


def identify(model: FaceModel) -> KnownMesh | None:
    """The known mesh whose fingerprint the model's skin has, or ``None``."""
    fp = mesh_fingerprint(model.skin.vertices)
    return next((k for k in KNOWN_MESHES if k.fingerprint == fp), None)


def binding_file(known: KnownMesh) -> Traversable:
    """The packaged binding file of a known mesh."""
    return resources.files(__package__).joinpath("bindings", known.binding)


def known_points(
    model: FaceModel, path: str | PathLike[str] | None = None
) -> dict[str, FeaturePoint] | None:
    """Feature points of a recognised third-party mesh.

    Parameters
    ----------
    model
        A model as read from the mesh file; its skin is fingerprinted.
    path
        The mesh file (informational; recognition uses the content only).

    Returns
    -------
    dict or None
        Feature-point id -> :class:`~workbench.model.FeaturePoint` bound to
        the model's skin (free points in model units), in the standard's
        order; ``None`` when the mesh is not one of :data:`KNOWN_MESHES`.
    """
    known = identify(model)
    if known is None:
        return None
    with resources.as_file(binding_file(known)) as p:
        doc = parse_points(p)
    rename = {r.part: model.skin.name for r in doc.points if r.part is not None}
    return resolve_points(doc, model, parts=rename)
