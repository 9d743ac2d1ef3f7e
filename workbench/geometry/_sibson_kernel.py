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
def _locate(x0, x1, x2, t, pts, verts, neigh, geo, fsgn, flat, maxsteps):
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
            return WALK if flat[geo[t]] else t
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
    geo,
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
    reach,
):
    out_cnt[qi] = 0
    reach[qi] = 0.0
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
    far = 0.0  # largest squared circumradius of a new tetrahedron
    while sp > 0:
        sp -= 1
        t = stack[sp]
        gt = geo[t]
        for k in range(4):
            v = verts[t, k]
            if seen[v] != qi:
                seen[v] = qi
                acc[v] = 0.0
                nbr[nn] = v
                nn += 1
            acc[v] += tau[gt, k]
        for j in range(4):
            u = neigh[t, j]
            if u >= 0:
                mu = mark[u]
                if mu == cst:
                    continue
                if mu != nst:
                    gu = geo[u]
                    if flat[gu]:
                        conflict = True
                    else:
                        e0 = x0 - cc[gu, 0]
                        e1 = x1 - cc[gu, 1]
                        e2 = x2 - cc[gu, 2]
                        # r2 holds R^2 (1 - TIE): ties are consistently outside.
                        conflict = e0 * e0 + e1 * e1 + e2 * e2 < r2[gu]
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
                # is flat and its circumcentric dual volumes are zero (and its
                # circumcentre, a vertex of the cell of x, is not measured: no reach).
                far = np.inf
                continue
            if det * fsgn[t, j] < 0.0:
                return ON_HULL if u < 0 else NUMERIC
            sigma = 1.0 if det > 0.0 else -1.0
            # Circumcentre of (0, A, B, C).
            inv2d = 0.5 / det
            q0 = (aa * nbc0 + bb * nca0 + cq * nab0) * inv2d
            q1 = (aa * nbc1 + bb * nca1 + cq * nab1) * inv2d
            q2 = (aa * nbc2 + bb * nca2 + cq * nab2) * inv2d
            far = max(far, q0 * q0 + q1 * q1 + q2 * q2)
            # Old face (a, b, c): pyramid from the new circumcentre over each
            # vertex's dual area; the stored normal is (B-A) x (C-A), whose side
            # is opposite to x when det > 0.
            h0 = (
                -sigma
                * (
                    (x0 + q0 - fc[gt, j, 0]) * fn[gt, j, 0]
                    + (x1 + q1 - fc[gt, j, 1]) * fn[gt, j, 1]
                    + (x2 + q2 - fc[gt, j, 2]) * fn[gt, j, 2]
                )
                / 3.0
            )
            acc[ia] -= fa[gt, j, 0] * h0
            acc[ib] -= fa[gt, j, 1] * h0
            acc[ic] -= fa[gt, j, 2] * h0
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
    reach[qi] = np.sqrt(far)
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
    geo,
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
    reach,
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
    ``geo[t]`` is the row of tetrahedron t in the geometric tables (``cc`` ... ``fa``, and
    ``flat``): copies of one tetrahedron in stacked triangulations share one row, with
    their vertices in the same order; ``verts``, ``neigh`` and ``fsgn`` are per copy.
    ``reach[q]`` gets the largest distance from query q to a vertex of its Voronoi cell (the
    circumcentres of its new tetrahedra; ``inf`` when one of them is flat, 0 on a site):
    sites farther than twice that from q cannot change its row.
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
                    X[qi, 0], X[qi, 1], X[qi, 2], prev, pts, verts, neigh, geo, fsgn, flat,
                    maxsteps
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
                geo,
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
                reach,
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


@nb.njit(cache=True, inline="always", error_model="numpy")
def _orient(pts, a, b, c, d):
    """6 x signed volume of (a, b, c, d): det(b - a, c - a, d - a)."""
    b0 = pts[b, 0] - pts[a, 0]
    b1 = pts[b, 1] - pts[a, 1]
    b2 = pts[b, 2] - pts[a, 2]
    c0 = pts[c, 0] - pts[a, 0]
    c1 = pts[c, 1] - pts[a, 1]
    c2 = pts[c, 2] - pts[a, 2]
    d0 = pts[d, 0] - pts[a, 0]
    d1 = pts[d, 1] - pts[a, 1]
    d2 = pts[d, 2] - pts[a, 2]
    return b0 * (c1 * d2 - c2 * d1) + b1 * (c2 * d0 - c0 * d2) + b2 * (c0 * d1 - c1 * d0)


@nb.njit(cache=True, error_model="numpy")
def _sphere(pts, verts, t, cc, r2, flat, dtol, tie):
    """Circumcentre, squared radius times (1 - tie) and flatness of tetrahedron t, as
    ``sibson._tables_of`` computes them."""
    i0 = verts[t, 0]
    a0 = pts[verts[t, 1], 0] - pts[i0, 0]
    a1 = pts[verts[t, 1], 1] - pts[i0, 1]
    a2 = pts[verts[t, 1], 2] - pts[i0, 2]
    b0 = pts[verts[t, 2], 0] - pts[i0, 0]
    b1 = pts[verts[t, 2], 1] - pts[i0, 1]
    b2 = pts[verts[t, 2], 2] - pts[i0, 2]
    c0 = pts[verts[t, 3], 0] - pts[i0, 0]
    c1 = pts[verts[t, 3], 1] - pts[i0, 1]
    c2 = pts[verts[t, 3], 2] - pts[i0, 2]
    aa = a0 * a0 + a1 * a1 + a2 * a2
    bb = b0 * b0 + b1 * b1 + b2 * b2
    cq = c0 * c0 + c1 * c1 + c2 * c2
    lmax = max(aa, bb, cq,
               (b0 - a0) ** 2 + (b1 - a1) ** 2 + (b2 - a2) ** 2,
               (c0 - a0) ** 2 + (c1 - a1) ** 2 + (c2 - a2) ** 2,
               (c0 - b0) ** 2 + (c1 - b1) ** 2 + (c2 - b2) ** 2)
    lmax = np.sqrt(lmax)
    bxc0 = b1 * c2 - b2 * c1
    bxc1 = b2 * c0 - b0 * c2
    bxc2 = b0 * c1 - b1 * c0
    cxa0 = c1 * a2 - c2 * a1
    cxa1 = c2 * a0 - c0 * a2
    cxa2 = c0 * a1 - c1 * a0
    axb0 = a1 * b2 - a2 * b1
    axb1 = a2 * b0 - a0 * b2
    axb2 = a0 * b1 - a1 * b0
    det = a0 * bxc0 + a1 * bxc1 + a2 * bxc2
    if abs(det) <= dtol * lmax**3:
        flat[t] = True
        cc[t, 0] = pts[i0, 0]
        cc[t, 1] = pts[i0, 1]
        cc[t, 2] = pts[i0, 2]
        r2[t] = 0.0
        return
    flat[t] = False
    o0 = (aa * bxc0 + bb * cxa0 + cq * axb0) / (2.0 * det)
    o1 = (aa * bxc1 + bb * cxa1 + cq * axb1) / (2.0 * det)
    o2 = (aa * bxc2 + bb * cxa2 + cq * axb2) / (2.0 * det)
    cc[t, 0] = pts[i0, 0] + o0
    cc[t, 1] = pts[i0, 1] + o1
    cc[t, 2] = pts[i0, 2] + o2
    r2[t] = (o0 * o0 + o1 * o1 + o2 * o2) * (1.0 - tie)


@nb.njit(cache=True, error_model="numpy")
def _insert_into(pts, verts, neigh, cc, r2, flat, alive, mark, stack, cav, new, newj, fkey,
                 fw, fi, nt, add, dtol, tie):
    """Bowyer-Watson insertion of the points ``add`` into the Delaunay tetrahedralisation
    held in the work arrays (the first ``nt`` rows, ``alive`` marking the live ones).

    Qhull's layout: ``neigh[t, j]`` is opposite ``verts[t, j]``, -1 on the hull; every
    point of ``add`` must lie strictly inside the hull. Each point's cavity is grown from
    the tetrahedron whose circumsphere holds it deepest over the tetrahedra whose sphere
    holds it strictly (squared distance below ``R^2 (1 - tie)``: co-spherical ties stay
    outside, as in the Sibson kernel) and the flat ones reached (their circle lies on the
    sphere of the neighbour they were reached from), then replaced by the star of the
    point (new rows appended, the cavity's marked dead). Returns the new row count, or -1
    when a step could not be taken safely (no cavity, a cavity face not visible from the
    point, an unmatched face, out of room).
    """
    cap = verts.shape[0]
    nv = pts.shape[0]
    for step in range(add.shape[0]):
        v = add[step]
        stamp = mark[-1] + 1
        mark[-1] = stamp
        x0, x1, x2 = pts[v, 0], pts[v, 1], pts[v, 2]
        # Seed: the tetrahedron whose circumsphere holds v deepest (relative to its
        # radius), certainly in the cavity, which is connected.
        seed = -1
        best = 0.0
        for t in range(nt):
            if not alive[t] or flat[t]:
                continue
            e0 = x0 - cc[t, 0]
            e1 = x1 - cc[t, 1]
            e2 = x2 - cc[t, 2]
            depth = (e0 * e0 + e1 * e1 + e2 * e2) / r2[t] - 1.0
            if depth < best:
                best = depth
                seed = t
        if seed < 0:
            return -1
        mark[seed] = stamp
        stack[0] = seed
        sp = 1
        nc = 0
        while sp > 0:
            sp -= 1
            t = stack[sp]
            cav[nc] = t
            nc += 1
            for j in range(4):
                u = neigh[t, j]
                if u < 0 or mark[u] == stamp:
                    continue
                if flat[u]:
                    conflict = True
                else:
                    e0 = x0 - cc[u, 0]
                    e1 = x1 - cc[u, 1]
                    e2 = x2 - cc[u, 2]
                    conflict = e0 * e0 + e1 * e1 + e2 * e2 < r2[u]
                if conflict:
                    mark[u] = stamp
                    stack[sp] = u
                    sp += 1
        # The star of v: one new tetrahedron per cavity boundary face (vertex j -> v).
        nn = 0
        for k in range(nc):
            t = cav[k]
            for j in range(4):
                u = neigh[t, j]
                if u >= 0 and mark[u] == stamp:
                    continue
                ia = verts[t, _FACE[j, 0]]
                ib = verts[t, _FACE[j, 1]]
                ic = verts[t, _FACE[j, 2]]
                ox = _orient(pts, ia, ib, ic, v)
                # v must see the face from the cavity's side: opposite to the outer apex,
                # or on the side of the cavity tetrahedron's own vertex.
                if not flat[t]:
                    ref = _orient(pts, ia, ib, ic, verts[t, j])
                    side = ox * ref
                elif u >= 0 and not flat[u]:
                    back = 0
                    for i in range(4):
                        if neigh[u, i] == t:
                            back = i
                    ref = -_orient(pts, ia, ib, ic, verts[u, back])
                    side = ox * ref
                else:
                    return -1
                if nt >= cap:
                    return -1
                w = nt
                nt += 1
                for i in range(4):
                    verts[w, i] = verts[t, i]
                    neigh[w, i] = -1
                verts[w, j] = v
                neigh[w, j] = u
                _sphere(pts, verts, w, cc, r2, flat, dtol, tie)
                if side <= 0.0 and not flat[w]:
                    return -1
                alive[w] = True
                if u >= 0:
                    for i in range(4):
                        if neigh[u, i] == t:
                            neigh[u, i] = w
                new[nn] = w
                newj[nn] = j
                nn += 1
        for k in range(nc):
            alive[cav[k]] = False
        # Faces through v: face i (i != j) of a new tetrahedron holds v and the two face
        # vertices other than verts[w, i]; it is shared with exactly one other new one,
        # found by sorting the faces by that vertex pair.
        nf = 0
        for k in range(nn):
            w = new[k]
            for i in range(4):
                if i == newj[k]:
                    continue
                lo_v = -1
                hi_v = -1
                for i1 in range(4):
                    if i1 != i and i1 != newj[k]:
                        if lo_v < 0:
                            lo_v = verts[w, i1]
                        else:
                            hi_v = verts[w, i1]
                if lo_v > hi_v:
                    lo_v, hi_v = hi_v, lo_v
                fkey[nf] = lo_v * nv + hi_v
                fw[nf] = w
                fi[nf] = i
                nf += 1
        perm = np.argsort(fkey[:nf])
        if nf % 2:
            return -1
        for k in range(0, nf, 2):
            e1 = perm[k]
            e2 = perm[k + 1]
            if fkey[e1] != fkey[e2] or (k + 2 < nf and fkey[perm[k + 2]] == fkey[e1]):
                return -1
            neigh[fw[e1], fi[e1]] = fw[e2]
            neigh[fw[e2], fi[e2]] = fw[e1]
    return nt




@nb.njit(cache=True, error_model="numpy")
def insert_all(pts, verts0, neigh0, add_ptr, add, dtol, tie):
    """Delaunay tetrahedralisations of several supersets of a base triangulation.

    Subset g is the base (``verts0``/``neigh0``, Qhull's layout, a Delaunay
    tetrahedralisation of some of ``pts``) plus the points ``add[add_ptr[g]:add_ptr[g+1]]``,
    inserted one by one (:func:`_insert_into`). Each result is checked where it changed:
    the circumsphere of every new non-flat tetrahedron holds no apex of its neighbours
    strictly (squared distance below ``R^2 (1 - tie)``); the faces it did not touch were
    Delaunay in the base, and the cavities stopped at tetrahedra whose spheres do not hold
    the new point, so every face is then locally Delaunay and the whole is Delaunay
    (Delaunay's lemma), ties allowed as in Qhull's output.

    Returns
    -------
    verts, neigh : (T, 4) int64
        The live tetrahedra of all subsets, subset after subset, each row's vertices in
        ascending order; ``neigh`` numbers the rows of this stack (-1 on the hull).
    start : (G + 1,) int64
        Subset g is rows ``start[g]:start[g+1]`` (empty when it failed).
    ok : (G,) bool
        False where an insertion was refused or the check failed: ask Qhull for that one.
    """
    G = add_ptr.shape[0] - 1
    T0 = verts0.shape[0]
    kmax = 0
    total = 0
    for g in range(G):
        k = add_ptr[g + 1] - add_ptr[g]
        kmax = max(kmax, k)
        total += T0 + 32 * k
    cap = T0 + 128 * kmax + 64
    verts = np.empty((cap, 4), np.int64)
    neigh = np.empty((cap, 4), np.int64)
    cc = np.empty((cap, 3))
    r2 = np.empty(cap)
    flat = np.zeros(cap, np.bool_)
    alive = np.zeros(cap, np.bool_)
    mark = np.zeros(cap + 1, np.int64)
    stack = np.empty(cap, np.int64)
    cav = np.empty(cap, np.int64)
    new = np.empty(cap, np.int64)
    newj = np.empty(cap, np.int64)
    fkey = np.empty(3 * cap, np.int64)
    fw = np.empty(3 * cap, np.int64)
    fi = np.empty(3 * cap, np.int64)
    verts[:T0] = verts0
    for t in range(T0):
        _sphere(pts, verts, t, cc, r2, flat, dtol, tie)
    cc0 = cc[:T0].copy()
    r20 = r2[:T0].copy()
    flat0 = flat[:T0].copy()
    out_v = np.empty((total, 4), np.int64)
    out_n = np.empty((total, 4), np.int64)
    start = np.zeros(G + 1, np.int64)
    ok = np.zeros(G, np.bool_)
    newid = np.empty(cap, np.int64)
    order = np.empty(4, np.int64)
    at = 0
    for g in range(G):
        start[g] = at
        verts[:T0] = verts0
        neigh[:T0] = neigh0
        cc[:T0] = cc0
        r2[:T0] = r20
        flat[:T0] = flat0
        alive[:T0] = True
        nt = _insert_into(pts, verts, neigh, cc, r2, flat, alive, mark, stack, cav, new, newj,
                          fkey, fw, fi, T0, add[add_ptr[g]:add_ptr[g + 1]], dtol, tie)
        if nt < 0:
            continue
        good = True
        n_out = 0
        for t in range(nt):
            if alive[t]:
                newid[t] = n_out
                n_out += 1
            else:
                newid[t] = -1
            if not alive[t] or t < T0 or flat[t]:
                continue
            for j in range(4):
                u = neigh[t, j]
                if u < 0:
                    continue
                if not alive[u]:
                    good = False
                    break
                apex = -1
                for i in range(4):
                    if neigh[u, i] == t:
                        apex = verts[u, i]
                if apex < 0:
                    good = False
                    break
                e0 = pts[apex, 0] - cc[t, 0]
                e1 = pts[apex, 1] - cc[t, 1]
                e2 = pts[apex, 2] - cc[t, 2]
                if e0 * e0 + e1 * e1 + e2 * e2 < r2[t]:
                    good = False
                    break
        if not good or at + n_out > total:
            continue
        for t in range(nt):
            if alive[t]:
                r = at + newid[t]
                # Vertices in ascending order (neighbours along): the order
                # ``sibson._shared_tables`` gives every copy of a tetrahedron.
                for i in range(4):
                    order[i] = i
                for i in range(1, 4):
                    k = i
                    while k > 0 and verts[t, order[k - 1]] > verts[t, order[k]]:
                        order[k - 1], order[k] = order[k], order[k - 1]
                        k -= 1
                for i in range(4):
                    out_v[r, i] = verts[t, order[i]]
                    u = neigh[t, order[i]]
                    out_n[r, i] = at + newid[u] if u >= 0 else -1
        at += n_out
        ok[g] = True
    start[G] = at
    return out_v[:at], out_n[:at], start, ok


@nb.njit(cache=True, error_model="numpy")
def is_delaunay(pts, verts, neigh, dtol, tie):
    """Whether ``verts``/``neigh`` is a Delaunay tetrahedralisation, face by face.

    For every face between two tetrahedra: the neighbours agree, the two apices lie on
    opposite sides of it (unless one of the two is flat), and the apex across it is not
    strictly inside the circumsphere of a non-flat tetrahedron (squared distance below
    ``R^2 (1 - tie)``). Locally Delaunay faces everywhere make a triangulation Delaunay
    (Delaunay's lemma); co-spherical ties pass, as they do for Qhull's.
    """
    nt = verts.shape[0]
    cc = np.empty((nt, 3))
    r2 = np.empty(nt)
    flat = np.zeros(nt, np.bool_)
    for t in range(nt):
        _sphere(pts, verts, t, cc, r2, flat, dtol, tie)
    for t in range(nt):
        for j in range(4):
            u = neigh[t, j]
            if u < 0:
                continue
            back = -1
            for i in range(4):
                if neigh[u, i] == t:
                    back = i
            if back < 0:
                return False
            apex = verts[u, back]
            if not flat[t]:
                e0 = pts[apex, 0] - cc[t, 0]
                e1 = pts[apex, 1] - cc[t, 1]
                e2 = pts[apex, 2] - cc[t, 2]
                if e0 * e0 + e1 * e1 + e2 * e2 < r2[t]:
                    return False
                if not flat[u]:
                    ia = verts[t, _FACE[j, 0]]
                    ib = verts[t, _FACE[j, 1]]
                    ic = verts[t, _FACE[j, 2]]
                    own = _orient(pts, ia, ib, ic, verts[t, j])
                    if own * _orient(pts, ia, ib, ic, apex) >= 0.0:
                        return False
    return True
