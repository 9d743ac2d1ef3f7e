"""One model, two deformation methods, the same FAP: both poses and their difference field."""

from __future__ import annotations

import numpy as np

from workbench import methods
from workbench.errors import WorkbenchError
from workbench.mpeg4 import FAPU_DIVISOR
from workbench.view.meshes import part_to_polydata
from workbench.view.plugin import Layer, LayerMesh, Param, PluginParamError
from workbench.view.toolkit import Session, accessory_meshes, fap_request

#: Colour of the parts other than the skin.
ACCESSORY_COLOR = (0.95, 0.95, 0.95)
#: A vertex is in a method's region when it moves by more than this fraction of the largest
#: displacement of the two.
MOVED = 1e-3
#: Normalising FAPU of angle FAPs and frames.
FALLBACK_FAPU = "ES"


class CompareMethods:
    """The same FAP on one model under two deformation methods (:mod:`workbench.methods`).

    Three viewports: the face posed by method A, by method B, each coloured by its vertices'
    displacement, and the neutral face coloured by the length of the difference of the two
    displacement fields, all in base distances of the FAP's FAPU (1 = one MNS0 = 1024 MNS).
    The table gives, per method, the largest displacement, the skin share that moves, and the
    largest and RMS difference. Both methods move the feature point by the same FAP: the
    difference is how the methods spread it over the skin, which is what the model-dependence
    study (``docs/study.md``) compares across models. Both are posed without the fold guard
    (:mod:`workbench.animation.foldguard`): what is compared is the methods themselves.
    """

    name = "compare-methods"
    title = "Compare two deformation methods"
    description = ("The same FAP on one model under two deformation methods (facewb methods): "
                   "both poses and the difference of their displacement fields, in FAPU.")
    parameters = (
        Param("method_a", "str", "paper", "first method (see facewb methods)"),
        Param("method_b", "str", "workbench", "second method"),
        Param("fap", "fap", 4, "FAP number or name (default 4, lower_t_midlip)"),
        Param("value", "float", 200.0, "FAP value in FAPU", minimum=-1e6, maximum=1e6),
        Param("use_session_frame", "bool", False,
              "apply the session's current FAP frame instead of fap = value"),
        Param("cmap", "cmap", "viridis", "colour map of the displacement magnitudes"),
    )
    gallery = {"model": "generic-a", "params": {}, "view": "front"}

    def compute(self, session: Session, method_a: str = "paper", method_b: str = "workbench",
                fap: int | str = 4, value: float = 200.0, use_session_frame: bool = False,
                cmap: str = "viridis") -> Layer:
        """The comparison layer (see the class docstring)."""
        model = session.model
        rigs = []
        for p, name in (("method_a", method_a), ("method_b", method_b)):
            try:
                rigs.append(methods.build(model, name))
            except methods.MethodLoadError as exc:
                raise PluginParamError(f"parameter {p}: {exc}") from None
            except WorkbenchError as exc:
                raise PluginParamError(f"parameter {p}: {name} cannot rig "
                                       f"{model.name!r}: {exc}") from None
        x, f, what = fap_request(session, fap, value, use_session_frame)
        units = f.units if f is not None and not f.is_rotation else FALLBACK_FAPU
        base = rigs[0].kinematics.fapu.unit(units) * FAPU_DIVISOR
        # the methods' own displacement: the fold guard would repair both alike (the study too
        # measures the raw methods)
        posed = [r.pose(x, untangle=False) for r in rigs]
        V = model.skin.vertices
        d = [p[model.skin.name] - V for p in posed]
        mags = [np.linalg.norm(di, axis=1) / base for di in d]
        diff = np.linalg.norm(d[0] - d[1], axis=1) / base
        top = max(float(max(m.max() for m in mags)), 1e-12)
        meshes: list[LayerMesh] = []
        for k, (p, m) in enumerate(zip(posed, mags, strict=True)):
            skin = part_to_polydata(model.skin, p[model.skin.name])
            skin.point_data["displacement"] = m
            meshes.append(LayerMesh(skin, scalars="displacement", cmap=cmap, clim=(0.0, top),
                                    show_scalar_bar=k == 1, scalar_bar_title=f"d / {units}0",
                                    viewport=k))
            for lm in accessory_meshes(model, p, color=ACCESSORY_COLOR, textures=session.textures):
                lm.viewport = k
                meshes.append(lm)
        neutral = part_to_polydata(model.skin)
        neutral.point_data["difference"] = diff
        meshes.append(LayerMesh(neutral, scalars="difference", cmap="magma",
                                clim=(0.0, max(float(diff.max()), 1e-12)),
                                scalar_bar_title=f"|dA - dB| / {units}0", viewport=2))
        for lm in accessory_meshes(model, color=ACCESSORY_COLOR, textures=session.textures):
            lm.viewport = 2
            meshes.append(lm)
        area = _vertex_area(V, model.skin.faces)
        moving = [m > MOVED * top for m in mags]
        either = moving[0] | moving[1]
        rms = float(np.sqrt(np.mean(diff[either] ** 2))) if either.any() else 0.0
        table = [{"field": name, f"max ({units}0)": float(m.max()),
                  f"RMS over moving ({units}0)": float(np.sqrt(np.mean(m[either] ** 2)))
                  if either.any() else 0.0,
                  "moving skin share": float(area[mv].sum() / area.sum())}
                 for name, m, mv in zip((method_a, method_b), mags, moving, strict=True)]
        table.append({"field": "difference", f"max ({units}0)": float(diff.max()),
                      f"RMS over moving ({units}0)": rms,
                      "moving skin share": float(area[either].sum() / area.sum())})
        return Layer(self.title, meshes, n_viewports=3,
                     titles=[method_a, method_b, f"|{method_a} - {method_b}|"], table=table,
                     notes=[f"{model.name} posed with {what} by {method_a} and {method_b}; "
                            "RMS over the vertices either method moves"])


def _vertex_area(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    from workbench.geometry import topology

    out = np.zeros(len(V))
    np.add.at(out, F.ravel(), np.repeat(topology.face_areas(V, F) / 3.0, 3))
    return out
