"""Compiled per-query kernel behind :func:`workbench.geometry.sibson.sibson_coordinates`.

Private module: the maths, the tolerances and the table layout are documented in
``docs/sibson.md`` and in :mod:`workbench.geometry.sibson`, which builds every array this
kernel reads. Everything here is in the *normalised* frame of the tables (sites
centred on their bounding box and scaled so that its diagonal is 1).

For each query ``x`` the kernel

0. finds a tetrahedron containing ``x`` by a visibility walk from the previous
   query's (or takes the one given),
1. grows the Bowyer-Watson conflict region from it by a depth-first search over
   ``neigh`` (a tetrahedron is in conflict when the power of ``x`` with
   respect to its circumsphere is below ``-TIE R^2``, so that co-spherical ties are
   decided the same way for every tetrahedron of the tie; a flat one is taken
   whenever it is reached),
2. adds, for every conflict tetrahedron ``T`` and each of its vertices ``i``, the
   precomputed circumcentric dual volume ``tau[T, i]`` (the part of the old Voronoi
   cell of ``i`` that ``T`` carries),
3. subtracts, for every cavity boundary face ``f``, the same dual volumes of the
   new tetrahedron ``(x, f)`` (computed here, with ``x`` as the origin),

so that ``acc[i]`` ends as the volume that site ``i`` loses to ``x`` and their sum as
the volume of the new Voronoi cell of ``x``.
"""

from __future__ import annotations

import numba as nb
import numpy as np

#: Status codes, one per query.
OK = 0
OUTSIDE = 1  # no containing tetrahedron: outside the convex hull
ON_HULL = 2  # on (or numerically outside) a hull face
NUMERIC = 3  # inverted new tetrahedron, cell volume <= 0 or coordinate < -negtol
OVERFLOW = 4  # the row did not fit in its chunk's output region
LOST = 5  # the walk did not find a non-flat containing tetrahedron

WALK = -2  # ``start`` value asking the kernel to locate the query itself

# Local vertex indices of the face opposite local vertex j, in increasing order.
_FACE = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]], dtype=np.int64)


@nb.njit(cache=True, inline="always", error_model="numpy")
def _unit_row(qi, v, at, room, buf_idx, buf_val, out_cnt):
    # Lagrange property: a query on a site gets that site alone.
    out_cnt[qi] = 1
    if room < 1:
        return OVERFLOW
    buf_idx[at] = v
    buf_val[at] = 1.0
    return OK


@nb.njit(cache=True, error_model="numpy")
def _locate(x0, x1, x2, t, pts, verts, neigh, fsgn, flat, maxsteps):
    """Visibility walk from tetrahedron t to one that contains x (closed).

    Crosses a face when x is strictly on its far side (``fsgn`` says which side is
    inside, also for flat tetrahedra), testing the faces in an order that rotates
    with the step count so that rounding on near-degenerate faces cannot trap it in
    a fixed cycle; ``maxsteps`` bounds it anyway. Returns the tetrahedron, -1 when x
    leaves through a hull face (outside the hull), or WALK when it gives up or stops
    on a flat tetrahedron (whose circumsphere is undefined, so it cannot seed the
    conflict region); the caller then asks Qhull.
    """
    for step in range(maxsteps):
        moved = False
        for jj in range(4):
            j = (jj + step) & 3
            ia = verts[t, _FACE[j, 0]]
            ib = verts[t, _FACE[j, 1]]
            ic = verts[t, _FACE[j, 2]]
            a0 = pts[ia, 0] - x0
            a1 = pts[ia, 1] - x1
            a2 = pts[ia, 2] - x2
            b0 = pts[ib, 0] - x0
            b1 = pts[ib, 1] - x1
            b2 = pts[ib, 2] - x2
            c0 = pts[ic, 0] - x0
            c1 = pts[ic, 1] - x1
            c2 = pts[ic, 2] - x2
            det = a0 * (b1 * c2 - b2 * c1) + a1 * (b2 * c0 - b0 * c2) + a2 * (b0 * c1 - b1 * c0)
            if det * fsgn[t, j] < 0.0:
                u = neigh[t, j]
                if u < 0:
                    return -1
                t = u
                moved = True
                break
        if not moved:
            return WALK if flat[t] else t
    return WALK


@nb.njit(cache=True, error_model="numpy")
def _one_query(
    qi,
    x0,
    x1,
    x2,
    t0,
    pts,
    verts,
    neigh,
    cc,
    r2,
    flat,
    fsgn,
    tau,
    fc,
    fn,
    fa,
    snap2,
    dtol,
    negtol,
    keep_zeros,
    mark,
    seen,
    acc,
    stack,
    nbr,
    at,
    room,
    buf_idx,
    buf_val,
    out_cnt,
):
    out_cnt[qi] = 0
    if t0 < 0:
        return OUTSIDE
    for k in range(4):
        v = verts[t0, k]
        d0 = pts[v, 0] - x0
        d1 = pts[v, 1] - x1
        d2 = pts[v, 2] - x2
        if d0 * d0 + d1 * d1 + d2 * d2 <= snap2:
            return _unit_row(qi, v, at, room, buf_idx, buf_val, out_cnt)
    # Per-query stamps avoid clearing the work arrays between queries.
    cst = 2 * qi + 1
    nst = 2 * qi + 2
    mark[t0] = cst
    stack[0] = t0
    sp = 1
    nn = 0
    while sp > 0:
        sp -= 1
        t = stack[sp]
        for k in range(4):
            v = verts[t, k]
            if seen[v] != qi:
                seen[v] = qi
                acc[v] = 0.0
                nbr[nn] = v
                nn += 1
            acc[v] += tau[t, k]
        for j in range(4):
            u = neigh[t, j]
            if u >= 0:
                mu = mark[u]
                if mu == cst:
                    continue
                if mu != nst:
                    if flat[u]:
                        conflict = True
                    else:
                        e0 = x0 - cc[u, 0]
                        e1 = x1 - cc[u, 1]
                        e2 = x2 - cc[u, 2]
                        # r2 holds R^2 (1 - TIE): ties are consistently outside.
                        conflict = e0 * e0 + e1 * e1 + e2 * e2 < r2[u]
                    if conflict:
                        mark[u] = cst
                        stack[sp] = u
                        sp += 1
                        continue
                    mark[u] = nst
            # Face j of t is on the cavity boundary: new tetrahedron (x, a, b, c).
            ia = verts[t, _FACE[j, 0]]
            ib = verts[t, _FACE[j, 1]]
            ic = verts[t, _FACE[j, 2]]
            a0 = pts[ia, 0] - x0
            a1 = pts[ia, 1] - x1
            a2 = pts[ia, 2] - x2
            b0 = pts[ib, 0] - x0
            b1 = pts[ib, 1] - x1
            b2 = pts[ib, 2] - x2
            c0 = pts[ic, 0] - x0
            c1 = pts[ic, 1] - x1
            c2 = pts[ic, 2] - x2
            aa = a0 * a0 + a1 * a1 + a2 * a2
            bb = b0 * b0 + b1 * b1 + b2 * b2
            cq = c0 * c0 + c1 * c1 + c2 * c2
            if aa <= snap2:
                return _unit_row(qi, ia, at, room, buf_idx, buf_val, out_cnt)
            if bb <= snap2:
                return _unit_row(qi, ib, at, room, buf_idx, buf_val, out_cnt)
            if cq <= snap2:
                return _unit_row(qi, ic, at, room, buf_idx, buf_val, out_cnt)
            # N_ab = A x B, N_bc = B x C, N_ca = C x A.
            nab0 = a1 * b2 - a2 * b1
            nab1 = a2 * b0 - a0 * b2
            nab2 = a0 * b1 - a1 * b0
            nbc0 = b1 * c2 - b2 * c1
            nbc1 = b2 * c0 - b0 * c2
            nbc2 = b0 * c1 - b1 * c0
            nca0 = c1 * a2 - c2 * a1
            nca1 = c2 * a0 - c0 * a2
            nca2 = c0 * a1 - c1 * a0
            det = a0 * nbc0 + a1 * nbc1 + a2 * nbc2
            if det * det <= dtol * dtol * (aa * bb * cq):
                if u < 0:
                    return ON_HULL
                # x is co-spherical with a flat configuration: the new tetrahedron
                # is flat and its circumcentric dual volumes are zero.
                continue
            if det * fsgn[t, j] < 0.0:
                return ON_HULL if u < 0 else NUMERIC
            sigma = 1.0 if det > 0.0 else -1.0
            # Circumcentre of (0, A, B, C).
            inv2d = 0.5 / det
            q0 = (aa * nbc0 + bb * nca0 + cq * nab0) * inv2d
            q1 = (aa * nbc1 + bb * nca1 + cq * nab1) * inv2d
            q2 = (aa * nbc2 + bb * nca2 + cq * nab2) * inv2d
            # Old face (a, b, c): pyramid from the new circumcentre over each
            # vertex's dual area; the stored normal is (B-A) x (C-A), whose side
            # is opposite to x when det > 0.
            h0 = (
                -sigma
                * (
                    (x0 + q0 - fc[t, j, 0]) * fn[t, j, 0]
                    + (x1 + q1 - fc[t, j, 1]) * fn[t, j, 1]
                    + (x2 + q2 - fc[t, j, 2]) * fn[t, j, 2]
                )
                / 3.0
            )
            acc[ia] -= fa[t, j, 0] * h0
            acc[ib] -= fa[t, j, 1] * h0
            acc[ic] -= fa[t, j, 2] * h0
            # Faces through x: (x, a, b), (x, b, c), (x, c, a). For face (0, P, Q)
            # with N = P x Q, the dual area of P is (|Q|^2 (|P|^2 + g) - 2 g^2) / (8|N|),
            # g = P.Q, and the height of the circumcentre is sigma q.N / |N|.
            g = a0 * b0 + a1 * b1 + a2 * b2
            s = (
                sigma
                * (q0 * nab0 + q1 * nab1 + q2 * nab2)
                / (24.0 * (nab0 * nab0 + nab1 * nab1 + nab2 * nab2))
            )
            acc[ia] -= s * (bb * (aa + g) - 2.0 * g * g)
            acc[ib] -= s * (aa * (bb + g) - 2.0 * g * g)
            g = b0 * c0 + b1 * c1 + b2 * c2
            s = (
                sigma
                * (q0 * nbc0 + q1 * nbc1 + q2 * nbc2)
                / (24.0 * (nbc0 * nbc0 + nbc1 * nbc1 + nbc2 * nbc2))
            )
            acc[ib] -= s * (cq * (bb + g) - 2.0 * g * g)
            acc[ic] -= s * (bb * (cq + g) - 2.0 * g * g)
            g = c0 * a0 + c1 * a1 + c2 * a2
            s = (
                sigma
                * (q0 * nca0 + q1 * nca1 + q2 * nca2)
                / (24.0 * (nca0 * nca0 + nca1 * nca1 + nca2 * nca2))
            )
            acc[ic] -= s * (aa * (cq + g) - 2.0 * g * g)
            acc[ia] -= s * (cq * (aa + g) - 2.0 * g * g)
    total = 0.0
    for k in range(nn):
        total += acc[nbr[k]]
    if not total > 0.0:
        return NUMERIC
    inv = 1.0 / total
    # Clamp rounding noise below zero (or fail), renormalise, drop zeros if asked.
    clamped = False
    kept = 0
    for k in range(nn):
        v = nbr[k]
        w = acc[v] * inv
        if w < 0.0:
            if w < -negtol:
                return NUMERIC
            w = 0.0
            clamped = True
        acc[v] = w
        if w > 0.0 or keep_zeros:
            nbr[kept] = v
            kept += 1
    if clamped:
        total = 0.0
        for k in range(kept):
            total += acc[nbr[k]]
        inv = 1.0 / total
        for k in range(kept):
            acc[nbr[k]] *= inv
    out_cnt[qi] = kept
    if kept > room:
        return OVERFLOW
    # Insertion sort: rows come out with sorted column indices (canonical CSR).
    for k in range(1, kept):
        v = nbr[k]
        p = k - 1
        while p >= 0 and nbr[p] > v:
            nbr[p + 1] = nbr[p]
            p -= 1
        nbr[p + 1] = v
    for k in range(kept):
        v = nbr[k]
        buf_idx[at + k] = v
        buf_val[at + k] = acc[v]
    return OK


@nb.njit(cache=True, parallel=True, error_model="numpy")
def sibson_rows(
    X,
    start,
    home,
    pts,
    verts,
    neigh,
    cc,
    r2,
    flat,
    fsgn,
    tau,
    fc,
    fn,
    fa,
    snap2,
    dtol,
    negtol,
    keep_zeros,
    chunk,
    cap,
    maxsteps,
    buf_idx,
    buf_val,
    pos,
    cnt,
    status,
):
    """Compute every query's row into a per-chunk region of ``buf_idx/buf_val``.

    Chunk ``c`` (queries ``c*chunk ...``, one parallel work item with its own work
    arrays) owns ``buf[c*chunk*cap : (c+1)*chunk*cap]`` and appends its rows there:
    row ``q`` is ``buf[pos[q] : pos[q] + cnt[q]]``. A row that no longer fits gets
    status OVERFLOW (and its length in ``cnt``) for a second pass with more room.
    ``start[q]`` is a tetrahedron containing query q, -1 for outside the hull, or
    WALK: then the kernel walks there from the previous query's tetrahedron (mesh
    vertices come in spatially coherent order, so walks are short), or from ``home[q]``
    when the previous query had another home: several triangulations stacked in one set
    of tables are disjoint, and ``home`` names a tetrahedron of each query's own.
    """
    n = X.shape[0]
    m = pts.shape[0]
    nt = verts.shape[0]
    nchunks = (n + chunk - 1) // chunk
    for ch in nb.prange(nchunks):
        lo = ch * chunk
        hi = min(n, lo + chunk)
        end = hi * cap
        at = lo * cap
        mark = np.zeros(nt, np.int64)
        seen = np.full(m, -1, np.int64)
        acc = np.zeros(m)
        stack = np.empty(nt, np.int64)
        nbr = np.empty(m, np.int64)
        prev = home[lo] if lo < hi else 0
        prev_home = home[lo] if lo < hi else 0
        for qi in range(lo, hi):
            t0 = start[qi]
            if home[qi] != prev_home:
                prev = home[qi]
                prev_home = home[qi]
            if t0 == WALK:
                t0 = _locate(
                    X[qi, 0], X[qi, 1], X[qi, 2], prev, pts, verts, neigh, fsgn, flat, maxsteps
                )
                if t0 == WALK:
                    status[qi] = LOST
                    cnt[qi] = 0
                    pos[qi] = at
                    continue
                if t0 >= 0:
                    prev = t0
            st = _one_query(
                qi,
                X[qi, 0],
                X[qi, 1],
                X[qi, 2],
                t0,
                pts,
                verts,
                neigh,
                cc,
                r2,
                flat,
                fsgn,
                tau,
                fc,
                fn,
                fa,
                snap2,
                dtol,
                negtol,
                keep_zeros,
                mark,
                seen,
                acc,
                stack,
                nbr,
                at,
                end - at,
                buf_idx,
                buf_val,
                cnt,
            )
            status[qi] = st
            pos[qi] = at
            if st == OK:
                at += cnt[qi]


@nb.njit(cache=True, error_model="numpy")
def compact_rows(rows, pos, cnt, buf_idx, buf_val, indptr, indices, data):
    """Copy row ``rows[k]`` from ``buf[pos[k] : pos[k] + cnt[k]]`` to its CSR slot.

    Serial: a copy bound by memory, whose cost is then proportional to the entries it
    moves; a parallel loop paid the wake-up of its thread pool on every call."""
    for k in range(rows.shape[0]):
        dst = indptr[rows[k]]
        src = pos[k]
        for i in range(cnt[k]):
            indices[dst + i] = buf_idx[src + i]
            data[dst + i] = buf_val[src + i]
