"""Deformation methods behind one interface (entry-point group ``facewb.methods``).

A method (:class:`~workbench.methods.base.Method`) turns a neutral face model into the skin
weights of a rig; :func:`build` makes the rig, keeping the rigid parts of today's rig. The
built-in methods are registered through the same group a third-party package would use::

    [project.entry-points."facewb.methods"]
    my-method = "my_package.my_method:MyMethod"

Discovery is lazy, as for plugins (:mod:`workbench.view.plugin`): :func:`discover` reads the
entry-point metadata only; :func:`load_method` imports one method on first use; a method that
fails to load is reported by name with its error (:class:`MethodLoadError`) and never breaks
the others; :func:`describe` lists every method as plain data (for ``facewb methods``, the web
app's method chooser, the study). Calling one::

    from workbench import methods
    rig = methods.build(model, "paper", depth=6)     # a workbench.animation.rig.Rig
"""

from __future__ import annotations

from typing import Any

from workbench.entrypoints import Entry, declared, load_entry
from workbench.errors import WorkbenchError
from workbench.methods.base import (
    Method,
    MethodNotApplicable,
    MethodParam,
    base_rig,
    resolve_params,
    rig_from_weights,
)
from workbench.model import FaceModel

__all__ = [
    "DEFAULT_METHOD",
    "METHOD_GROUP",
    "Method",
    "MethodEntry",
    "MethodLoadError",
    "MethodNotApplicable",
    "MethodParam",
    "build",
    "describe",
    "discover",
    "load_method",
    "resolve_params",
]

#: The entry-point group every deformation method registers in.
METHOD_GROUP = "facewb.methods"
#: The method every front end uses unless told otherwise: today's rig.
DEFAULT_METHOD = "workbench"


class MethodLoadError(WorkbenchError):
    """A method is unknown, failed to import, or does not satisfy :class:`Method`."""


#: A declared method: its name, ``module:attr`` target and the distribution providing it.
MethodEntry = Entry

_LOADED: dict[str, Method] = {}


def discover() -> dict[str, MethodEntry]:
    """Declared methods by name, without importing any of them."""
    return declared(METHOD_GROUP)


def load_method(name: str) -> Method:
    """Import a method by entry-point name and return an instance (cached).

    Raises
    ------
    MethodLoadError
        Unknown name (the known ones listed), the import raised, or the object lacks
        ``name``/``description``/``parameters``/``weights``.
    """
    return load_entry(METHOD_GROUP, name, kind="method", noun="deformation method",
                      error=MethodLoadError, contract=Method,
                      required=("name", "description", "parameters", "weights"), cache=_LOADED)


def describe() -> list[dict[str, Any]]:
    """Every declared method as plain data: name, description, parameters, load error.

    Returns
    -------
    list of dict
        ``{"name", "description", "parameters": [MethodParam.as_dict()...], "target",
        "distribution", "error"}`` sorted by name; ``error`` is ``None`` for a method that
        loads (then ``description`` and ``parameters`` are filled).
    """
    out = []
    for entry in discover().values():
        row: dict[str, Any] = {"name": entry.name, "description": "", "parameters": [],
                               "target": entry.target, "distribution": entry.distribution,
                               "error": None}
        try:
            m = load_method(entry.name)
            row["description"] = m.description
            row["parameters"] = [p.as_dict() for p in m.parameters]
        except MethodLoadError as exc:
            row["error"] = str(exc)
        out.append(row)
    return out


def build(model: FaceModel, method: str = DEFAULT_METHOD, **params: Any):
    """The rig of ``model`` under a deformation method.

    Parameters
    ----------
    model
        The neutral face.
    method
        Registry name (:func:`discover`).
    **params
        The method's parameters (text or values; unknown names refused).

    Returns
    -------
    workbench.animation.rig.Rig
        ``workbench`` with no parameters returns today's rig itself.

    Raises
    ------
    MethodLoadError, MethodNotApplicable, WorkbenchError
    """
    m = load_method(method)
    values = resolve_params(m, params)
    base = base_rig(model)
    # The rig's own model: the rig may complete it (feature points derived from the
    # standard's location constraints), and the columns follow its points.
    face = base.model
    W = m.weights(face, base, **values)
    if W is base.W:
        return base
    shown = ", ".join(f"{k}={v}" for k, v in values.items())
    return rig_from_weights(face, base, W, method, (f"{method}: {shown}",) if shown else ())
