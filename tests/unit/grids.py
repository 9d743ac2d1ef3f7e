"""Grid meshes shared by the topology and clean-up tests (imported by bare name:
pytest puts this folder on ``sys.path``)."""

from __future__ import annotations

import numpy as np


def grid(nx: int, ny: int, skip: set[tuple[int, int]] = frozenset()):
    """(ny-1) x (nx-1) quads in the xy-plane split into counter-clockwise triangles.

    ``skip`` holds (row, col) quads left out. Vertex (row i, col j) is ``i * nx + j``.
    """
    xs, ys = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    V = np.c_[xs.ravel(), ys.ravel(), np.zeros(xs.size)]
    F = []
    for i in range(ny - 1):
        for j in range(nx - 1):
            if (i, j) in skip:
                continue
            a, b, c, d = i * nx + j, i * nx + j + 1, (i + 1) * nx + j + 1, (i + 1) * nx + j
            F += [[a, b, c], [a, c, d]]
    return V, np.array(F, dtype=np.int64).reshape(-1, 3)


def face_grid(nx: int = 25, ny: int = 29, spacing: float = 5.0, gap: float = 0.0):
    """A face-like mask: a bulging grid with two eye holes and a slit mouth.

    The mouth is a slit along one row of vertices: its inner vertices are
    doubled, the faces below the slit using the copies, which sit ``gap``
    model units below the originals (0: coincident lips). Returns
    ``(V, F, info)``; ``info`` gives the vertices of each opening, their loop
    lengths and feature-point vertices (eyelids 3.x, lips 8.x, chin 2.1 on
    the outer border, nose 9.3 inside).
    """
    skip = set()
    eye_rows = range(17, 20)  # quads
    eyes = {"left": range(15, 20), "right": range(nx - 1 - 20, nx - 1 - 15)}
    for cols in eyes.values():
        skip |= {(i, j) for i in eye_rows for j in cols}
    V, F = grid(nx, ny, skip)
    V[:, 0] = (V[:, 0] - (nx - 1) / 2) * spacing
    V[:, 1] = (V[:, 1] - (ny - 1) / 2) * spacing
    V[:, 2] = 60.0 - 0.004 * V[:, 0] ** 2 - 0.002 * V[:, 1] ** 2
    vid = lambda i, j: i * nx + j  # noqa: E731
    # slit mouth on row 7 between columns ja and jb
    im, ja, jb = 7, 7, nx - 1 - 7
    inner = [vid(im, j) for j in range(ja + 1, jb)]
    copies = np.arange(len(V), len(V) + len(inner))
    V = np.vstack([V, V[inner] - [0.0, gap, 0.0]])
    remap = dict(zip(inner, copies.tolist(), strict=True))
    # faces of the quads just below the slit (rows im-1..im) use the copies
    rows = np.arange(len(F)) // 2
    qi, qj = np.divmod(np.arange((ny - 1) * (nx - 1)), nx - 1)
    kept = [(i, j) for i, j in zip(qi, qj, strict=True) if (i, j) not in skip]
    below = np.array([kept[r][0] == im - 1 and ja <= kept[r][1] < jb for r in rows])
    for f in np.flatnonzero(below):
        F[f] = [remap.get(int(v), int(v)) for v in F[f]]
    eye_loop = lambda cols: sorted(  # noqa: E731
        {vid(i, j) for i in (eye_rows[0], eye_rows[-1] + 1) for j in range(cols[0], cols[-1] + 2)}
        | {vid(i, j) for j in (cols[0], cols[-1] + 1)
           for i in range(eye_rows[0], eye_rows[-1] + 2)}
    )
    mouth = sorted([vid(im, j) for j in range(ja, jb + 1)] + copies.tolist())
    left, right = eyes["left"], eyes["right"]
    mid_l = (left[0] + left[-1] + 1) // 2
    mid_r = (right[0] + right[-1] + 1) // 2
    mid_m = (ja + jb) // 2
    fps = {
        "3.1": vid(eye_rows[-1] + 1, mid_l),  # top left eyelid
        "3.3": vid(eye_rows[0], mid_l),  # bottom left eyelid
        "3.7": vid(eye_rows[0] + 1, left[-1] + 1),  # left eye outer corner
        "3.11": vid(eye_rows[0] + 1, left[0]),  # left eye inner corner
        "3.2": vid(eye_rows[-1] + 1, mid_r),
        "3.4": vid(eye_rows[0], mid_r),
        "3.8": vid(eye_rows[0] + 1, right[0]),
        "3.12": vid(eye_rows[0] + 1, right[-1] + 1),
        "8.1": vid(im, mid_m),  # upper lip middle
        "8.2": int(remap[vid(im, mid_m)]),  # lower lip middle (the copy)
        "8.3": vid(im, jb),  # left mouth corner (+x)
        "8.4": vid(im, ja),
        "2.1": vid(0, nx // 2),  # chin, on the outer border
        "9.3": vid(12, nx // 2),  # nose tip, inside the surface
    }
    # drop the grid vertices inside the eye holes
    used = np.zeros(len(V), bool)
    used[F.ravel()] = True
    new = np.cumsum(used) - 1
    V, F = V[used], new[F]
    fps = {k: int(new[v]) for k, v in fps.items()}
    renum = lambda vs: sorted(new[vs].tolist())  # noqa: E731
    info = {
        "openings": {
            "left_eye": renum(eye_loop(left)),
            "right_eye": renum(eye_loop(right)),
            "mouth": renum(mouth),
        },
        "loop_lengths": {
            "outer": 2 * (nx - 1 + ny - 1),
            "left_eye": 2 * (len(left) + len(eye_rows)),
            "right_eye": 2 * (len(right) + len(eye_rows)),
            "mouth": 2 * (jb - ja),
        },
        "fps": fps,
        "shape": (nx, ny),
    }
    return V, F, info
