"""The skin's openings: mouth and eyes as structured bands of rings, and the neck cut.

Each opening is surrounded by a *band*: nested closed rings of vertices, the
innermost being the opening's boundary loop (the inner lip contour, the lid
margin), stitched ring to ring into triangles. The band's outermost ring is
the edge the rest of the skin is triangulated against (:mod:`.triangulate`).

Mouth
    Rings are nested half-ellipses around the lip line, ``x = A cos nu``,
    ``y = y_lip + B sin nu`` with separate heights above and below, drawn on a
    plane in front of the lips and put on the skin along rays from the head
    centre (the full lips overhang in the front view). Ring 0 has a tiny
    height (``gap``): the upper and lower halves of the inner lip contour are
    separate vertices (they share only the two corners), a fraction of a
    millimetre apart, so the lips touch but are not connected. The halfway
    points (2.6-2.9, 8.5-8.8) are slid along their ring until their x is
    exactly halfway between the middle and the corner.
Eyes
    Ring 0 is the lid margin (an almond tangent to the iris); the lid
    middles are solved onto the front view (:func:`~.head.solve_on_skin`) at
    x exactly halfway between the corners, as the standard wants. The
    other rings are offsets of the margin in the parameter domain, along
    one spoke per margin vertex, at given skin distances
    (:func:`offset_rings`): matched vertex to vertex and nested, so the quads
    between them never fold over.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from facewb_datasets.facegen.head import (
    Blob,
    EyeSpec,
    HeadShape,
    Ridge,
    band_width,
    direction_to_domain,
    domain_to_direction,
    margin_curve,
    radius,
    skin_points,
    solve_on_skin,
)

from workbench.errors import ModelError


@dataclass(frozen=True)
class MouthSpec:
    """The closed neutral mouth, in front-view millimetres.

    Parameters
    ----------
    y_lip
        Height of the lip line (the inner contour; horizontal, at the corners).
    half_width
        x of the inner lip corners 2.4 (and -x of 2.5).
    corner_out
        How far the outer lip corners 8.3/8.4 lie outside the inner ones (mm).
    upper, lower
        Heights of the upper and lower red lip (outer contour above/below the lip
        line at the middle).
    depth
        Forward volume of the upper and lower lip (mm), and of the contact crease (< 0).
    gap
        Distance between the upper and lower inner contour at the middle (mm).
    bow
        Cupid's bow: (x of the peaks 8.10 / -8.9, dip of the middle as a fraction).
    band
        How far the band reaches beyond the red lip: (above, below, sideways) mm.
    """

    y_lip: float
    half_width: float
    corner_out: float = 1.6
    upper: float = 8.0
    lower: float = 9.5
    depth: tuple[float, float, float] = (4.5, 5.5, -2.2)
    gap: float = 0.3
    bow: tuple[float, float] = (6.0, 0.12)
    band: tuple[float, float, float] = (6.0, 8.0, 9.0)


def lip_bumps(m: MouthSpec, z: float) -> tuple[Blob | Ridge, ...]:
    """Radial features giving the lips their volume, for a face whose front is near ``z``."""
    up, lo, crease = m.depth
    a = m.half_width
    return (
        # red upper lip: a ridge from the middle towards each corner, thinning out
        Ridge((0, m.y_lip + 0.5 * m.upper, z), (a * 0.85, m.y_lip + 0.2 * m.upper, z),
              (a * 0.25, m.upper * 0.36, 30), up, up * 0.25, mirror=True),
        Ridge((0, m.y_lip - 0.45 * m.lower, z), (a * 0.8, m.y_lip - 0.2 * m.lower, z),
              (a * 0.28, m.lower * 0.38, 30), lo, lo * 0.2, mirror=True),
        # where the lips press together
        Ridge((0, m.y_lip, z), (a + m.corner_out, m.y_lip, z), (a * 0.3, 1.1, 30),
              crease, crease * 0.6, mirror=True),
        # the corners sink in a little
        Blob((a + m.corner_out, m.y_lip, z), (3.0, 3.0, 30), -1.2, mirror=True),
    )


@dataclass
class Band:
    """Rings of vertices around an opening, in domain coordinates, and their triangles.

    Attributes
    ----------
    w
        (n, 2) domain points of the band's vertices.
    rings
        Vertex indices of each ring, innermost (the opening's boundary loop) first;
        each ring is a closed loop in order of ``params``.
    params
        Per vertex, its angle parameter on its ring (radians in [0, 2 pi)).
    faces
        (m, 3) triangles over the band's vertices (orientation not yet fixed).
    labels
        Feature-point id -> vertex index in the band.
    side
        Per vertex: +1 upper lip / upper lid, -1 lower, 0 corners and outer rings.
    """

    w: np.ndarray
    rings: list[np.ndarray]
    params: np.ndarray
    faces: np.ndarray
    labels: dict[str, int]
    side: np.ndarray


def stitch(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Triangles joining two closed rings whose vertices carry increasing angles.

    Parameters
    ----------
    pa, pb
        Angles (radians, increasing, in [0, 2 pi)) of the inner and the outer
        ring's vertices. Vertex ``i`` of the inner ring is index ``i``, vertex
        ``j`` of the outer ring is ``len(pa) + j``.

    Returns
    -------
    (len(pa) + len(pb), 3) triangles, each with one edge on one ring: the
    usual "zipper" that advances on the ring whose next vertex comes first.
    """
    na, nb = len(pa), len(pb)
    tris = []
    i = j = 0
    while i < na or j < nb:
        ai, aj = (i + 1) % na, (j + 1) % nb
        # angle of the next vertex, unwrapped past the end of the loop
        next_a = pa[ai] + (2 * np.pi if i + 1 >= na else 0.0)
        next_b = pb[aj] + (2 * np.pi if j + 1 >= nb else 0.0)
        if j >= nb or (i < na and next_a <= next_b):
            tris.append((i % na, ai, na + j % nb))
            i += 1
        else:
            tris.append((i % na, na + aj, na + j % nb))
            j += 1
    return np.array(tris, dtype=np.int64)


def _signed_area(W: np.ndarray, T: np.ndarray) -> np.ndarray:
    a, b, c = W[T[:, 0]], W[T[:, 1]], W[T[:, 2]]
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _quads(W: np.ndarray, n: int) -> np.ndarray:
    """Triangles of the quads between two rings of ``n`` matched vertices (0..n-1 inner,
    n..2n-1 outer), each quad split along the diagonal that keeps both halves the
    same way round as the band (so no triangle folds over in the domain)."""
    out = []
    ref = None
    for i in range(n):
        a0, a1, b0, b1 = i, (i + 1) % n, n + i, n + (i + 1) % n
        one = np.array([[a0, a1, b0], [a1, b1, b0]])
        two = np.array([[a0, a1, b1], [a0, b1, b0]])
        s1, s2 = _signed_area(W, one), _signed_area(W, two)
        if ref is None:
            ref = np.sign(s1.sum())
        ok1 = (np.sign(s1) == ref).all()
        ok2 = (np.sign(s2) == ref).all()
        if not (ok1 or ok2):
            raise ModelError(f"facegen: band rings cross between vertices {i} and {(i + 1) % n}"
                             " (a triangle would fold over)")
        # prefer the split with the better smallest triangle
        use_two = ok2 and (not ok1 or np.abs(s2).min() > np.abs(s1).min())
        out.extend((two if use_two else one).tolist())
    return np.array(out, dtype=np.int64)


def _assemble(w_rings, p_rings, side_rings, labels_rings) -> Band:
    w, params, side, rings, faces, labels = [], [], [], [], [], {}
    start = 0
    for k, (wk, pk, sk, lk) in enumerate(zip(w_rings, p_rings, side_rings, labels_rings,
                                            strict=True)):
        idx = np.arange(start, start + len(wk))
        rings.append(idx)
        w.append(wk)
        params.append(pk)
        side.append(sk)
        for fid, i in lk.items():
            labels[fid] = int(idx[i])
        if k:
            prev = rings[k - 1]
            local = np.concatenate([prev, idx])
            if len(prev) == len(idx) and np.allclose(p_rings[k - 1], pk):
                t = _quads(np.concatenate([w_rings[k - 1], wk]), len(idx))
            else:
                t = stitch(p_rings[k - 1], pk)
            faces.append(local[t])
        start += len(wk)
    return Band(np.concatenate(w), rings, np.concatenate(params), np.concatenate(faces),
                labels, np.concatenate(side))


# -- mouth ----------------------------------------------------------------------


def mouth_params(m: MouthSpec, per_lip: int) -> tuple[np.ndarray, dict[str, float]]:
    """Ring angles nu for the mouth band and the angles of its feature points.

    About ``per_lip`` vertices per lip, spread evenly in x, plus the angles the
    feature points need (corners, middles, halfway points, Cupid's bow peaks).
    """
    x = np.cos(np.linspace(0, np.pi, per_lip + 1))
    nu = np.arccos(np.clip(x, -1, 1))
    nu = np.concatenate([nu, 2 * np.pi - nu[1:-1]])
    a_out = m.half_width + m.corner_out
    c_bow = np.arccos(m.bow[0] / a_out)
    need = {"corner_l": 0.0, "half_ul": np.pi / 3, "mid_u": np.pi / 2, "half_ur": 2 * np.pi / 3,
            "corner_r": np.pi, "half_lr": 4 * np.pi / 3, "mid_l": 3 * np.pi / 2,
            "half_ll": 5 * np.pi / 3, "bow_l": c_bow, "bow_r": np.pi - c_bow,
            "bow_l2": 2 * np.pi - c_bow, "bow_r2": np.pi + c_bow}
    step = np.pi / per_lip
    keep = np.ones(len(nu), bool)
    for v in need.values():
        keep &= np.abs(np.angle(np.exp(1j * (nu - v)))) > 0.45 * step
    nu = np.sort(np.concatenate([nu[keep], list(need.values())]))
    return nu, need


def _mouth_ring_xy(m: MouthSpec, nu: np.ndarray, A: float, b_up: float, b_dn: float,
                   bow: float) -> np.ndarray:
    """Front-view (x, y) mm of a mouth ring's points at angles ``nu`` (see :func:`mouth_band`)."""
    c, s = np.cos(nu), np.sin(nu)
    # exactly on the midline at the middles (2.2, 2.3, 8.1, 8.2)
    c = np.where(np.abs(c) < 1e-12, 0.0, c)
    a_out = m.half_width + m.corner_out
    x = A * c
    # Cupid's bow: the border rises to peaks at +-bow_x and dips at the middle
    xb = m.bow[0] / a_out
    shape = 1.0 + bow * (0.10 * np.exp(-0.5 * ((np.abs(c) - xb) / 0.12) ** 2)
                         - m.bow[1] * np.exp(-0.5 * (c / 0.08) ** 2))
    y = np.where(s >= 0, b_up * s * shape, b_dn * s)
    return np.stack([x, m.y_lip + y], 1)


def _ring_domain(shape: HeadShape, m: MouthSpec, nu: np.ndarray, A, bu, bd, bow,
                 z: float) -> np.ndarray:
    """Domain points of mouth-ring points at angles ``nu``: the rays from the head
    centre through the ring drawn on the plane ``z`` (see :func:`_mouth_ring_xy`)."""
    xy = _mouth_ring_xy(m, nu, A, bu, bd, bow)
    c = np.asarray(shape.centre, dtype=np.float64)
    return direction_to_domain(np.column_stack([xy, np.full(len(xy), z)]) - c)


def _angles_at_x(shape: HeadShape, m: MouthSpec, nu0: np.ndarray, A: np.ndarray,
                 bu: np.ndarray, bd: np.ndarray, bow: np.ndarray, z: float,
                 x_target: np.ndarray) -> np.ndarray:
    """Angles near ``nu0`` (within 0.35 rad) where mouth rings reach x = ``x_target`` on the skin.

    All arguments but ``z`` are (n,) arrays, one entry per point (the ring's
    parameters as in :func:`_mouth_ring_xy`); bisection, all points at once.
    """
    def x_at(nu: np.ndarray) -> np.ndarray:
        return skin_points(shape, _ring_domain(shape, m, nu, A, bu, bd, bow, z))[:, 0]

    lo, hi = nu0 - 0.35, nu0 + 0.35
    f_lo = x_at(lo) - x_target
    if (np.sign(f_lo) == np.sign(x_at(hi) - x_target)).any():
        raise ModelError("facegen: a mouth ring does not reach its halfway point's x")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        f = x_at(mid) - x_target
        same = np.sign(f) == np.sign(f_lo)
        lo, f_lo, hi = np.where(same, mid, lo), np.where(same, f, f_lo), np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def mouth_band(shape: HeadShape, m: MouthSpec, per_lip: int, rings: int, z: float) -> Band:
    """The mouth band: ``rings`` + 1 rings from the inner lip contour outwards.

    Ring 0 is the inner lip contour (2.2-2.9 on it), the ring at the red lip's
    outer border carries 8.1-8.10; the last ring reaches ``m.band`` beyond.
    ``z`` is the depth of the plane on which the rings are drawn (in front of
    the lips). On every ring the angles are remapped, piecewise linearly
    between the corners, the middles and the halfway points, so that the
    halfway points lie exactly halfway in x between the middle (x = 0) and the
    corner on the skin while the ring's vertices keep their order.
    """
    nu, need = mouth_params(m, per_lip)
    a_out = m.half_width + m.corner_out
    # ring profile: 0 = inner contour ... k_red = outer lip contour ... rings = band edge
    k_red = max(2, int(round(rings * 0.55)))
    t = np.concatenate([np.linspace(0, 1, k_red + 1) ** 1.3,
                        1 + np.linspace(0, 1, rings - k_red + 1)[1:] ** 1.15])
    up_e, dn_e, side_e = m.band
    par = []  # per ring: A, half heights up and down, bow
    for tk in t:
        if tk <= 1:
            par.append((m.half_width + m.corner_out * tk, m.gap / 2 + (m.upper - m.gap / 2) * tk,
                        m.gap / 2 + (m.lower - m.gap / 2) * tk, tk))
        else:
            e = tk - 1
            par.append((a_out + side_e * e, m.upper + up_e * e, m.lower + dn_e * e, 1.0 - e))
    par = np.array(par)
    nk = len(par)
    # the corners on the skin (nu = 0 left, pi right), then the halfway angles
    two = np.repeat(par, 2, axis=0)
    corner_x = skin_points(shape, _ring_domain(shape, m, np.tile([0.0, np.pi], nk),
                                               *two.T, z))[:, 0].reshape(nk, 2)
    halves = ("half_ul", "half_ur", "half_lr", "half_ll")
    nominal = np.array([need[h] for h in halves])
    left = np.cos(nominal) > 0
    target = 0.5 * np.where(left[None, :], corner_x[:, [0]], corner_x[:, [1]])
    four = np.repeat(par, 4, axis=0)
    actual = _angles_at_x(shape, m, np.tile(nominal, nk), *four.T, z,
                          target.ravel()).reshape(nk, 4)
    knots = np.array([0.0, np.pi / 2, np.pi, 3 * np.pi / 2, 2 * np.pi])
    pos = {name: int(np.argmin(np.abs(np.angle(np.exp(1j * (nu - v))))))
           for name, v in need.items()}
    w_rings, p_rings, s_rings, l_rings = [], [], [], []
    for k in range(nk):
        order = np.argsort(np.concatenate([knots, nominal]))
        k_nom = np.concatenate([knots, nominal])[order]
        k_act = np.concatenate([knots, actual[k]])[order]
        w_rings.append(_ring_domain(shape, m, np.interp(nu, k_nom, k_act), *par[k], z))
        p_rings.append(nu)
        side = np.where(np.isclose(np.sin(nu), 0, atol=1e-12), 0, np.sign(np.sin(nu)))
        s_rings.append(side if k == 0 else np.zeros(len(nu)))
        lab = {}
        if k == 0:
            lab = {"2.4": pos["corner_l"], "2.5": pos["corner_r"], "2.2": pos["mid_u"],
                   "2.3": pos["mid_l"], "2.6": pos["half_ul"], "2.7": pos["half_ur"],
                   "2.8": pos["half_ll"], "2.9": pos["half_lr"]}
        elif k == k_red:
            lab = {"8.3": pos["corner_l"], "8.4": pos["corner_r"], "8.1": pos["mid_u"],
                   "8.2": pos["mid_l"], "8.5": pos["half_ul"], "8.6": pos["half_ur"],
                   "8.7": pos["half_ll"], "8.8": pos["half_lr"], "8.10": pos["bow_l"],
                   "8.9": pos["bow_r"]}
        l_rings.append(lab)
    return _assemble(w_rings, p_rings, s_rings, l_rings)


# -- eyes -----------------------------------------------------------------------


def eye_params(eye: EyeSpec, per_lid: int) -> np.ndarray:
    """Angles (around the eye centre, 0 = outer corner) of the margin's vertices.

    ``per_lid`` + 1 points per lid spread evenly in x (so the middle, x of the
    eyeball centre, is one of them when ``per_lid`` is even).
    """
    up, lo = margin_curve(eye, per_lid + 1)
    P = np.concatenate([up[::-1], lo[1:-1]]) - np.asarray(eye.centre[:2])
    a = np.mod(np.arctan2(P[:, 1], P[:, 0]), 2 * np.pi)
    a[np.isclose(P[:, 1], 0) & (P[:, 0] > 0)] = 0.0
    return np.sort(a)


def _margin_xy(eye: EyeSpec, per_lid: int, alpha: np.ndarray) -> np.ndarray:
    """Front-view (x, y) of the left lid margin's vertices, in the order of ``alpha``."""
    up, lo = margin_curve(eye, per_lid + 1)
    loop = {}
    for P in np.concatenate([up, lo]):
        rel = P - np.asarray(eye.centre[:2])
        a = np.mod(np.arctan2(rel[1], rel[0]), 2 * np.pi)
        if np.isclose(rel[1], 0) and rel[0] > 0:
            a = 0.0
        loop[int(np.argmin(np.abs(np.angle(np.exp(1j * (alpha - a))))))] = P
    return np.array([loop[i] for i in range(len(alpha))])


def _mm_per_domain_unit(shape: HeadShape, w: np.ndarray) -> np.ndarray:
    """Skin length (mm) per unit of domain length at ``w`` along the sphere of radius R."""
    return radius(shape, domain_to_direction(w)) / (1.0 + (w**2).sum(axis=1) / 4.0)


def offset_rings(shape: HeadShape, w0: np.ndarray, dist: np.ndarray,
                 samples: int = 97) -> np.ndarray:
    """Rings around a closed domain loop at given skin distances from it.

    Each vertex of the loop ``w0`` gets a *spoke*: the domain ray from it
    along the bisector of the outward normals of its two edges. Ring ``k``
    has one vertex per spoke, at arc length ``dist[k, i]`` (mm, measured
    on the skin along the spoke) from loop vertex ``i``. Spokes of a convex
    loop fan out, so the rings are nested and matched vertex to vertex
    (checked by the band's quads, :func:`_quads`).

    Parameters
    ----------
    w0
        (n, 2) domain points of the loop, in loop order (either sense).
    dist
        (k, n) mm, increasing along axis 0, all > 0.
    samples
        Points per spoke at which the skin is evaluated to measure arc length.

    Returns
    -------
    (k, n, 2) domain points.

    Raises
    ------
    ModelError
        When a spoke is too short for its distance (the skin shrinks fast
        along it).
    """
    dist = np.atleast_2d(np.asarray(dist, dtype=np.float64))
    nxt, prv = np.roll(w0, -1, axis=0), np.roll(w0, 1, axis=0)
    area = 0.5 * np.sum(w0[:, 0] * nxt[:, 1] - nxt[:, 0] * w0[:, 1])
    # outward normal of an edge (a -> b) of a counter-clockwise loop: (dy, -dx)
    sense = 1.0 if area > 0 else -1.0

    def normal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        e = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
        return sense * np.stack([e[:, 1], -e[:, 0]], axis=1)

    n = normal(prv, w0) + normal(w0, nxt)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # along a spoke the skin is at least as long as the sphere through the start
    # (mm per domain unit), unless the radius drops: go twice as far, then check
    reach = 2.0 * dist.max(axis=0) / _mm_per_domain_unit(shape, w0)
    t = np.linspace(0.0, 1.0, samples)
    S = w0[None] + (t[:, None, None] * reach[None, :, None]) * n[None]
    P = skin_points(shape, S.reshape(-1, 2)).reshape(samples, len(w0), 3)
    arc = np.concatenate([np.zeros((1, len(w0))),
                          np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=2), axis=0)])
    if (arc[-1] < dist.max(axis=0)).any():
        raise ModelError("facegen: a ring spoke is shorter on the skin than its band width")
    out = np.empty((len(dist), len(w0), 2))
    for i in range(len(w0)):
        ti = np.interp(dist[:, i], arc[:, i], t)
        out[:, i] = w0[i] + (ti * reach[i])[:, None] * n[i]
    return out


def eye_bands(shape: HeadShape, eye: EyeSpec, per_lid: int, zetas: np.ndarray,
              crease: float) -> tuple[Band, Band]:
    """The left and the right eye's bands: rings at band coordinates ``zetas``.

    Ring 0 is the lid margin, the almond of :func:`~.head.margin_curve` put
    on the skin along rays from the head centre; its corners carry 3.7 and
    3.11, and the lid middles 3.1 and 3.3 are solved onto x exactly halfway
    between the corners (and the almond's y: tangent to the iris). Ring
    ``k`` lies ``zetas[k]`` times the band width (:func:`~.head.band_width`,
    per direction from the eye centre) from the margin, measured on the skin
    along the spokes of :func:`offset_rings`.
    The ring nearest ``crease`` carries the outer contour middles 3.13/3.9,
    moved sideways onto the corners' halfway x. The right eye is the mirror
    image in the domain (the head is mirror-symmetric): 3.2, 3.4, 3.12, 3.8,
    3.14, 3.10.

    Raises
    ------
    ModelError
        For an odd ``per_lid``, ``zetas`` that do not start at 0 and increase, or
        no ring but the margin nearest ``crease``.
    """
    zetas = np.asarray(zetas, dtype=np.float64)
    if per_lid % 2:
        raise ModelError(f"facegen: eye_per_lid must be even (the lid middle is a vertex), "
                         f"got {per_lid}")
    if zetas[0] != 0.0 or (np.diff(zetas) <= 0).any():
        raise ModelError(f"facegen: eye ring zetas must start at 0 and increase: {zetas}")
    alpha = eye_params(eye, per_lid)
    k_crease = int(np.argmin(np.abs(zetas - crease)))
    if k_crease == 0:
        raise ModelError(f"facegen: no eye ring near the crease {crease} (zetas {zetas})")
    i_top = int(np.argmin(np.abs(alpha - np.pi / 2)))
    i_bot = int(np.argmin(np.abs(alpha - 3 * np.pi / 2)))
    i_in = int(np.argmin(np.abs(alpha - np.pi)))
    # the margin: on the rays from the head centre through the almond drawn on the
    # lid ellipsoid (where the skin is that ellipsoid; near the inner corner the
    # skin turns away from the front view, so no front-view solving there) ...
    xy = _margin_xy(eye, per_lid, alpha)
    e = np.asarray(eye.centre, dtype=np.float64)
    ax = np.asarray(eye.lid_axes, dtype=np.float64)
    u = 1.0 - ((xy[:, 0] - e[0]) / ax[0]) ** 2 - ((xy[:, 1] - e[1]) / ax[1]) ** 2
    P = np.column_stack([xy, e[2] + ax[2] * np.sqrt(np.clip(u, 0.0, None))])
    w0 = direction_to_domain(P - np.asarray(shape.centre, dtype=np.float64))
    # ... and the lid middles solved onto x halfway between the corners
    x_mid = 0.5 * (skin_points(shape, w0[[0]])[0, 0] + skin_points(shape, w0[[i_in]])[0, 0])
    mid = [i_top, i_bot]
    w0[mid] = solve_on_skin(shape, np.column_stack([[x_mid, x_mid], xy[mid, 1]]),
                            skin_points(shape, w0[mid]), iterations=60)
    W = np.concatenate([w0[None], offset_rings(shape, w0, zetas[1:, None]
                                               * band_width(eye, alpha)[None])])
    Pc = skin_points(shape, W[k_crease, mid])
    W[k_crease, mid] = solve_on_skin(shape, np.column_stack([[x_mid, x_mid], Pc[:, 1]]), Pc,
                                     iterations=60)
    s = np.where(np.sin(alpha) > 1e-9, 1, np.where(np.sin(alpha) < -1e-9, -1, 0))
    out = []
    for right in (False, True):
        names = (("3.2", "3.4", "3.12", "3.8", "3.14", "3.10") if right
                 else ("3.1", "3.3", "3.7", "3.11", "3.13", "3.9"))
        # the right eye's loop runs the other way round; keep angles increasing
        p = np.mod(np.pi - alpha, 2 * np.pi) if right else alpha
        order = np.argsort(p, kind="stable")
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        Wk = W * np.array([-1.0, 1.0]) if right else W
        labels = [{} for _ in zetas]
        labels[0] = {names[0]: inv[i_top], names[1]: inv[i_bot], names[2]: inv[0],
                     names[3]: inv[i_in]}
        labels[k_crease] = {names[4]: inv[i_top], names[5]: inv[i_bot]}
        out.append(_assemble([wk[order] for wk in Wk], [p[order]] * len(zetas),
                             [s[order]] + [np.zeros(len(alpha))] * (len(zetas) - 1), labels))
    return out[0], out[1]


# -- neck -----------------------------------------------------------------------


def neck_loop(shape: HeadShape, n: int, y_front: float, y_back: float) -> np.ndarray:
    """Domain points of the neck cut: ``n`` skin points around the neck.

    The cut is lower under the chin (``y_front``) than at the nape
    (``y_back``), varying with the cosine of the azimuth around the centre.
    Each point is found by bisection down its meridian.
    """
    from facewb_datasets.facegen.head import direction_to_domain, surface_points

    c = np.asarray(shape.centre, dtype=np.float64)
    az = np.linspace(0, 2 * np.pi, n, endpoint=False)
    y_cut = 0.5 * (y_front + y_back) + 0.5 * (y_front - y_back) * np.cos(az)
    lo = np.full(n, np.radians(60.0))
    hi = np.full(n, np.radians(178.0))
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        d = np.stack([np.sin(mid) * np.sin(az), np.cos(mid), np.sin(mid) * np.cos(az)], 1)
        above = surface_points(shape, d)[:, 1] > y_cut
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    rho = 0.5 * (lo + hi)
    d = np.stack([np.sin(rho) * np.sin(az), np.cos(rho), np.sin(rho) * np.cos(az)], 1)
    del c
    return direction_to_domain(d)
