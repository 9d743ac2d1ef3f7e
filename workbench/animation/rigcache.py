"""The rig cache: built skin and tongue operators kept on disk, keyed by what determines them.

Reopening a model (the web workbench, each ``pose``/``animate``/``show`` call, each unit of
a sweep) would otherwise rebuild its rig. An entry is one uncompressed ``.npz`` file named
after its key, a BLAKE2b digest of

- the model's content: every part's name, role, vertices and faces, every feature point's
  id, part, vertex, position and flags (not its name or provenance: renaming or moving
  a file finds the same entry);
- what the kinematics gives the rig: the feature-point order, which points move, the
  FAPU values and the tongue axis;
- the build options (depth and margin in model units, cage margin, border, metric);
- the rig code itself: the source of the modules that compute the operators, so that
  a change to the method (or to one of its constants) never meets an old entry.

What is derived from a built rig once and costs a solve (the lid and brow weight
corrections, :mod:`workbench.animation.lids`, :mod:`workbench.animation.brows`) is kept
beside its entry, ``rig-KEY-NAME-DIGEST.npz``, the digest taken of the weights too
(:func:`derived`).

Entries are written atomically (:mod:`workbench.atomic`); an entry that cannot be read, or
whose arrays do not fit its key and the model, is rebuilt and replaced, never trusted.

Where: ``$FACEWB_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/facewb/rigs`` or
``~/.cache/facewb/rigs``. ``FACEWB_CACHE=off`` (or ``0``, ``no``, ``false``) disables it.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import weakref
import zipfile
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from workbench.atomic import atomic_path
from workbench.model import FaceModel

__all__ = ["FORMAT", "cache_dir", "derived", "enabled", "load", "rig_key", "store"]

#: Version of the entry layout (bump when the arrays stored change).
FORMAT = 1
#: Modules whose source determines the operators (hashed into every key).
CODE_MODULES = (
    "workbench.animation.rig",
    "workbench.animation.influence",
    "workbench.geometry.sibson",
    "workbench.geometry._sibson_kernel",
    "workbench.geometry.cage",
    "workbench.geometry.regions",
    "workbench.animation.lids",
    "workbench.animation.brows",
)

_CODE_DIGEST: bytes | None = None


def enabled() -> bool:
    """Whether rigs are cached (``FACEWB_CACHE`` is not ``off``/``0``/``no``/``false``)."""
    return os.environ.get("FACEWB_CACHE", "on").strip().lower() not in ("off", "0", "no", "false")


def cache_dir() -> Path:
    """The folder of the rig cache (see the module docstring)."""
    if os.environ.get("FACEWB_CACHE_DIR"):
        return Path(os.environ["FACEWB_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "facewb" / "rigs"


def _code_digest() -> bytes:
    global _CODE_DIGEST
    if _CODE_DIGEST is None:
        import importlib

        h = hashlib.blake2b(digest_size=16)
        for name in CODE_MODULES:
            h.update(Path(importlib.import_module(name).__file__).read_bytes())
        _CODE_DIGEST = h.digest()
    return _CODE_DIGEST


def _update(h, *items) -> None:
    for x in items:
        if isinstance(x, np.ndarray):
            a = np.ascontiguousarray(x)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(repr(x).encode())
        h.update(b"\0")


def rig_key(model: FaceModel, kin, moves: np.ndarray, **options) -> str:
    """The cache key of a rig build.

    Parameters
    ----------
    model
        The face.
    kin
        Its :class:`~workbench.animation.motion.Kinematics`.
    moves
        (K,) bool: the feature points a FAP moves.
    **options
        The build options (plain numbers and strings).

    Returns
    -------
    str
        32 hex digits.
    """
    h = hashlib.blake2b(digest_size=16)
    _update(h, FORMAT, _code_digest())
    for part in model.parts.values():
        _update(h, part.name, part.role, np.asarray(part.vertices, np.float64),
                np.asarray(part.faces, np.int64))
    for fp in model.feature_points.values():
        pos = None if fp.position is None else np.asarray(fp.position, np.float64)
        _update(h, fp.id, fp.part, fp.vertex, pos, tuple(fp.flags))
    fapu = {n: getattr(kin.fapu, n) for n in ("ES0", "IRISD0", "ENS0", "MNS0", "MW0")}
    axis = None if kin.tongue_axis is None else np.asarray(kin.tongue_axis, np.float64)
    _update(h, tuple(kin.fp_ids), np.asarray(moves, bool), fapu, axis,
            sorted(options.items()))
    return h.hexdigest()


def _path(key: str) -> Path:
    return cache_dir() / f"rig-{key}.npz"


def load(key: str, shape: tuple[int, int]):
    """The cached :class:`~workbench.animation.rig.Operators` of ``key``, or ``None``.

    ``shape`` is the skin operator's (n_skin, K). ``None`` also when the cache is
    disabled or the entry is unreadable or does not fit (it is then removed, and the
    caller rebuilds it).
    """
    from workbench.animation.rig import Operators

    if not enabled():
        return None
    path = _path(key)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            if int(z["format"]) != FORMAT or str(z["key"]) != key:
                raise ValueError("another key or format")
            W = sp.csr_matrix((z["W_data"], z["W_indices"], z["W_indptr"]),
                              shape=tuple(int(v) for v in z["W_shape"]))
            W.check_format(full_check=True)
            if W.shape != tuple(shape):
                raise ValueError("another shape")
            tongue = None
            if "T_name" in z:
                T = sp.csr_matrix((z["T_data"], z["T_indices"], z["T_indptr"]),
                                  shape=tuple(int(v) for v in z["T_shape"]))
                T.check_format(full_check=True)
                tongue = (str(z["T_name"]), T)
            ids = [str(v) for v in z["extent_ids"]]
            ext = np.asarray(z["extents"], np.float64).reshape(len(ids), 2)
            sites = np.asarray(z["sites"], np.float64)
            if sites.ndim != 2 or sites.shape[1] != 3 or not np.isfinite(W.data).all():
                raise ValueError("malformed arrays")
            return Operators(W=W, tongue=tongue, sites=sites,
                             extents={k: (float(a), float(b)) for k, (a, b) in zip(
                                 ids, ext, strict=True)},
                             row_error=float(z["row_error"]),
                             notes=tuple(str(v) for v in z["notes"]))
    except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile):
        with contextlib.suppress(OSError):
            path.unlink()
        return None


def store(key: str, ops) -> None:
    """Write ``ops`` (:class:`~workbench.animation.rig.Operators`) as the entry of ``key``,
    atomically; a cache that cannot be written is skipped silently (it only saves time)."""
    if not enabled():
        return
    W = sp.csr_matrix(ops.W)
    ids = sorted(ops.extents)
    arrays = {
        "format": np.array(FORMAT), "key": np.array(key),
        "W_data": W.data, "W_indices": W.indices, "W_indptr": W.indptr,
        "W_shape": np.array(W.shape), "sites": ops.sites,
        "extent_ids": np.array(ids, dtype=str),
        "extents": np.array([ops.extents[k] for k in ids], np.float64).reshape(-1, 2),
        "row_error": np.array(ops.row_error), "notes": np.array(ops.notes, dtype=str),
    }
    if ops.tongue is not None:
        T = sp.csr_matrix(ops.tongue[1])
        arrays |= {"T_name": np.array(ops.tongue[0]), "T_data": T.data,
                   "T_indices": T.indices, "T_indptr": T.indptr, "T_shape": np.array(T.shape)}
    with contextlib.suppress(Exception):
        with atomic_path(_path(key), suffix=".npz") as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)


#: What :func:`derived` computed, per name, while its rig lives.
_MEMORY: dict[str, weakref.WeakKeyDictionary] = {}


def derived(rig, name: str, compute):
    """``compute(rig)``'s weight corrections, computed once per rig and kept on disk
    beside the rig's entry.

    Parameters
    ----------
    rig
        A :class:`~workbench.animation.rig.Rig` (its ``cache_key`` names the entry;
        ``None`` computes without the cache).
    name
        What is derived (``"lids"``, ``"brows"``): part of the file name.
    compute
        ``rig -> tuple of LidCorrection`` (:class:`workbench.animation.lids.LidCorrection`).

    Returns
    -------
    tuple of LidCorrection
        As ``compute`` gives them; a damaged or mismatched file is recomputed and replaced.
    """
    memory = _MEMORY.setdefault(name, weakref.WeakKeyDictionary())
    hit = memory.get(rig)
    if hit is None:
        hit = memory[rig] = _derived_on_disk(rig, name, compute)
    return hit


def _derived_on_disk(rig, name: str, compute):
    base = getattr(rig, "cache_key", None)
    if base is None or not enabled():
        return compute(rig)
    # the weights themselves are in the key: a deformation method's rig keeps its base
    # rig's cache_key (dataclasses.replace) with other weights
    W = sp.csr_matrix(rig.W)
    h = hashlib.blake2b(digest_size=16)
    _update(h, base, name, W.data, W.indices, W.indptr, W.shape)
    key = h.hexdigest()
    path = cache_dir() / f"rig-{base}-{name}-{key}.npz"
    if path.is_file():
        try:
            return _read_corrections(path, key, rig.W.shape)
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile):
            with contextlib.suppress(OSError):
                path.unlink()
    result = compute(rig)
    arrays = {"format": np.array(FORMAT), "key": np.array(key), "n": np.array(len(result))}
    for i, c in enumerate(result):
        arrays |= {f"{i}_point": np.array(c.point), f"{i}_column": np.array(c.column),
                   f"{i}_vertices": np.asarray(c.vertices, np.int64),
                   f"{i}_delta": np.asarray(c.delta, np.float64),
                   f"{i}_unmet": np.array(c.unmet)}
        if c.direction is not None:
            arrays[f"{i}_direction"] = np.asarray(c.direction, np.float64)
    with contextlib.suppress(Exception):
        with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as f:
            np.savez(f, **arrays)
    return result


def _read_corrections(path: Path, key: str, shape: tuple[int, int]):
    from workbench.animation.lids import LidCorrection

    out = []
    with np.load(path, allow_pickle=False) as z:
        if int(z["format"]) != FORMAT or str(z["key"]) != key:
            raise ValueError("another key or format")
        for i in range(int(z["n"])):
            vertices = np.asarray(z[f"{i}_vertices"], np.int64)
            delta = np.asarray(z[f"{i}_delta"], np.float64)
            column = int(z[f"{i}_column"])
            if (vertices.shape != delta.shape or vertices.ndim != 1 or not 0 <= column < shape[1]
                    or (len(vertices) and not 0 <= vertices.min() <= vertices.max() < shape[0])
                    or not np.isfinite(delta).all()):
                raise ValueError("malformed arrays")
            direction = (np.asarray(z[f"{i}_direction"], np.float64)
                         if f"{i}_direction" in z else None)
            out.append(LidCorrection(str(z[f"{i}_point"]), column, vertices, delta,
                                     int(z[f"{i}_unmet"]), direction=direction))
    return tuple(out)
