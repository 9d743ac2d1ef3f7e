"""The skin beside the mouth corners (issue 5): no folds when a corner moves.

- ``influence.exclude_masked_sites`` against a brute-force oracle: the Sibson coordinates
  recomputed without the masked sites are the mean, over a threshold ``t`` uniform in
  [0, 1], of the diagram without the sites whose border factor is below ``t`` (the
  oracle samples ``t`` and recomputes each diagram from scratch), and they are
  continuous in the factors (a factor of 1e-9 gives what 0 gives: leaving only the
  sites masked to zero made them jump there);
- on generic-a and generic-b: the left mouth corner raised and stretched (FAPs 12/59 at
  300 MNS, 6/53 at 150 MW; each alone; both at half), the library's joy and viseme ou
  turn over at most the stated number of skin triangles (before: 21, 9, 9, 4, 20 and 5
  on generic-b), and so do Xface joy and anger at frame 75 (before: 14 and 13).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from workbench.animation import influence as rigmod
from workbench.animation.fap import frame_from_values
from workbench.animation.rig import build_rig
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates
from workbench.geometry.topology import flipped_faces_against
from workbench.mpeg4 import library

# -- the exclusion against a brute-force oracle ----------------------------------------


def exclusion_case(seed: int, factors_on_grid: bool = True):
    """Random sites in a cube plus a cage, queries inside, random border factors.

    The first ``k`` sites move; each (query, moving site) pair gets a factor of 0, 1 or
    one in between (multiples of 1/8 when ``factors_on_grid``, so that the oracle's
    midpoint samples of the threshold are exact).
    """
    rng = np.random.default_rng(seed)
    inner = rng.uniform(-1.0, 1.0, size=(12, 3))
    V = rng.uniform(-0.6, 0.6, size=(40, 3))
    sites = np.vstack([inner, enclosing_cage(np.vstack([inner, V]), margin=0.25)])
    S = sp.csc_matrix(sibson_coordinates(sites, V))
    k = 8
    site_moves = np.zeros(k, dtype=bool)
    site_moves[:6] = True  # sites 6 and 7 are fixed points
    choice = rng.integers(0, 3, size=(len(V), k))
    middle = (rng.integers(1, 8, size=(len(V), k)) / 8.0 if factors_on_grid
              else rng.uniform(0.01, 0.99, size=(len(V), k)))
    f = np.where(choice == 0, 0.0, np.where(choice == 1, 1.0, middle))
    f[:, ~site_moves] = 1.0
    dense = S.toarray()
    # outside its natural-neighbour region (S = 0) a site's factor is 0
    f[dense[:, :k] == 0] = 0.0
    masked_rows, masked = [], []
    for s in range(k):
        rows = np.flatnonzero((dense[:, s] > 0) & (f[:, s] > 0))
        masked_rows.append(rows)
        masked.append(dense[rows, s] * f[rows, s])
    return sites, V, S, dense, f, site_moves, masked_rows, masked


def oracle(sites, V, dense, f, site_moves, samples: int = 16):
    """(blended, done, pool) by sampling the threshold (midpoints of ``samples`` equal
    intervals: exact for factors on multiples of 2 / samples) and computing the diagram
    of each sample's site set from scratch."""
    k = len(site_moves)
    lost = (dense[:, :k] * (1.0 - f) * site_moves).sum(axis=1)
    lo, hi = rigmod.EXCLUDE_SHARE
    a = (1.0 - rigmod.EXCLUDE_KEEP) * rigmod.smoothstep((lost - lo) / (hi - lo))
    big = dense[:, :k] >= rigmod.EXCLUDE_MIN
    pool = [s for s in range(k) if site_moves[s] and ((f[:, s] == 0) & big[:, s]).any()]
    mean = np.zeros_like(dense)
    diagrams: dict[frozenset, np.ndarray] = {}  # site set left out -> coordinates of all V
    for i in np.flatnonzero(a > 0):
        for t in (np.arange(samples) + 0.5) / samples:
            gone = frozenset(s for s in pool if f[i, s] < t)
            if gone not in diagrams:
                keep = np.array([j for j in range(len(sites)) if j not in gone])
                full = np.zeros((len(V), len(sites)))
                full[:, keep] = sibson_coordinates(sites[keep], V).toarray()
                diagrams[gone] = full
            mean[i] += diagrams[gone][i] / samples
    mean[dense == 0] = 0.0  # the natural-neighbour region of the full diagram
    part = a[:, None] * mean
    blended = (1.0 - a)[:, None] * dense
    done = np.zeros_like(dense)
    for j in range(len(sites)):
        if j in pool:
            done[:, j] = part[:, j]
        else:
            blended[:, j] += part[:, j]
    return blended, done, pool


def exclude(S, f, site_moves, sites, V):
    """``exclude_masked_sites`` with the factors given as a dense (n, k) array; the
    results as dense (n, M) arrays."""
    col = np.repeat(np.arange(S.shape[1]), np.diff(S.indptr))
    factors = np.ones(S.nnz)
    fp = col < f.shape[1]
    factors[fp] = f[S.indices[fp], col[fp]]
    b, d = rigmod.exclude_masked_sites(S, factors, site_moves, sites, V)
    return tuple(sp.csc_matrix((x, S.indices, S.indptr), shape=S.shape).toarray()
                 for x in (b, d))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exclusion_is_the_mean_over_a_uniform_threshold(seed):
    sites, V, S, dense, f, site_moves, rows, w = exclusion_case(seed)
    want_b, want_d, pool = oracle(sites, V, dense, f, site_moves)
    assert pool, "the case must exclude something"
    assert (want_d > 0).any()
    got_b, got_d = exclude(S, f, site_moves, sites, V)
    np.testing.assert_allclose(got_b, want_b, atol=1e-12)
    np.testing.assert_allclose(got_d, want_d, atol=1e-12)


@pytest.mark.parametrize("seed", [3, 4])
@pytest.mark.parametrize("end", [0.0, 1.0])
def test_exclusion_is_continuous_in_the_factors(seed, end):
    """A factor moved to 1e-9 away from 0 (or 1) changes the coordinates by O(1e-9):
    the diagram with and without the site blend continuously (leaving only the sites
    masked to exactly zero jumped by the site's whole share of the other diagram)."""
    sites, V, S, dense, f, site_moves, _, _ = exclusion_case(seed, factors_on_grid=False)
    f = f.copy()
    # One pair that decides: moving site 0 (in the pool: masked to zero wherever it
    # holds a real share) at a vertex where it holds one and other moving sites hold
    # enough, masked to zero, for the exclusion to act fully.
    s = 0
    f[:, s] = np.where(dense[:, s] >= rigmod.EXCLUDE_MIN, 0.0, f[:, s])
    i = int(np.argmax(np.minimum(dense[:, s], dense[:, 1:6].sum(axis=1))))
    f[i, 1:6] = 0.0
    assert dense[i, s] > 0.05 and dense[i, 1:6].sum() > rigmod.EXCLUDE_SHARE[1]
    results = []
    for value in (end, end + (1e-9 if end == 0.0 else -1e-9)):
        g = f.copy()
        g[i, s] = value
        b, d = exclude(S, g, site_moves, sites, V)
        # the weights the rig goes on with: blended masked by the factor, plus done
        results.append(b * np.pad(g, ((0, 0), (0, len(sites) - g.shape[1])),
                                  constant_values=1.0) + d)
    assert np.abs(results[0] - results[1]).max() < 1e-7


# -- the mouth corners on the generic faces --------------------------------------------

#: Frames (FAPU) and the flipped skin triangles allowed on (generic-a, generic-b).
#: Before the exclusion followed the factors continuously: generic-a 0, 1, 0, 0, 0, 0;
#: generic-b 21, 9, 9, 4, 20, 5.
CORNER_FRAMES = {
    "raise and stretch": ({12: 300, 59: 300, 6: 150, 53: 150}, (0, 2)),
    "raise": ({12: 300, 59: 300}, (0, 0)),
    "stretch": ({6: 150, 53: 150}, (0, 0)),
    "half": ({12: 150, 59: 150, 6: 75, 53: 75}, (0, 0)),
    "joy": (library.expression_faps("joy"), (0, 0)),
    "ou": (library.viseme_faps("ou"), (0, 2)),
}


@pytest.fixture(scope="module")
def generic():
    from workbench.datasets import resolve_model

    return [build_rig(resolve_model(n)) for n in ("generic-a", "generic-b")]


def flipped(rig, values) -> int:
    skin = rig.model.skin
    posed = rig.pose(values, head=False, untangle=False)[skin.name]  # the rig's own
    return len(flipped_faces_against(skin.vertices, posed, skin.faces))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CORNER_FRAMES))
def test_moving_a_mouth_corner_folds_no_skin(generic, name):
    """At most 2 flipped triangles on generic-b (raise and stretch: 10 mm beside the
    corner, where its weight meets the cheek's; ou: the inner upper lip between 2.6
    and the corner pulled 6.7 mm inward), none on generic-a."""
    values, allowed = CORNER_FRAMES[name]
    for rig, most in zip(generic, allowed, strict=True):
        frame = frame_from_values(values)
        # the frame does move the corners
        v = rig.model.feature_point("8.3").vertex
        moved = rig.pose(frame, head=False, untangle=False)["skin"][v] - rig.model.skin.vertices[v]
        assert np.linalg.norm(moved) > 1.0, rig.model.name
        assert flipped(rig, frame) <= most, (rig.model.name, name, flipped(rig, frame))


@pytest.mark.slow
@pytest.mark.parametrize("clip", ["joy.fap", "anger.fap"])
def test_xface_joy_and_anger_fold_no_skin(third_party, generic, clip):
    """Xface joy / anger at frame 75 (corners raised 150 MNS and drawn back, lower lip
    lowered 327 MNS): no skin triangle turns over on generic-a and generic-b (14 and 13
    on generic-b before)."""
    from workbench.animation.fapfile import read_fap

    values = read_fap(third_party("xface", clip)).values_held()[75]
    for rig in generic:
        assert flipped(rig, values) == 0, (rig.model.name, clip, flipped(rig, values))
