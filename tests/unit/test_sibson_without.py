"""``sibson_coordinates_without`` (one pass over many site subsets) against separate
``sibson_coordinates`` calls on each subset, the oracle it must reproduce."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.geometry.cage import enclosing_cage
from workbench.geometry.sibson import sibson_coordinates, sibson_coordinates_without


def case(seed: int):
    rng = np.random.default_rng(seed)
    inner = rng.uniform(-1.0, 1.0, size=(14, 3))
    Q = rng.uniform(-0.7, 0.7, size=(60, 3))
    sites = np.vstack([inner, enclosing_cage(np.vstack([inner, Q]), margin=0.25)])
    left_out = [np.array([], int), np.array([0]), np.array([1, 2, 3]), np.array([4, 0, 9])]
    subset = rng.integers(0, len(left_out), size=len(Q))
    return sites, Q, left_out, subset


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("shared_frame", [True, False])
def test_each_row_is_the_diagram_of_its_own_subset(seed, shared_frame):
    sites, Q, left_out, subset = case(seed)
    if not shared_frame:
        # a left-out site on the bounding box: that subset gets its own normalised frame
        far = int(np.argmax(sites[:14, 0]))
        sites = sites.copy()
        sites[far, 0] = sites[14:, 0].max() + 1.0
        left_out[3] = np.array([far, 5])
    got = sibson_coordinates_without(sites, Q, left_out, subset).toarray()
    for g, gone in enumerate(left_out):
        rows = np.flatnonzero(subset == g)
        keep = np.setdiff1d(np.arange(len(sites)), gone)
        want = np.zeros((len(rows), len(sites)))
        want[:, keep] = sibson_coordinates(sites[keep], Q[rows]).toarray()
        np.testing.assert_allclose(got[rows], want, atol=1e-12)
        assert not got[np.ix_(rows, gone)].any()


def test_bad_subsets_are_refused():
    sites, Q, left_out, subset = case(2)
    with pytest.raises(WorkbenchError, match="subset"):
        sibson_coordinates_without(sites, Q, left_out, subset[:-1])
    with pytest.raises(WorkbenchError, match="subset"):
        sibson_coordinates_without(sites, Q, left_out, np.full(len(Q), 9))
    assert sibson_coordinates_without(sites, Q[:0], left_out, subset[:0]).shape == (0, len(sites))
