"""What a coded stream costs and how far its decoded values are from the input.

Errors are compared after the hold rule (what a player shows), over the FAPs the input
sets in some frame, in FAPU (AU = 1e-5 rad for the rotation FAPs, the FAPU of an angle).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import FapSequence, hold_values
from workbench.coding import tables
from workbench.coding.decode import Decoded, decode
from workbench.coding.encode import Encoded
from workbench.io.text import read_bytes

#: The lip FAPs of the reference's "lip error": inner lip, jaw and chin 3-18, outer lip 51-60.
LIP_FAPS = tuple(range(3, 19)) + tuple(range(51, 61))


def error_matrix(seq: FapSequence, dec: Decoded) -> tuple[np.ndarray, np.ndarray]:
    """|decoded - input| after the hold rule, (frames, 69) FAPU, and the (69,) bool mask of
    FAPs the input sets in some frame (low-level only)."""
    want = hold_values(seq.frames)
    got = hold_values(dec.frames)
    used = np.zeros(69, dtype=bool)
    for f in seq.frames:
        used |= f.mask
    used[:3] = False
    return np.abs(got - want), used


def _stats(err: np.ndarray, cols: np.ndarray) -> dict[str, float | None]:
    if not cols.any() or not len(err):
        return {"max": None, "rms": None}
    e = err[:, cols]
    return {"max": float(e.max()), "rms": float(np.sqrt(np.mean(e**2)))}


def coding_report(seq: FapSequence, enc: Encoded, dec: Decoded | None = None) -> dict[str, Any]:
    """The figures ``facewb encode`` prints.

    Returns
    -------
    dict
        ``kbit_s`` (at the stream's fps), ``bits_per_frame`` (mean), ``n_frames``, ``fps``,
        ``bytes``, ``intra_frames``, ``max_error_fapu`` / ``rms_error_fapu`` (all FAPs the
        input sets), ``lip_max_error_fapu`` / ``lip_rms_error_fapu`` (:data:`LIP_FAPS`),
        ``groups`` (``{group number: {"name", "faps", "max_error_fapu", "rms_error_fapu"}}``
        for the groups the input uses) and ``frame_bits`` (bits of each frame).
    """
    dec = decode(enc.data) if dec is None else dec
    err, used = error_matrix(seq, dec)
    lip = np.zeros(69, dtype=bool)
    lip[list(LIP_FAPS)] = True
    overall = _stats(err, used)
    lips = _stats(err, used & lip)
    groups = {}
    for g, members in enumerate(tables.groups()):
        cols = np.zeros(69, dtype=bool)
        cols[list(members)] = True
        cols &= used
        if cols.any():
            s = _stats(err, cols)
            groups[str(g + 1)] = {"name": mpeg4.fap_group(g + 1).name,
                                  "faps": [int(k) for k in np.flatnonzero(cols)],
                                  "max_error_fapu": s["max"], "rms_error_fapu": s["rms"]}
    n = enc.n_frames
    return {
        "kbit_s": enc.kbit_s,
        "bits_per_frame": float(enc.frame_bits.mean()) if n else 0.0,
        "n_frames": n,
        "fps": enc.fps,
        "bytes": len(enc.data),
        "intra_frames": int(enc.intra.sum()),
        "max_error_fapu": overall["max"],
        "rms_error_fapu": overall["rms"],
        "lip_max_error_fapu": lips["max"],
        "lip_rms_error_fapu": lips["rms"],
        "groups": groups,
        "frame_bits": [int(b) for b in enc.frame_bits],
    }


def fba_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summarise a ``.fba`` stream with the keys of :func:`workbench.animation.fapfile.fap_info`
    (``version`` is ``"fba"``, ``warnings`` lists what ``resync`` skipped) plus ``bytes``,
    ``kbit_s``, ``intra_frames`` and ``losses``."""
    data = read_bytes(Path(path))
    d = decode(data, resync=True, file=str(path))
    masked = [int(k) for k in np.flatnonzero(d.mask.any(axis=0))] if len(d) else []
    ranges = {}
    for k in masked:
        if k >= 3:
            v = d.values[d.mask[:, k], k]
            ranges[k] = [float(v.min()), float(v.max())]
    n = len(d)
    return {
        "path": str(path),
        "version": "fba",
        "name": d.name,
        "fps": d.fps,
        "n_frames": n,
        "header_n_frames": None,
        "first_frame": int(d.numbers[0]) if n else None,
        "last_frame": int(d.numbers[-1]) if n else None,
        "duration_s": (n / d.fps) if d.fps and n else None,
        "masked": masked,
        "ranges": ranges,
        "viseme_frames": int(d.mask[:, 1].sum()) if n else 0,
        "expression_frames": int(d.mask[:, 2].sum()) if n else 0,
        "warnings": [loss.reason for loss in d.losses],
        "bytes": len(data),
        "kbit_s": (8 * len(data) * d.fps / n / 1e3) if d.fps and n else None,
        "intra_frames": int(d.intra.sum()),
        "losses": [loss.as_dict() for loss in d.losses],
    }
