"""The rig cache (:mod:`workbench.animation.rigcache`): a reopened model gets the rig it had,
a changed model or option gets a new one, a damaged entry is rebuilt, never trusted."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from slit_face import slit_face

from workbench.animation import rigcache
from workbench.animation.rig import build_rig


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("FACEWB_CACHE_DIR", str(tmp_path))
    monkeypatch.setenv("FACEWB_CACHE", "on")
    return tmp_path


@pytest.fixture(scope="module")
def model():
    return slit_face(4.0, "alt", name="cached")


def same(a, b) -> None:
    assert (a.W != b.W).nnz == 0 and a.W.shape == b.W.shape
    np.testing.assert_array_equal(a.sites, b.sites)
    assert dict(a.extents) == dict(b.extents) and a.notes == b.notes
    assert a.row_error == b.row_error
    assert (a.tongue is None) == (b.tongue is None)
    if a.tongue is not None:
        assert a.tongue[0] == b.tongue[0] and (a.tongue[1] != b.tongue[1]).nnz == 0


def test_a_reopened_model_gets_its_rig_from_the_cache(cache, model, monkeypatch):
    first = build_rig(model)
    entries = list(cache.glob("rig-*.npz"))
    assert len(entries) == 1
    # the second build must not compute: make the steps fail if it tries
    from workbench.animation import rig as rigmod

    monkeypatch.setattr(rigmod, "_skin_and_tongue", lambda *a, **k: pytest.fail("rebuilt"))
    same(build_rig(model.replace(name="renamed")), first)


def test_other_options_or_geometry_get_their_own_entry(cache, model):
    build_rig(model)
    build_rig(model, border="cut")
    V = model.skin.vertices.copy()
    V[0, 2] += 0.1
    moved = model.replace(parts=[p.with_vertices(V) if p.name == model.skin.name else p
                                 for p in model.parts.values()])
    build_rig(moved)
    assert len(list(cache.glob("rig-*.npz"))) == 3


@pytest.mark.parametrize("damage", ["truncate", "garbage", "other shape"])
def test_a_damaged_entry_is_rebuilt(cache, model, damage):
    fresh = build_rig(model)
    (entry,) = cache.glob("rig-*.npz")
    if damage == "truncate":
        entry.write_bytes(entry.read_bytes()[:100])
    elif damage == "garbage":
        entry.write_bytes(b"not a zip file at all")
    else:
        with np.load(entry) as z:
            arrays = dict(z)
        arrays["W_shape"] = arrays["W_shape"] + [1, 0]
        with entry.open("wb") as f:
            np.savez(f, **arrays)
    same(build_rig(model), fresh)
    with np.load(entry) as z:  # replaced by a sound entry
        assert tuple(z["W_shape"]) == fresh.W.shape


def test_disabled_cache_writes_nothing(cache, model, monkeypatch):
    monkeypatch.setenv("FACEWB_CACHE", "off")
    build_rig(model)
    assert not list(cache.iterdir())


def test_cache_folder_follows_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("FACEWB_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert rigcache.cache_dir() == tmp_path / "facewb" / "rigs"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert rigcache.cache_dir() == tmp_path / "home" / ".cache" / "facewb" / "rigs"


def _same_corrections(a, b) -> None:
    assert len(a) == len(b) > 0
    for x, y in zip(a, b, strict=True):
        assert (x.point, x.column, x.unmet) == (y.point, y.column, y.unmet)
        np.testing.assert_array_equal(x.vertices, y.vertices)
        np.testing.assert_array_equal(x.delta, y.delta)
        assert (x.direction is None) == (y.direction is None)
        if x.direction is not None:
            np.testing.assert_array_equal(x.direction, y.direction)


def test_lid_and_brow_corrections_are_kept_beside_the_rig(cache, monkeypatch):
    from workbench.animation import brows, lids
    from workbench.datasets import resolve_model

    face = resolve_model("generic-a")
    first = build_rig(face)
    computed = (lids.lid_corrections(first), brows.brow_corrections(first))
    assert len(list(cache.glob("rig-*-lids-*.npz"))) == 1
    assert len(list(cache.glob("rig-*-brows-*.npz"))) == 1
    # a reopened model reads them: the solves must not run again
    monkeypatch.setattr(lids, "_lid_corrections", lambda rig: pytest.fail("lids solved"))
    monkeypatch.setattr(brows, "_brow_corrections", lambda rig: pytest.fail("brows solved"))
    again = build_rig(face.replace(name="reopened"))
    _same_corrections(lids.lid_corrections(again), computed[0])
    _same_corrections(brows.brow_corrections(again), computed[1])


def test_damaged_corrections_are_solved_again(cache):
    from workbench.animation import lids
    from workbench.datasets import resolve_model

    face = resolve_model("generic-a")
    fresh = lids.lid_corrections(build_rig(face))
    (entry,) = cache.glob("rig-*-lids-*.npz")
    entry.write_bytes(b"garbage")
    _same_corrections(lids.lid_corrections(build_rig(face)), fresh)
    with np.load(entry) as z:  # replaced by a sound file
        assert int(z["n"]) == len(fresh)


def test_other_weights_get_their_own_corrections(cache):
    # a deformation method's rig keeps its base rig's cache_key, with other weights
    from workbench.animation import lids
    from workbench.datasets import resolve_model
    from workbench.methods import build

    face = resolve_model("generic-a")
    lids.lid_corrections(build_rig(face))
    paper = build(face, "paper")
    assert paper.cache_key is not None and (paper.W != build_rig(face).W).nnz
    lids.lid_corrections(paper)
    assert len(list(cache.glob("rig-*-lids-*.npz"))) == 2
