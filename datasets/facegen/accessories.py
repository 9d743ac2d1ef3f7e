"""Rigid accessory meshes of a generated head: eyeballs, teeth, tongue.

Each function returns plain arrays (vertices mm, triangles, outward-facing,
closed manifold) plus the vertex indices of the feature points that sit on
the mesh, so the model builder can bind them.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ModelError

#: Vertex colours of the eyeball (RGB in [0, 1]).
SCLERA = (0.96, 0.95, 0.92)
PUPIL = (0.03, 0.03, 0.04)


def _grid_faces(n_rings: int, n_az: int, first: int) -> list[tuple[int, int, int]]:
    """Quads between consecutive rings of ``n_az`` vertices starting at ``first``."""
    out = []
    for k in range(n_rings - 1):
        a0 = first + k * n_az
        b0 = a0 + n_az
        for j in range(n_az):
            j1 = (j + 1) % n_az
            out.append((a0 + j, b0 + j, b0 + j1))
            out.append((a0 + j, b0 + j1, a0 + j1))
    return out


def sphere_rings(radius: float, polar: np.ndarray, n_az: int) -> tuple[np.ndarray, np.ndarray]:
    """A sphere around the origin with its poles on the z axis.

    Parameters
    ----------
    radius
        mm.
    polar
        Increasing angles (radians) from +z, strictly between 0 and pi, of the
        rings of latitude.
    n_az
        Vertices per ring; azimuth 0 is +x, pi/2 is +y.

    Returns
    -------
    V
        (2 + len(polar) * n_az, 3): vertex 0 is the +z pole, the last the -z pole.
    F
        Outward-facing triangles.
    """
    az = 2 * np.pi * np.arange(n_az) / n_az
    rings = [np.stack([np.sin(t) * np.cos(az), np.sin(t) * np.sin(az),
                       np.full(n_az, np.cos(t))], 1) for t in polar]
    V = np.concatenate([[[0, 0, 1.0]], *rings, [[0, 0, -1.0]]]) * radius
    F = []
    for j in range(n_az):
        F.append((0, 1 + j, 1 + (j + 1) % n_az))
    F += _grid_faces(len(polar), n_az, 1)
    last = len(V) - 1
    base = 1 + (len(polar) - 1) * n_az
    for j in range(n_az):
        F.append((last, base + (j + 1) % n_az, base + j))
    return V, np.array(F, dtype=np.int64)


def eyeball(centre: np.ndarray, radius: float, iris_radius: float, pupil_radius: float,
            iris_color: tuple[float, float, float], n_az: int, n_polar: int):
    """An eyeball looking along +z, with iris and pupil as vertex colours.

    Rings of latitude sit on both sides of the pupil and iris borders (a
    fraction of a degree apart) so the colours change sharply there.

    Returns
    -------
    V, F, colors
        Vertices (mm), triangles, per-vertex RGB. Vertex 0 is the centre of
        the pupil on the eyeball's surface (feature point 3.5 / 3.6).
    """
    tp = np.arcsin(pupil_radius / radius)
    ti = np.arcsin(iris_radius / radius)
    eps = np.radians(0.3)
    front = np.concatenate([np.linspace(0, tp, 3)[1:-1], [tp - eps, tp + eps],
                            np.linspace(tp, ti, 4)[1:-1], [ti - eps, ti + eps]])
    back = np.linspace(ti + eps, np.pi, n_polar + 1)[1:-1]
    polar = np.concatenate([front, back])
    V, F = sphere_rings(radius, polar, n_az)
    theta = np.arccos(np.clip(V[:, 2] / radius, -1, 1))
    iris = np.asarray(iris_color, dtype=np.float64)
    # the iris darkens a little towards its rim
    shade = 1.0 - 0.35 * np.clip((theta - tp) / (ti - tp), 0, 1)
    colors = np.where((theta <= tp + 1e-9)[:, None], np.asarray(PUPIL),
                      np.where((theta <= ti + 1e-9)[:, None], iris[None, :] * shade[:, None],
                               np.asarray(SCLERA)))
    return V + np.asarray(centre, dtype=np.float64), F, colors


def _arch_frame(s: np.ndarray, half_width: float, depth: float):
    """Points and in-plane outward normals of a dental arch ``z = -depth * (x/hw)^2``."""
    x = s * half_width
    z = -depth * s**2
    tx = np.ones_like(s) * half_width
    tz = -2 * depth * s
    n = np.stack([-tz, tx], 1)  # rotate the tangent: outward (towards +z at the front)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return np.stack([x, z], 1), n


def teeth_arch(front: np.ndarray, half_width: float, depth: float, top: float,
               bottom: float, thick_top: float, thick_bottom: float, n_along: int):
    """A closed dental arch: a tapered slab swept along a parabola, ends capped.

    Parameters
    ----------
    front
        (3,) mm: the middle of the arch's front face at y = 0 of the slab
        (its x must be the midline); the slab spans ``bottom`` < y < ``top``.
    half_width, depth
        The arch curve reaches ``x = +-half_width`` at ``depth`` mm behind the front.
    thick_top, thick_bottom
        Thickness (mm) at the top and the bottom edge (thin at the cutting edge).
    n_along
        Samples along the arch (odd: one is on the midline).

    Returns
    -------
    V, F, marks
        Vertices, triangles, and indices {"top": front-top vertex on the
        midline, "bottom": front-bottom vertex on the midline}.
    """
    if n_along % 2 == 0:
        raise ModelError(f"facegen: teeth n_along must be odd (a sample on the midline), "
                         f"got {n_along}")
    s = np.linspace(-1, 1, n_along)
    P, N = _arch_frame(s, half_width, depth)
    # cross-section: front-top, front-bottom, back-bottom, back-top (+ rounded midpoints)
    sec = [(0.0, top), (0.0, 0.5 * (top + bottom)), (0.0, bottom),
           (-thick_bottom, bottom), (-0.5 * (thick_top + thick_bottom), 0.5 * (top + bottom)),
           (-thick_top, top)]
    ns = len(sec)
    V = []
    for (px, pz), (nx, nz) in zip(P, N, strict=True):
        for off, y in sec:
            V.append((px + off * nx, y, pz + off * nz))
    V = np.array(V) + np.asarray(front, dtype=np.float64) * np.array([1.0, 1.0, 1.0])
    F = []
    for i in range(n_along - 1):
        a, b = i * ns, (i + 1) * ns
        for j in range(ns):
            j1 = (j + 1) % ns
            F.append((a + j, a + j1, b + j1))
            F.append((a + j, b + j1, b + j))
    # end caps (fans around the centre of the section)
    cap = []
    for end, first in ((0, 0), (1, (n_along - 1) * ns)):
        c = len(V) + len(cap)
        cap.append(V[first:first + ns].mean(axis=0))
        for j in range(ns):
            j1 = (j + 1) % ns
            F.append((c, first + j1, first + j) if end == 0 else (c, first + j, first + j1))
    V = np.concatenate([V, np.array(cap)])
    F = np.array(F, dtype=np.int64)
    mid = (n_along // 2) * ns
    return V, F, {"top": mid + 0, "bottom": mid + 2}


def oriented_outward(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Faces of a closed mesh flipped if needed so the enclosed volume is positive."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    return F if vol > 0 else F[:, ::-1].copy()


def tongue(tip: np.ndarray, half_width: float, half_height: float, half_length: float,
           n_az: int, n_rings: int):
    """A tongue: an ellipsoid lying along z whose front pole is the tip ``tip`` (6.1).

    Returns
    -------
    V, F, marks
        marks: {"6.1": tip, "6.2": middle of the upper surface, "6.3": left
        edge, "6.4": right edge}; 6.2-6.4 share one ring, so they have the
        same z.
    """
    if n_az % 4:
        raise ModelError(f"facegen: tongue n_az must be a multiple of 4, got {n_az}")
    n_rings += (n_rings + 1) % 2  # odd: a middle ring at the centre
    polar = np.linspace(0, np.pi, n_rings + 2)[1:-1]
    V, F = sphere_rings(1.0, polar, n_az)
    # flatter underneath, fuller towards the back
    V = V * np.array([half_width, half_height, half_length])
    under = V[:, 1] < 0
    V[under, 1] *= 0.6
    centre = np.asarray(tip, dtype=np.float64) - np.array([0.0, 0.0, half_length])
    V = V + centre
    mid_ring = n_rings // 2
    base = 1 + mid_ring * n_az
    return V, F, {"6.1": 0, "6.2": base + n_az // 4, "6.3": base, "6.4": base + n_az // 2}
