"""The rig equals the rig of commit 045ea5d to 1e-12 (issue 12: a faster build, the same rig).

``tests/data/rig_reference.npz`` holds what the implementation of 045ea5d (``build_rig``
of 268 lines with ``_exclude_masked``, before the split into named steps) precomputed for
a few models and options: the skin operator ``W``, the tongue operator, the Sibson sites,
the per-point extents and the feature-point row error. Together with the kinematics
(not the rig's code) they determine every vertex motion. The rig's cache is disabled
here so that each case is built from scratch.

Regenerating the fixture would defeat it; it was written once by ``write_reference``
below (``python tests/unit/test_rig_reference.py``) before any change to the rig. It was
rewritten once since, when the generated faces' tongue moved (issue 14.7), by the same
script run on an export of commit c17b405 (whose rig equalled 045ea5d's to 1e-12) with the
new datasets, with the cache off: only the tongue part of the datasets changed, and the new
fixture differs from the old by at most 1.5e-13 (last bits).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # slit_face when run as a script

from slit_face import slit_face  # noqa: E402

from workbench.animation.rig import build_rig  # noqa: E402

REFERENCE = HERE.parent / "data" / "rig_reference.npz"

#: name -> (model factory, build_rig keywords).
CASES = {
    "generic-a": ("generic-a", {}),
    "generic-b": ("generic-b", {}),
    "slit": ("slit", {}),
    "slit-hops": ("slit", {"metric": "hops"}),
    "slit-cut": ("slit", {"border": "cut"}),
    "slit-closed": ("slit-closed", {}),
}


def _model(kind: str):
    if kind == "slit":
        return slit_face(3.0, "alt", name="reference")
    if kind == "slit-closed":
        return slit_face(3.0, "/", gap=0.0, name="closed")
    from workbench.datasets import resolve_model

    return resolve_model(kind)


def _arrays(name: str, rig) -> dict[str, np.ndarray]:
    W = sp.csr_matrix(rig.W)
    out = {f"{name}/W_data": W.data, f"{name}/W_indices": W.indices,
           f"{name}/W_indptr": W.indptr, f"{name}/W_shape": np.array(W.shape),
           f"{name}/sites": rig.sites, f"{name}/row_error": np.array(rig.row_error),
           f"{name}/extent_ids": np.array(sorted(rig.extents)),
           f"{name}/extents": np.array([rig.extents[k] for k in sorted(rig.extents)]),
           f"{name}/depth_margin": np.array([rig.depth, rig.margin])}
    if rig.tongue is not None:
        T = sp.csr_matrix(rig.tongue[1])
        out |= {f"{name}/T_name": np.array(rig.tongue[0]), f"{name}/T_data": T.data,
                f"{name}/T_indices": T.indices, f"{name}/T_indptr": T.indptr,
                f"{name}/T_shape": np.array(T.shape)}
    return out


def write_reference(path: Path = REFERENCE) -> None:
    """Build every case with the current implementation and save it (compressed)."""
    arrays: dict[str, np.ndarray] = {}
    for name, (kind, kw) in CASES.items():
        arrays |= _arrays(name, build_rig(_model(kind), **kw))
    np.savez_compressed(path, **arrays)


def _csr(ref, name: str, key: str) -> sp.csr_matrix:
    return sp.csr_matrix((ref[f"{name}/{key}_data"], ref[f"{name}/{key}_indices"],
                          ref[f"{name}/{key}_indptr"]), shape=tuple(ref[f"{name}/{key}_shape"]))


@pytest.fixture(scope="module")
def reference():
    with np.load(REFERENCE) as ref:
        yield dict(ref)


@pytest.mark.parametrize("name", list(CASES))
def test_same_rig_as_before_to_1e_12(name, reference, monkeypatch):
    monkeypatch.setenv("FACEWB_CACHE", "off")
    kind, kw = CASES[name]
    if kind.startswith("generic"):
        pytest.importorskip("facewb_datasets")
    rig = build_rig(_model(kind), **kw)
    W = _csr(reference, name, "W")
    assert rig.W.shape == W.shape
    assert abs(rig.W - W).max() <= 1e-12
    # The same pattern too: a weight of 1e-13 where there was none would still widen a region.
    assert (abs(rig.W) > 0).nnz == (abs(W) > 0).nnz == (abs(rig.W) + abs(W) > 0).nnz
    np.testing.assert_allclose(rig.sites, reference[f"{name}/sites"], rtol=0, atol=1e-12)
    assert rig.row_error == pytest.approx(float(reference[f"{name}/row_error"]), abs=1e-12)
    ids = [str(k) for k in reference[f"{name}/extent_ids"]]
    assert sorted(rig.extents) == ids
    np.testing.assert_allclose([rig.extents[k] for k in ids], reference[f"{name}/extents"],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose([rig.depth, rig.margin], reference[f"{name}/depth_margin"],
                               rtol=1e-15)
    if f"{name}/T_data" in reference:
        assert rig.tongue is not None and rig.tongue[0] == str(reference[f"{name}/T_name"])
        T = _csr(reference, name, "T")
        assert rig.tongue[1].shape == T.shape and abs(rig.tongue[1] - T).max() <= 1e-12
    else:
        assert rig.tongue is None


if __name__ == "__main__":
    write_reference()
