"""What the page's *Method* panel does without the web: the deformation methods offered and
the rig options a choice makes.

The methods are those of the registry (:func:`workbench.methods.describe`, the list
``facewb methods --json`` prints); a choice becomes the session's ``rig_options``
(``{"method": NAME, **parameters}``, see :class:`workbench.view.session.Session`), checked
against the method's parameters before the workspace changes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def method_items(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Items of the page's method select: ``title``, ``value``, ``props`` (disabled when the
    method failed to load), from :func:`workbench.methods.describe` rows."""
    return [{"title": r["name"], "value": r["name"],
             "props": {"disabled": r.get("error") is not None,
                       "subtitle": r.get("error") or r.get("description", "")}}
            for r in rows]


def param_fields(row: dict[str, Any]) -> list[dict[str, Any]]:
    """The parameter fields of one method: ``name``, ``kind``, ``help``, ``choices`` and
    ``value`` (the default, as text for a text field)."""
    return [{"name": p["name"], "kind": p["kind"], "help": p.get("help", ""),
             "choices": list(p.get("choices", ())), "value": str(p["default"])}
            for p in row.get("parameters", [])]


def rig_options(method: str, fields: list[Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The session ``rig_options`` of a method with the page's parameter values.

    Parameters
    ----------
    method
        Registry name.
    fields
        :func:`param_fields` entries with the values the user typed (text).

    Returns
    -------
    dict
        ``{}`` for today's rig (``workbench``, the default), else ``{"method": method,
        **parameters}`` with every parameter parsed (defaults filled in).

    Raises
    ------
    WorkbenchError
        Unknown method, a method that failed to load, or a bad parameter value (named).
    """
    from workbench.methods import DEFAULT_METHOD, load_method, resolve_params

    m = load_method(method)
    given = {f["name"]: f["value"] for f in (fields or []) if str(f.get("value", "")).strip()}
    values = resolve_params(m, given)
    if method == DEFAULT_METHOD and not values:
        return {}
    return {"method": method, **values}


def use_rig_options(ws, options: Mapping[str, Any]) -> bool:
    """Rig the workspace's primary model with ``options``; whether anything changed.

    The model (with its edits) gets a fresh session carrying the options and no rig, as
    after a model switch: the caller builds the rig (:meth:`Workspace.rig_job`) and redraws.
    Choosing the options in use does nothing, unless their rig failed (then it is retried).
    """
    if dict(options) == dict(ws.session.rig_options) and ws.rig_error is None:
        return False
    ws.session = ws.session.replace(rig_options=dict(options))
    ws.load_model(ws.model_spec)  # keeps the session's rig options (a fresh rig)
    return True


def describe_choice(options: Mapping[str, Any]) -> str:
    """One line naming the rig options in use (``workbench`` for today's rig)."""
    from workbench.methods import DEFAULT_METHOD

    method = options.get("method", DEFAULT_METHOD)
    params = ", ".join(f"{k}={v}" for k, v in options.items() if k != "method")
    return f"{method} ({params})" if params else str(method)
