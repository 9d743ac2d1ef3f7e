"""Registries declared through package entry points: what is there, and loading one entry.

The workbench's plugins (group ``facewb.plugins``) and deformation methods (group
``facewb.methods``) are both found this way, built-in or third-party alike: listing reads the
installed distributions' metadata and imports nothing; loading imports one entry, makes an
instance if it names a class, and turns any failure into the registry's own error naming the
entry, so one broken package never takes the others down.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import metadata
from typing import Any

from workbench.errors import WorkbenchError

__all__ = ["Entry", "declared", "load_entry"]


@dataclass(frozen=True)
class Entry:
    """A declared entry: its name, ``module:attr`` target and the distribution providing it."""

    name: str
    target: str
    distribution: str | None


def _entry_points(group: str) -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def declared(group: str) -> dict[str, Entry]:
    """The entries of an entry-point ``group`` by name (sorted), without importing any."""
    found: dict[str, Entry] = {}
    for ep in _entry_points(group).values():
        dist = getattr(ep, "dist", None)
        found[ep.name] = Entry(ep.name, ep.value, dist.name if dist is not None else None)
    return dict(sorted(found.items()))


def load_entry(
    group: str,
    name: str,
    *,
    kind: str,
    error: type[WorkbenchError],
    contract: type,
    required: tuple[str, ...],
    cache: dict[str, Any],
    noun: str | None = None,
) -> Any:
    """Import the entry ``name`` of ``group`` and return its instance (cached in ``cache``).

    Parameters
    ----------
    group
        The entry-point group.
    name
        The entry's name.
    kind
        What an entry is called in messages ("plugin", "method").
    error
        The registry's error class, raised for an unknown name (the known ones listed), an
        import that raised (its error quoted) or an object lacking the ``required``
        attributes of ``contract`` (a runtime-checkable Protocol).
    contract, required
        The protocol the instance must satisfy, and its attributes (named when missing).
    cache
        Instances loaded so far, by name.
    noun
        What the unknown-name message calls an entry (default ``kind``).
    """
    if name in cache:
        return cache[name]
    eps = _entry_points(group)
    if name not in eps:
        known = ", ".join(sorted(eps)) or "none installed"
        raise error(f"no {noun or kind} named {name!r} ({kind}s: {known})")
    ep = eps[name]
    try:
        obj = ep.load()
        instance = obj() if isinstance(obj, type) else obj
    except Exception as exc:  # a broken entry must not take the workbench down
        raise error(
            f"{kind} {name!r} ({ep.value}) failed to load: {type(exc).__name__}: {exc}"
        ) from exc
    if not isinstance(instance, contract):
        missing = [a for a in required if not hasattr(instance, a)]
        raise error(f"{kind} {name!r} ({ep.value}) does not satisfy the {kind} contract "
                    f"(missing: {', '.join(missing)})")
    cache[name] = instance
    return instance
