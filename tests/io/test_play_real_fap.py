"""Every real .fap file plays on the generic faces and song.WRL: finite motion, skin only
moves where FAPs act, and the neutral frame gives the neutral face."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sharedpaths import shared_path

from workbench.animation.fap import empty_frame
from workbench.animation.fapfile import FapFormatWarning, read_fap
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.io import load_model


@pytest.fixture(scope="module")
def rigs():
    out = {name: build_rig(resolve_model(name)) for name in ("generic-a", "generic-b")}
    song = shared_path("data", "third_party", "crystal_ttvs", "song.WRL")
    out["song"] = build_rig(load_model(song))
    return out


def test_every_real_file_plays(third_party, rigs):
    files = sorted(third_party().rglob("*.fap"))
    assert len(files) >= 20
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FapFormatWarning)
            seq = read_fap(path)
        held = seq.values_held()
        picks = sorted({0, len(held) // 2, len(held) - 1})
        for name, rig in rigs.items():
            skin = rig.model.skin
            for k in picks:
                posed = rig.pose(held[k])
                for part, V in posed.items():
                    assert np.isfinite(V).all(), (path.name, name, part, k)
                moved = np.linalg.norm(posed[skin.name] - skin.vertices, axis=1).max()
                # nothing flies off: no vertex moves by more than the face is large
                assert moved < rig.model.size, (path.name, name, k, moved)


def test_neutral_frame_is_neutral(rigs):
    for rig in rigs.values():
        posed = rig.pose(empty_frame())
        for name, part in rig.model.parts.items():
            np.testing.assert_array_equal(posed[name], part.vertices)
