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
