"""Where the feature points that are not on a band go, as skin domain points.

The lips' and eyelids' points are vertices of the bands (:mod:`.openings`);
the others are found here on the skin and become fixed vertices of the
triangulation:

* midline points on the profile (the x = 0 meridian plane through the head
  centre, so their x is exactly the midline's): nose tip 9.3 (most forward),
  9.15 (the corner between the columella and the upper lip), chin boss 2.10 (most forward below the
  lips), 2.1 (lowest), 9.12 / 11.1 / 11.4 / 11.6 at given heights or depths;
* the others at front-view (x, y) or, on the ears and the jaw angles,
  side-view (y, z) targets, with the standard's location constraints built in
  (halfway x, 5.1.y = 8.3.y, 9.13.y = (9.6.y + 9.3.y) / 2, 10.3.y halfway...).
"""

from __future__ import annotations

import numpy as np
from facewb_datasets.facegen.head import (
    HeadShape,
    direction_to_domain,
    solve_on_skin,
    surface_points,
)
from facewb_datasets.facegen.variants import Variant


def _profile_dirs(rho: np.ndarray, back: bool = False) -> np.ndarray:
    s = -1.0 if back else 1.0
    return np.stack([np.zeros_like(rho), np.cos(rho), s * np.sin(rho)], 1)


def _profile_at(shape: HeadShape, axis: int, value: float, lo: float, hi: float,
                back: bool = False) -> np.ndarray:
    """Direction on the midline profile between polar angles lo..hi where P[axis] = value."""
    a, b = float(lo), float(hi)
    fa = surface_points(shape, _profile_dirs(np.array([a]), back))[0, axis] - value
    for _ in range(60):
        m = 0.5 * (a + b)
        fm = surface_points(shape, _profile_dirs(np.array([m]), back))[0, axis] - value
        if np.sign(fm) == np.sign(fa):
            a, fa = m, fm
        else:
            b = m
    return _profile_dirs(np.array([0.5 * (a + b)]), back)[0]


def _subnasale(P: np.ndarray, i_tip: int, i_lip: int) -> int:
    """Index of 9.15 on the profile ``P`` (n, 3) between the nose tip and the upper lip.

    Where the nose meets the upper lip: the profile point between the tip
    ``i_tip`` and the most forward point of the upper lip ``i_lip`` that lies
    farthest behind the straight line joining them (in the y-z plane), i.e.
    the corner between the columella and the lip.
    """
    a, b = P[i_tip, 1:], P[i_lip, 1:]
    u = (b - a) / np.linalg.norm(b - a)
    lo, hi = sorted((i_tip, i_lip))
    Q = P[lo + 1:hi, 1:] - a
    # signed distance from the chord, positive behind it (towards -z)
    behind = Q[:, 0] * u[1] - Q[:, 1] * u[0]
    return int(lo + 1 + np.argmax(behind * np.sign(u[0])))


def ear_point(shape: HeadShape, u: float, v: float) -> tuple[float, float]:
    """(y, z) mm of the point with normalised ear coordinates (u, v) (left ear)."""
    ear = shape.ear
    t = np.radians(ear.tilt)
    uu, vv = u * ear.height / 2, v * ear.width / 2
    # invert ear_frame: u = dy cos t - dz sin t, v = -dz cos t - dy sin t
    dy = uu * np.cos(t) - vv * np.sin(t)
    dz = -uu * np.sin(t) - vv * np.cos(t)
    return ear.centre[1] + dy, ear.centre[2] + dz


def place(variant: Variant, band_points: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Domain points of the skin feature points not on a band.

    Parameters
    ----------
    variant
        The model's parameters.
    band_points
        3-D positions (mm) of the band feature points already placed (lips,
        eyelids), which some constraints refer to.

    Returns
    -------
    id -> (2,) domain point.
    """
    shape, lm, m = variant.shape, variant.landmarks, variant.mouth
    eye = shape.eye
    y_eye = eye.centre[1]
    out: dict[str, np.ndarray] = {}
    pos: dict[str, np.ndarray] = dict(band_points)

    def put(fid: str, d_or_w: np.ndarray, is_dir: bool) -> None:
        w = direction_to_domain(d_or_w[None, :])[0] if is_dir else d_or_w
        out[fid] = w
        from facewb_datasets.facegen.head import skin_points

        pos[fid] = skin_points(shape, w[None, :])[0]

    # -- the profile ----------------------------------------------------------
    rho = np.radians(np.linspace(20, 170, 6001))
    P = surface_points(shape, _profile_dirs(rho))
    y_top_lip = m.y_lip + m.upper
    nose = (P[:, 1] > m.y_lip) & (P[:, 1] < y_eye)
    i_tip = np.flatnonzero(nose)[np.argmax(P[nose, 2])]
    put("9.3", _profile_dirs(rho[i_tip:i_tip + 1])[0], True)
    lip = (P[:, 1] > m.y_lip) & (P[:, 1] < y_top_lip + 3.0)
    i_ls = np.flatnonzero(lip)[np.argmax(P[lip, 2])]
    i_sn = _subnasale(P, i_tip, i_ls)
    put("9.15", _profile_dirs(rho[i_sn:i_sn + 1])[0], True)
    chin = (P[:, 1] < m.y_lip - m.lower - 5) & (P[:, 1] > m.y_lip - 70) & (P[:, 2] > 40)
    i_boss = np.flatnonzero(chin)[np.argmax(P[chin, 2])]
    put("2.10", _profile_dirs(rho[i_boss:i_boss + 1])[0], True)
    low = (rho > rho[i_boss]) & (P[:, 2] > P[i_boss, 2] - 25)
    i_low = np.flatnonzero(low)[np.argmin(P[low, 1])]
    put("2.1", _profile_dirs(rho[i_low:i_low + 1])[0], True)
    put("11.1", _profile_at(shape, 1, lm.hairline_y, np.radians(5), rho[i_tip]), True)

    # -- front view, in two batches (the second depends on the first) --------
    def front(items: list[tuple[str, float, float, float]]) -> None:
        xy = np.array([[x, y] for _, x, y, _ in items])
        guess = np.array([[x, y, z] for _, x, y, z in items])
        W = solve_on_skin(shape, xy, guess, iterations=60)
        for (fid, *_), w in zip(items, W, strict=True):
            put(fid, w, False)

    (x1, y1), (_, y3), (x5, y5) = lm.brow
    first = [("9.7", *lm.nose_bone_top, 95.0),
             ("9.6", -lm.nose_bone_top[0], lm.nose_bone_top[1], 95.0),
             ("9.1", *lm.nostril, 100.0), ("9.2", -lm.nostril[0], lm.nostril[1], 100.0),
             ("9.5", *lm.nose_bottom, 100.0), ("9.4", -lm.nose_bottom[0], lm.nose_bottom[1], 100.0),
             ("5.1", lm.cheek_x, pos["8.3"][1], 90.0), ("5.2", -lm.cheek_x, pos["8.4"][1], 90.0),
             ("2.11", 0.5 * (pos["8.7"][0] + pos["8.3"][0]), lm.chin_corner_y, 95.0),
             ("2.12", 0.5 * (pos["8.8"][0] + pos["8.4"][0]), lm.chin_corner_y, 95.0),
             ("11.3", lm.hairline_end[0], lm.hairline_end[1], 80.0),
             ("11.2", -lm.hairline_end[0], lm.hairline_end[1], 80.0)]
    for sx, (i1, i3, i5) in ((1, ("4.1", "4.3", "4.5")), (-1, ("4.2", "4.4", "4.6"))):
        first += [(i1, sx * x1, y1, 95.0), (i5, sx * x5, y5, 90.0),
                  (i3, sx * 0.5 * (x1 + x5), y3, 95.0)]
    front(first)
    y912 = 0.5 * (pos["9.6"][1] + pos["9.3"][1])
    put("9.12", _profile_at(shape, 1, y912, np.radians(5), rho[i_tip]), True)
    y53 = pos["9.15"][1] + 0.6 * (pos["9.12"][1] - pos["9.15"][1])
    front([("9.13", lm.nose_bone_low_x, y912, 105.0), ("9.14", -lm.nose_bone_low_x, y912, 105.0),
           ("5.3", lm.cheekbone[0], y53, 85.0), ("5.4", -lm.cheekbone[0], y53, 85.0)])

    # -- side view: jaw angles, ears --------------------------------------------
    jx, jy, jz = lm.jaw_angle
    ex = shape.ear.centre[0] + 8
    y1_, z1_ = ear_point(shape, 0.9, 0.2)
    y5_, z5_ = ear_point(shape, -0.92, -0.1)
    y3_ = 0.5 * (y1_ + y5_)
    u3 = (y3_ - shape.ear.centre[1]) / (shape.ear.height / 2)
    _, z3_ = ear_point(shape, u3, 0.86)
    y7_, z7_ = ear_point(shape, -0.62, -0.72)
    y9_, z9_ = ear_point(shape, 0.62, -0.78)
    items = [("2.13", jx, jy, jz), ("2.14", -jx, jy, jz)]
    for sx, ids in ((1, ("10.1", "10.3", "10.5", "10.7", "10.9")),
                    (-1, ("10.2", "10.4", "10.6", "10.8", "10.10"))):
        for fid, (yy, zz) in zip(ids, ((y1_, z1_), (y3_, z3_), (y5_, z5_), (y7_, z7_),
                                       (y9_, z9_)), strict=True):
            items.append((fid, sx * ex, yy, zz))
    W = solve_on_skin(shape, np.array([[y, z] for _, _, y, z in items]),
                      np.array([[x, y, z] for _, x, y, z in items]), axes=(1, 2), iterations=60)
    for (fid, *_), w in zip(items, W, strict=True):
        put(fid, w, False)
    # top of the skull between the ears' top and back in z (11.4's constraint)
    z114 = 0.5 * (pos["10.2"][2] + pos["10.4"][2])
    put("11.4", _profile_at(shape, 2, z114, np.radians(-60), np.radians(60)), True)
    # back of the skull at the pupils' height
    put("11.6", _profile_at(shape, 1, y_eye, np.radians(20), np.radians(150), back=True), True)
    return out
