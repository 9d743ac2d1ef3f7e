"""Mesh measures MeshLab computes best: self-intersections, Hausdorff distance (pymeshlab).

pymeshlab is imported on first use (loading MeshLab's plugins takes a while).
"""

from __future__ import annotations

import numpy as np


def _meshset(*meshes: tuple[np.ndarray, np.ndarray]):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    for V, F in meshes:
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(V, dtype=np.float64),
                                   face_matrix=np.asarray(F, dtype=np.int32)))
    return ms


def self_intersecting_faces(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Indices of the triangles that intersect another triangle of the same mesh.

    Parameters
    ----------
    V
        (n, 3) vertex positions (model units).
    F
        (m, 3) triangle indices.

    Returns
    -------
    numpy.ndarray
        Sorted int64 face indices (MeshLab's "select self-intersecting faces";
        triangles that only share an edge or a vertex do not count).
    """
    if len(F) == 0:
        return np.zeros(0, dtype=np.int64)
    ms = _meshset((V, F))
    ms.compute_selection_by_self_intersections_per_face()
    return np.flatnonzero(ms.current_mesh().face_selection_array()).astype(np.int64)


def hausdorff_distance(
    V: np.ndarray, F: np.ndarray, V_target: np.ndarray, F_target: np.ndarray,
    samples: int | None = None,
) -> dict[str, float]:
    """Distance from a surface to a target surface, sampled (MeshLab's Hausdorff filter).

    Parameters
    ----------
    V, F
        The surface sampled (its vertices plus ``samples`` points on its faces).
    V_target, F_target
        The surface distances are measured to (closest point on it).
    samples
        Number of sample points; default: 10 times the vertex count.

    Returns
    -------
    dict
        ``max``, ``mean``, ``rms`` distances (model units) and ``n_samples``;
        one-sided (surface to target).
    """
    ms = _meshset((V, F), (V_target, F_target))
    n = int(samples if samples is not None else 10 * len(V))
    res = ms.get_hausdorff_distance(sampledmesh=0, targetmesh=1, samplevert=True,
                                    sampleface=True, samplenum=n)
    return {"max": float(res["max"]), "mean": float(res["mean"]), "rms": float(res["RMS"]),
            "n_samples": int(res["n_samples"])}
