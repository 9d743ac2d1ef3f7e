"""MPEG-4 facial animation workbench.

The most used entry points are importable from the top level; they are
loaded on first use so that ``import workbench`` stays cheap::

    >>> import workbench
    >>> model = workbench.load_model("song.WRL")          # doctest: +SKIP
    >>> W = workbench.sibson_coordinates(sites, queries)  # doctest: +SKIP
"""

from __future__ import annotations

import copyreg
import importlib
import types

__version__ = "0.1.0"


def _read_only(mapping: dict) -> types.MappingProxyType:
    return types.MappingProxyType(mapping)


# Models, rigs and FAPU tables are frozen behind read-only mappings, which pickle does not
# know; taught here (the package root runs first), so that they can be handed to worker
# processes (animation frames rendered on a second core, sweeps) as they are.
copyreg.pickle(types.MappingProxyType, lambda m: (_read_only, (dict(m),)))

_EXPORTS = {
    "FaceModel": "workbench.model",
    "Part": "workbench.model",
    "FeaturePoint": "workbench.model",
    "WorkbenchError": "workbench.errors",
    "ParseError": "workbench.errors",
    "load_model": "workbench.io",
    "save_model": "workbench.io",
    "resolve_model": "workbench.datasets",
    "list_datasets": "workbench.datasets",
    "sibson_coordinates": "workbench.geometry.sibson",
    "calibrate": "workbench.prepare.calibrate",
    "clean": "workbench.prepare.cleanup",
    "read_fap": "workbench.animation.fapfile",
    "write_fap": "workbench.animation.fapfile",
    "say": "workbench.speech.say",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'workbench' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
