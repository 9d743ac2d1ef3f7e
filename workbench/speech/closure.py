"""Closed lips on a given face: the lip FAP values that make the inner lips meet.

Bilabials (/p b m/) must close the lips whatever the face. A FAP library shape cannot
promise that: how far the lips must travel depends on the face's own neutral mouth (lips
apart, or the upper lip ahead of the lower one). The values are therefore solved from the
model's feature points: for each upper/lower pair of inner-lip points (2.2/2.3 in the
middle, 2.7/2.9 and 2.6/2.8 between middle and corners) the vertical FAPs (4/5, 9/11, 8/10)
close the vertical gap, each lip travelling half of it; in the middle the protrusion FAPs
(17 on 2.2, 16 on 2.3) close the depth gap the same way. The outer lip FAPs (51, 52, 55-58)
take the inner values so that the lips keep their thickness. FAP directions and units come
from the standard's tables (:mod:`workbench.mpeg4`).
"""

from __future__ import annotations

import numpy as np

from workbench import mpeg4
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.model import FaceModel

#: (upper inner-lip FAP, lower inner-lip FAP) pairs that open and close the lips vertically.
VERTICAL_PAIRS = ((4, 5), (8, 10), (9, 11))
#: (upper, lower) protrusion FAPs of the middle of the lips.
DEPTH_PAIR = (17, 16)
#: Outer-contour FAP of an inner-lip FAP (same point of the contour, same FAPU and sense).
OUTER = {n: n + 47 for n in range(4, 14)}


def _solve(model: FaceModel, fapu: mpeg4.Fapu, upper: int, lower: int, axis: int,
           sign: float) -> float | None:
    """The value v with FAP ``upper`` = v and FAP ``lower`` = ``sign`` * v that closes the gap
    between their feature points along ``axis`` (1 = y, 2 = z).

    Returns ``None`` when the model lacks one of the points or the FAPU.
    """
    fu, fl = mpeg4.fap(upper), mpeg4.fap(lower)
    try:
        pu, pl = model.position(fu.fp), model.position(fl.fp)
        uu, ul = mpeg4.fap_unit_size(fu, fapu), mpeg4.fap_unit_size(fl, fapu)
    except (FeaturePointError, WorkbenchError):
        return None
    gap = float(pu[axis] - pl[axis])
    # the upper point moves by v*uu*du, the lower by sign*v*ul*dl along the axis
    rate = uu * fu.translation[axis] - sign * ul * fl.translation[axis]
    return None if rate == 0 else -gap / rate


def closed_lips(model: FaceModel) -> tuple[np.ndarray, np.ndarray]:
    """The lip FAP values that bring the inner lips of ``model`` together.

    Parameters
    ----------
    model
        The neutral face.

    Returns
    -------
    values, mask
        (69,) FAP values in FAPU (index = FAP number) and the (69,) bool mask of the FAPs
        they set. Pairs whose feature points the model lacks are left out (an empty mask
        when it has no lips at all).
    """
    fapu = model.fapu()
    values = np.zeros(69)
    mask = np.zeros(69, dtype=bool)
    for upper, lower in VERTICAL_PAIRS:
        v = _solve(model, fapu, upper, lower, axis=1, sign=1.0)
        if v is None:
            continue
        # both FAPs of a vertical pair move their lip towards the other for positive values
        for n in (upper, lower, OUTER[upper], OUTER[lower]):
            values[n], mask[n] = v, True
    upper, lower = DEPTH_PAIR
    w = _solve(model, fapu, upper, lower, axis=2, sign=-1.0)
    if w is not None:
        values[upper], values[lower] = w, -w
        mask[upper] = mask[lower] = True
    return values, mask
