"""The skin surface of a generated head: a radial function around a centre.

The head is *star-shaped* around a centre ``c`` inside it: every point of the
skin is ``c + R(d) d`` for a unit direction ``d``, so any triangulation of a
patch of directions maps to an embedded surface (no self-intersections by
construction, as long as the triangles are small against the curvature).

``R`` is built in two layers:

1. a base skull, the smooth union of convex superellipsoids (cranium, mid-face,
   jaw, neck); the radius at which a ray from ``c`` leaves a convex body
   containing ``c`` is single-valued, and so is a smooth maximum of them;
2. anatomical features (brow ridge, nose, cheeks, chin, ears...) as radial
   displacements, each a smooth bump evaluated at the base-surface point the
   ray passes through (3-D anisotropic Gaussians and Gaussian "ridges" along
   segments), so a feature is placed by a point and widths in millimetres.

The parameter domain of the skin is the stereographic plane seen from the top
of the head (:func:`domain_to_direction`): it is conformal, so a Delaunay
triangulation in the plane gives well-shaped triangles on the head, and it
covers every direction except straight down, which lies in the neck opening.

Coordinates are millimetres; +x the face's left, +y up, +z out of the face.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Superellipsoid:
    """A convex body ``sum(|(p - centre) / axes|**exponent) <= 1`` (exponent >= 2).

    Parameters
    ----------
    centre
        (3,) mm.
    axes
        (3,) semi-axes in mm.
    exponent
        2 is an ellipsoid; larger values square the body off.
    pitch
        Degrees of rotation about the x axis (positive tips the front, +z, down).
    """

    centre: tuple[float, float, float]
    axes: tuple[float, float, float]
    exponent: float = 2.0
    pitch: float = 0.0


@dataclass(frozen=True)
class Blob:
    """A radial bump ``amp * exp(-|(p - centre) / sigma|^2 / 2)`` (amp in mm, may be < 0).

    ``mirror`` adds the same bump mirrored to the other side (x -> -x).
    """

    centre: tuple[float, float, float]
    sigma: tuple[float, float, float]
    amp: float
    mirror: bool = False
    #: widths (mm) on the negative side of the centre (default: ``sigma``).
    sigma_neg: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Ridge:
    """A radial bump along a segment: Gaussian in the distance to the segment.

    The amplitude goes linearly from ``amp0`` at ``p0`` to ``amp1`` at ``p1``;
    ``sigma`` (3,) are the widths (mm) of the Gaussian in x, y, z around the
    closest point of the segment. ``mirror`` as for :class:`Blob`.
    """

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    sigma: tuple[float, float, float]
    amp0: float
    amp1: float
    mirror: bool = False


@dataclass(frozen=True)
class Ear:
    """The left ear (mirrored for the right one) as a relief on the side of the head.

    In the ear's own side-view frame (``u`` up the ear, tilted back by
    ``tilt`` degrees, ``v`` towards the back of the head) the outline is an
    ellipse ``height`` x ``width`` mm with a narrower lobe; the relief stands
    off the head by up to ``protrusion`` mm at the back rim (the ear is
    attached at its front), with a raised rim (helix) and a hollow bowl
    (concha) in front of the ear canal.
    """

    centre: tuple[float, float, float]
    height: float = 62.0
    width: float = 32.0
    tilt: float = 15.0
    protrusion: float = 16.0
    edge: float = 0.12


def ear_frame(ear: Ear, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Normalised ear coordinates (u, v) in [-1, 1] of points ``p`` (n, 3) (left ear)."""
    t = np.radians(ear.tilt)
    dy = p[:, 1] - ear.centre[1]
    dz = p[:, 2] - ear.centre[2]
    # u: up the ear, leaning back (towards -z) by the tilt; v: towards the back
    u = dy * np.cos(t) - dz * np.sin(t)
    v = -dz * np.cos(t) - dy * np.sin(t)
    return u / (ear.height / 2), v / (ear.width / 2)


def ear_height(ear: Ear, p: np.ndarray) -> np.ndarray:
    """Relief (mm) of the left ear at base-surface points ``p`` (n, 3)."""
    u, v = ear_frame(ear, p)
    # the lobe (u < -0.5) is narrower and thinner
    narrow = 1.0 - 0.35 * _smoothstep((-u - 0.3) / 0.7)
    vv = v / narrow
    rho = np.sqrt(u**2 + vv**2)
    plate = 1.0 - _smoothstep((rho - (1.0 - ear.edge)) / ear.edge)
    # stands off most at the back rim, little at the front attachment
    lift = ear.protrusion * (0.3 + 0.7 * _smoothstep((vv + 0.9) / 1.6))
    lift *= 1.0 - 0.45 * _smoothstep((-u - 0.45) / 0.4)
    rim = 2.2 * np.exp(-0.5 * ((rho - 0.82) / 0.09) ** 2) * (vv > -0.5)
    bowl = 0.75 * np.exp(-0.5 * (((u + 0.05) / 0.32) ** 2 + ((vv + 0.05) / 0.42) ** 2))
    h = plate * (lift * (1.0 - bowl) + rim)
    return np.where(p[:, 0] > 0, h, 0.0)


@dataclass(frozen=True)
class EyeSpec:
    """The left eye (x > 0); the right eye is its mirror image.

    The lid margin is an almond in the front view: its corners are
    ``half_width`` either side of the eyeball centre, at heights ``corner_y``
    (inner, outer) relative to it, and the lids are tangent to the iris at the
    middle (upper lid ``iris_radius`` above the centre, lower lid as far below),
    as MPEG-4's neutral face asks. In depth the margin lies on the *lid
    ellipsoid* (semi-axes ``lid_axes`` around the eyeball centre, larger than
    the eyeball). Around the opening the skin hugs that ellipsoid, thickened
    by up to ``thickness``, then blends into the general face over a band
    ``band`` mm wide (above, inner side, below, outer side) measured from the
    margin. Wherever the result would come closer than ``clearance`` to the
    eyeball, the skin is lifted onto that distance (:func:`radius`), so the
    eyeball never pokes through the lids.

    Parameters are millimetres.
    """

    centre: tuple[float, float, float]
    radius: float
    iris_radius: float
    half_width: float
    corner_y: tuple[float, float]
    lid_axes: tuple[float, float, float]
    thickness: float = 1.6
    band: tuple[float, float, float, float] = (11.0, 6.0, 9.0, 9.0)
    upper_power: float = 1.0
    lower_power: float = 0.9
    #: fraction of the band over which the skin still hugs the lid ellipsoid.
    hug: float = 0.25
    #: fraction of the band where the skin is back on the general face.
    blend_end: float = 0.6
    #: mm the skin keeps off the eyeball (sphere of ``radius`` around ``centre``)
    #: everywhere, whatever the general face does in the eye socket.
    clearance: float = 0.6


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def margin_curve(eye: EyeSpec, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of the left eye's lid margin, ``n`` points per lid, absolute mm.

    Returns ``(upper, lower)``, each (n, 2) from the inner corner to the outer
    corner (increasing x); both include the two corners.
    """
    X = np.linspace(-1.0, 1.0, n) * eye.half_width
    yi, yo = eye.corner_y
    chord = yi + (yo - yi) * (X + eye.half_width) / (2 * eye.half_width)
    mid = 0.5 * (yi + yo)
    u = np.clip(1.0 - (X / eye.half_width) ** 2, 0.0, 1.0)
    up = chord + (eye.iris_radius - mid) * u**eye.upper_power
    lo = chord - (eye.iris_radius + mid) * u**eye.lower_power
    cx, cy = eye.centre[0], eye.centre[1]
    return (np.stack([cx + X, cy + up], 1), np.stack([cx + X, cy + lo], 1))


def _margin_polar(eye: EyeSpec) -> tuple[np.ndarray, np.ndarray]:
    """The margin as r(alpha) around the eye centre in the front view (sorted angles)."""
    up, lo = margin_curve(eye, 801)
    P = np.concatenate([up, lo[1:-1]]) - np.asarray(eye.centre[:2])
    a = np.arctan2(P[:, 1], P[:, 0])
    order = np.argsort(a)
    return a[order], np.hypot(P[order, 0], P[order, 1])


def _interp_periodic(a: np.ndarray, xa: np.ndarray, ya: np.ndarray) -> np.ndarray:
    xs = np.concatenate([xa - 2 * np.pi, xa, xa + 2 * np.pi])
    ys = np.concatenate([ya, ya, ya])
    return np.interp(a, xs, ys)


def band_width(eye: EyeSpec, alpha: np.ndarray) -> np.ndarray:
    """Width (mm) of the lid band in front-view direction ``alpha`` from the eye centre."""
    top, inner, bottom, outer = eye.band
    c, s = np.cos(alpha), np.sin(alpha)
    return (top * np.maximum(s, 0) ** 2 + bottom * np.maximum(-s, 0) ** 2
            + outer * np.maximum(c, 0) ** 2 + inner * np.maximum(-c, 0) ** 2)


_POLAR_CACHE: dict[EyeSpec, tuple[np.ndarray, np.ndarray]] = {}


def _margin_polar_cached(eye: EyeSpec) -> tuple[np.ndarray, np.ndarray]:
    if eye not in _POLAR_CACHE:
        _POLAR_CACHE[eye] = _margin_polar(eye)
    return _POLAR_CACHE[eye]


def _ellipsoid_exit(centre: np.ndarray, axes: np.ndarray, c: np.ndarray, d: np.ndarray):
    """Exit distance of rays c + t d from an ellipsoid (NaN where they miss it)."""
    q = (c - centre) / axes
    e = d / axes
    A = (e**2).sum(axis=1)
    B = 2.0 * (e @ q)
    C = float(q @ q) - 1.0
    disc = B * B - 4 * A * C
    with np.errstate(invalid="ignore"):
        return np.where(disc >= 0, (-B + np.sqrt(np.maximum(disc, 0))) / (2 * A), np.nan)


def eye_zeta(eye: EyeSpec, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Band coordinate of rays ``d`` for the left eye (0 on the margin; inf far away)."""
    e0 = np.asarray(eye.centre, dtype=np.float64)
    t = _ellipsoid_exit(e0, np.asarray(eye.lid_axes, dtype=np.float64), c, d)
    p = c + t[:, None] * d
    # only the front half of the lid ellipsoid carries the lids
    ok = np.isfinite(t)
    rel = p[:, :2] - e0[:2]
    alpha = np.arctan2(rel[:, 1], rel[:, 0])
    a_tab, r_tab = _margin_polar_cached(eye)
    q = np.hypot(rel[:, 0], rel[:, 1]) - _interp_periodic(alpha, a_tab, r_tab)
    zeta = q / band_width(eye, alpha)
    return np.where(ok, zeta, np.inf)


@dataclass(frozen=True)
class HeadShape:
    """Everything that defines the skin's radial function.

    Parameters
    ----------
    centre
        (3,) mm: the star centre ``c`` of the radial representation.
    bodies
        Convex bodies whose smooth union is the base skull; each must contain
        ``centre``.
    softness
        mm: width of the smooth maximum between bodies (rounded creases).
    bumps
        :class:`Blob` and :class:`Ridge` features added along the rays.
    eye
        The left eye's lids (mirrored for the right eye), or ``None``.
    """

    centre: tuple[float, float, float]
    bodies: tuple[Superellipsoid, ...]
    softness: float = 4.0
    bumps: tuple[Blob | Ridge, ...] = field(default_factory=tuple)
    eye: EyeSpec | None = None
    ear: Ear | None = None


# -- the parameter domain -------------------------------------------------------


def domain_to_direction(w: np.ndarray) -> np.ndarray:
    """Unit directions for points of the stereographic plane seen from the top (+y).

    Parameters
    ----------
    w
        (n, 2) plane coordinates (u, v); u goes with +x, v with +z; the origin
        is straight up, the unit circle |w| = 2 is the horizon.

    Returns
    -------
    (n, 3) unit vectors.
    """
    w = np.asarray(w, dtype=np.float64)
    t2 = (w**2).sum(axis=1) / 4.0
    d = np.stack([w[:, 0], 1.0 - t2, w[:, 1]], axis=1)
    return d / (1.0 + t2)[:, None]


def direction_to_domain(d: np.ndarray) -> np.ndarray:
    """Inverse of :func:`domain_to_direction` (directions need not be unit; not straight down)."""
    d = np.asarray(d, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    s = 2.0 / (1.0 + d[:, 1])
    return np.stack([d[:, 0] * s, d[:, 2] * s], axis=1)


# -- the base skull --------------------------------------------------------------


def _exit_distance(body: Superellipsoid, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distance along each ray ``c + t d`` at which it leaves the convex body."""
    o = np.asarray(body.centre, dtype=np.float64)
    a = np.asarray(body.axes, dtype=np.float64)
    # body frame: undo the pitch (a rotation about x)
    cp, sp = np.cos(np.radians(body.pitch)), np.sin(np.radians(body.pitch))
    rot = np.array([[1.0, 0.0, 0.0], [0.0, cp, -sp], [0.0, sp, cp]])
    q = (rot @ (c - o)) / a
    e = (d @ rot.T) / a
    n = body.exponent
    # the ellipsoid with the same axes: exact for n = 2, a start from inside otherwise
    A = (e**2).sum(axis=1)
    B = 2.0 * (e @ q)
    C = float(q @ q) - 1.0
    disc = B * B - 4 * A * C
    # a body need not contain the centre: rays that miss it give 0 (no say in the union)
    hit = disc > 0
    t = np.where(hit, (-B + np.sqrt(np.where(hit, disc, 0.0))) / (2 * A), 0.0)
    hit &= t > 0
    t = np.where(hit, t, 0.0)
    if n == 2.0:
        return t
    # Newton on the convex level function sum |q + t e|^n - 1 (monotone after one step)
    for _ in range(8):
        u = q + t[:, None] * e
        au = np.abs(u)
        f = (au**n).sum(axis=1) - 1.0
        df = (n * au ** (n - 1) * np.sign(u) * e).sum(axis=1)
        t = np.where(hit, t - f / np.where(hit, df, 1.0), 0.0)
    return t


def base_radius(shape: HeadShape, d: np.ndarray) -> np.ndarray:
    """Radius (mm) of the base skull along unit directions ``d`` (n, 3) from the centre."""
    c = np.asarray(shape.centre, dtype=np.float64)
    t = np.stack([_exit_distance(b, c, d) for b in shape.bodies], axis=1)
    # Smooth maximum (log-sum-exp): >= max, rounded where bodies cross.
    s = shape.softness
    tm = t.max(axis=1)
    return tm + s * np.log(np.exp((t - tm[:, None]) / s).sum(axis=1))


def _segment_offsets(p: np.ndarray, r: Ridge, p0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p1 = np.asarray(r.p1, dtype=np.float64)
    seg = p1 - p0
    L2 = float(seg @ seg)
    s = np.clip(((p - p0) @ seg) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(p))
    return p - (p0 + s[:, None] * seg), s


def bump_height(shape: HeadShape, p: np.ndarray) -> np.ndarray:
    """Sum of the feature displacements (mm) at base-surface points ``p`` (n, 3)."""
    h = np.zeros(len(p))
    for b in shape.bumps:
        sides = (1.0, -1.0) if b.mirror else (1.0,)
        for sx in sides:
            flip = np.array([sx, 1.0, 1.0])
            sig = np.asarray(b.sigma, dtype=np.float64)
            if isinstance(b, Blob):
                off = p - np.asarray(b.centre) * flip
                if b.sigma_neg is not None:
                    sig = np.where(off * flip < 0, np.asarray(b.sigma_neg, dtype=np.float64), sig)
                off = off / sig
                h += b.amp * np.exp(-0.5 * (off**2).sum(axis=1))
            else:
                p0 = np.asarray(b.p0, dtype=np.float64) * flip
                mirrored = Ridge(p0=tuple(p0), p1=tuple(np.asarray(b.p1) * flip),
                                 sigma=b.sigma, amp0=b.amp0, amp1=b.amp1)
                off, s = _segment_offsets(p, mirrored, p0)
                amp = b.amp0 + s * (b.amp1 - b.amp0)
                h += amp * np.exp(-0.5 * ((off / sig) ** 2).sum(axis=1))
    return h


def general_radius(shape: HeadShape, d: np.ndarray) -> np.ndarray:
    """Radius (mm) of base skull plus features, before the eyelids are fitted."""
    c = np.asarray(shape.centre, dtype=np.float64)
    r0 = base_radius(shape, d)
    p = c + r0[:, None] * d
    h = bump_height(shape, p)
    if shape.ear is not None:
        h += ear_height(shape.ear, p) + ear_height(shape.ear, p * np.array([-1.0, 1.0, 1.0]))
    return r0 + h


def _lid_blend(eye: EyeSpec, cc: np.ndarray, dd: np.ndarray, z: np.ndarray,
               r: np.ndarray) -> np.ndarray:
    """Radius of rays ``dd`` from ``cc`` at band coordinates ``z`` < 1: the thickened lid
    ellipsoid blended with the general radius ``r`` (left-eye frame)."""
    thick = eye.thickness * _smoothstep(z / max(eye.hug, 1e-9))
    axes = np.asarray(eye.lid_axes, dtype=np.float64)[None, :] + thick[:, None]
    q = (cc - np.asarray(eye.centre))[None, :] / axes
    e = dd / axes
    A = (e**2).sum(axis=1)
    B = 2.0 * (e * q).sum(axis=1)
    C = (q**2).sum(axis=1) - 1.0
    root = np.sqrt(np.maximum(B * B - 4 * A * C, 0.0))
    r_lid = (-B + root) / (2 * A)
    # cosine between the ray and the margin ellipsoid's normal (in its
    # unit-sphere frame): near its silhouette the lid surface is left alone
    a0 = np.asarray(eye.lid_axes, dtype=np.float64)
    q0 = (cc - np.asarray(eye.centre)) / a0
    e0 = dd / a0
    A0 = (e0**2).sum(axis=1)
    B0 = 2.0 * (e0 @ q0)
    root0 = np.sqrt(np.maximum(B0 * B0 - 4 * A0 * (float(q0 @ q0) - 1.0), 0.0))
    t0 = (-B0 + root0) / (2 * A0)
    graze = _smoothstep((root0 / (2 * np.sqrt(A0)) - 0.15) / 0.25)
    # and only its front half carries the lids
    zloc = (cc[2] + t0 * dd[:, 2] - eye.centre[2]) / a0[2]
    graze *= _smoothstep(zloc / 0.35)
    keep = (1.0 - _smoothstep((z - eye.hug) / (eye.blend_end - eye.hug))) * graze
    return keep * r_lid + (1.0 - keep) * r


def radius(shape: HeadShape, d: np.ndarray) -> np.ndarray:
    """Skin radius (mm) along unit directions ``d`` (n, 3).

    The general surface (:func:`general_radius`) everywhere except in the lid
    bands, where it is blended with the thickened lid ellipsoid; then, for the
    rays through each eyeball, lifted (smoothly, over :data:`SOFT_FLOOR` mm)
    to at least ``clearance`` outside the eyeball.
    """
    r = general_radius(shape, d)
    eye = shape.eye
    if eye is None:
        return r
    c = np.asarray(shape.centre, dtype=np.float64)
    for sx in (1.0, -1.0):
        # the right eye: evaluate the left eye's lids on mirrored rays
        dd = d * np.array([sx, 1.0, 1.0])
        cc = c * np.array([sx, 1.0, 1.0])
        zeta = eye_zeta(eye, cc, dd)
        near = zeta < 1.0
        if near.any():
            r[near] = _lid_blend(eye, cc, dd[near], zeta[near], r[near])
        # keep off the eyeball: rays through the sphere of radius + clearance
        # leave the skin no nearer than where they leave that sphere
        t_ball = _ellipsoid_exit(np.asarray(eye.centre, dtype=np.float64),
                                 np.full(3, eye.radius + eye.clearance), cc, dd)
        hit = np.isfinite(t_ball) & (t_ball > 0)
        r[hit] = t_ball[hit] + _soft_floor(r[hit] - t_ball[hit], SOFT_FLOOR)
    return r


#: mm over which :func:`radius` lifts the skin onto the eyeball's clearance sphere.
SOFT_FLOOR = 0.3


def _soft_floor(x: np.ndarray, s: float) -> np.ndarray:
    """A C1 version of ``max(x, 0)``: exact for ``x >= s``, 0 for ``x <= -s``, >= 0."""
    return np.where(x >= s, x, np.where(x <= -s, 0.0, (x + s) ** 2 / (4 * s)))


def surface_points(shape: HeadShape, d: np.ndarray) -> np.ndarray:
    """Skin points (n, 3) mm along unit directions ``d`` (n, 3)."""
    c = np.asarray(shape.centre, dtype=np.float64)
    return c + radius(shape, d)[:, None] * d


def skin_points(shape: HeadShape, w: np.ndarray) -> np.ndarray:
    """Skin points (n, 3) mm for domain points ``w`` (n, 2)."""
    return surface_points(shape, domain_to_direction(w))


def solve_on_skin(
    shape: HeadShape,
    targets: np.ndarray,
    guess: np.ndarray,
    axes: tuple[int, int] = (0, 1),
    iterations: int = 40,
    tol: float = 1e-6,
) -> np.ndarray:
    """Domain points whose skin points have the given two coordinates.

    Newton's method with a finite-difference Jacobian, all points at once:
    ``skin_points(shape, w)[:, axes] == targets``. Used to put mesh vertices
    exactly where the feature-point constraints want them (x on the midline,
    halfway points...).

    Parameters
    ----------
    targets
        (n, 2) mm: wanted values of coordinates ``axes`` (default x and y, the
        front view; (1, 2) is the side view).
    guess
        (n, 3) mm: rough 3-D positions near the wanted points (the direction
        from the centre seeds the search).
    axes
        The two coordinates fixed.
    tol
        mm: the largest error accepted.

    Returns
    -------
    (n, 2) domain points.

    Raises
    ------
    ModelError
        When a point does not converge (the target is off the surface or the
        surface folds over in that view).
    """
    from workbench.errors import ModelError

    c = np.asarray(shape.centre, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    w = direction_to_domain(np.asarray(guess, dtype=np.float64) - c)
    ax = list(axes)
    h = 1e-6
    for _ in range(iterations):
        # scale the difference step with the domain's stretch (|w| large near the neck)
        hs = h * (1.0 + (w**2).sum(axis=1) / 4.0)
        f0 = skin_points(shape, w)[:, ax] - targets
        if np.abs(f0).max() < 1e-3 * tol:
            break
        fu = skin_points(shape, w + np.stack([hs, 0 * hs], 1))[:, ax] - targets
        fv = skin_points(shape, w + np.stack([0 * hs, hs], 1))[:, ax] - targets
        J = np.stack([(fu - f0) / hs[:, None], (fv - f0) / hs[:, None]], axis=2)
        # Levenberg-Marquardt step, then the best of a few step lengths per point
        # (the front view nearly folds on steep walls such as the orbital rim)
        JtJ = np.einsum("nki,nkj->nij", J, J)
        lam = 1e-9 * np.einsum("nii->n", JtJ)[:, None, None] * np.eye(2)[None]
        step = np.linalg.solve(JtJ + lam, -np.einsum("nki,nk->ni", J, f0)[:, :, None])[:, :, 0]
        n = np.linalg.norm(step, axis=1) / (1.0 + (w**2).sum(axis=1) / 4.0)
        step *= np.minimum(1.0, 0.05 / np.maximum(n, 1e-300))[:, None]
        best_w, best_f = w, np.abs(f0).sum(axis=1)
        for frac in (1.0, 0.5, 0.25, 0.1, 0.03):
            cand = w + frac * step
            fc = np.abs(skin_points(shape, cand)[:, ax] - targets).sum(axis=1)
            better = fc < best_f
            best_w = np.where(better[:, None], cand, best_w)
            best_f = np.where(better, fc, best_f)
        w = best_w
    err = np.abs(skin_points(shape, w)[:, ax] - targets).max(axis=1)
    if (err > tol).any():
        k = int(np.argmax(err))
        raise ModelError(
            f"facegen: no skin point at {axes} = {targets[k].tolist()} "
            f"(off by {err[k]:.3g} mm after {iterations} Newton steps)"
        )
    return w
