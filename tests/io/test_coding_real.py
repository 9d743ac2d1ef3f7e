"""Every real ``.fap`` file in ../shared/data/third_party codes and decodes within bounds.

* fap_quant 0: the decoded frames equal the read ones (``FapFrame ==``: numbers, masks,
  viseme/expression records, values) -- for the files with integer values; Crystal's files
  carry decimals, which fap_quant 0 (step 1 FAPU) rounds to the nearest integer.
* fap_quant > 0: the same numbers and masks, and every masked value within half its
  quantisation step (QP x fap_quant) of the input, per FAP and per frame.
* ``auto_mask``: the values after the hold rule within half a step.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from sharedpaths import shared_path

from workbench.animation.fap import hold_values
from workbench.animation.fapfile import read_fap
from workbench.coding import tables
from workbench.coding.decode import decode
from workbench.coding.encode import EncodeOptions, encode

pytestmark = pytest.mark.shared

#: SEMAINE's example has no header; it is played at 25 fps like SEMAINE's player.
DEFAULT_FPS = 25.0


def real_files():
    root = shared_path("data", "third_party")
    return sorted(root.rglob("*.fap"))


def read(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_fap(path)


def masked_values(frames):
    return np.stack([f.values for f in frames]), np.stack([f.mask for f in frames])


def test_there_are_real_files():
    assert len(real_files()) >= 20


@pytest.mark.parametrize("q", [0, 1, 31])
def test_every_real_file_round_trips(q):
    for path in real_files():
        seq = read(path)
        d = decode(encode(seq, EncodeOptions(quant=q, fps=DEFAULT_FPS)).data)
        frames = d.frames
        assert [f.number for f in frames] == [f.number for f in seq.frames], path
        got, got_mask = masked_values(frames)
        want, want_mask = masked_values(seq.frames)
        assert np.array_equal(got_mask, want_mask), path
        integer = bool((want == np.round(want)).all())
        if q == 0:
            if integer:
                assert frames == list(seq.frames), path
            assert (np.abs(got - want) <= 0.5).all(), path
        else:
            step = tables.quant_steps() * q
            err = np.abs(got - want)
            worst = np.unravel_index(np.argmax(err - step / 2), err.shape)
            assert (err <= step / 2).all(), (path, worst, err[worst], step[worst[1]])


def test_every_real_file_auto_mask():
    q = 4
    for path in real_files():
        seq = read(path)
        enc = encode(seq, EncodeOptions(quant=q, fps=DEFAULT_FPS, auto_mask=True))
        d = decode(enc.data)
        err = np.abs(hold_values(d.frames) - hold_values(seq.frames))
        assert (err <= tables.quant_steps() * q / 2).all(), path
        assert enc.intra.sum() == 1 or len(seq) == 0, path
