"""What ``facewb info`` reports about a model, as one JSON-ready dict.

Pure aggregation of other modules' measures: part counts and topology
(:mod:`workbench.geometry.topology`), feature points defined/missing per group,
FAPU (:mod:`workbench.mpeg4.fapu`) and violated location constraints
(:mod:`workbench.mpeg4.constraints`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from workbench import mpeg4
from workbench.animation.followers import part_follows
from workbench.geometry import topology
from workbench.model import FaceModel, fp_sort_key
from workbench.prepare.neutral import neutral_report


def summarize(model: FaceModel) -> dict[str, Any]:
    """Facts about ``model``; every value is JSON-serialisable.

    Keys: ``name, units, size, provenance, parts`` (list of ``{name, role,
    n_vertices, n_faces, topology, texture, follows}``: ``texture`` the image's file name
    or ``None``, ``follows`` what the part moves with,
    :func:`workbench.animation.followers.part_follows`), ``feature_points`` (``{defined, missing,
    by_group, flagged}``), ``fapu`` (base distances in model units, ``None``
    where not measurable), ``fapu_units`` (per-FAPU model units, /1024),
    ``fapu_problems``, ``fapu_notes``, ``constraints`` (violations), ``constraints_unchecked``,
    ``neutral`` (list of ``{rule, status, detail}``, status ``holds``/``off``/``not
    checkable``: :func:`workbench.prepare.neutral.neutral_report`).
    """
    follows = part_follows(model)
    parts = []
    for p in model.parts.values():
        parts.append(
            {
                "name": p.name,
                "role": p.role,
                "n_vertices": p.n_vertices,
                "n_faces": p.n_faces,
                "topology": topology.measure(p.vertices, p.faces).as_dict(),
                "texture": None if p.texture is None else Path(p.texture).name,
                "follows": follows[p.name],
            }
        )
    all_ids = [fp.id for fp in mpeg4.feature_points()]
    defined = list(model.feature_points)
    missing = [i for i in all_ids if i not in model.feature_points]
    by_group: dict[str, dict[str, list[str]]] = {}
    for fp_id in all_ids:
        g = fp_id.split(".")[0]
        slot = by_group.setdefault(g, {"defined": [], "missing": []})
        slot["defined" if fp_id in model.feature_points else "missing"].append(fp_id)
    flagged = {i: list(fp.flags) for i, fp in model.feature_points.items() if fp.flags}

    positions = model.positions()
    fapu = model.fapu()
    check = mpeg4.check_constraints(positions, scale=model.size)
    return {
        "name": model.name,
        "units": model.units,
        "size": model.size,
        "provenance": {
            "source": model.provenance.source,
            "format": model.provenance.format,
            "notes": list(model.provenance.notes),
        },
        "parts": parts,
        "feature_points": {
            "defined": sorted(defined, key=fp_sort_key),
            "missing": missing,
            "by_group": by_group,
            "flagged": flagged,
        },
        "fapu": fapu.base_distances(),
        "fapu_units": fapu.unit_values(),
        "fapu_problems": [f"{k}: {v}" for k, v in fapu.problems.items()],
        "fapu_notes": list(fapu.notes),
        "constraints": [v.as_dict() for v in check.violations],
        "constraints_unchecked": [c.as_dict() for c in check.unchecked],
        "neutral": [c.as_dict() for c in neutral_report(model)],
    }
