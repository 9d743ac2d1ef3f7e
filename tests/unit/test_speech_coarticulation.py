"""Co-articulation against hand-computed oracles: the dominance formula, pauses, plain ramps,
and the closed-lips values solved on a face."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.motion import kinematics, motion
from workbench.datasets import resolve_model
from workbench.speech import coarticulation as co
from workbench.speech.closure import closed_lips


def _dom(alpha: float, before: float, after: float) -> co.Dominance:
    a = np.zeros(co.SLOTS)
    a[3:] = alpha
    tb = np.full(co.SLOTS, before)
    ta = np.full(co.SLOTS, after)
    return co.Dominance(a, tb, ta)


def _target(v: float) -> np.ndarray:
    t = np.zeros(co.SLOTS)
    t[3] = v
    return t


def test_one_segment_gives_its_target_within_the_window():
    seg = co.Segment(100.0, 200.0, _target(300.0), _dom(1.0, 0.03, 0.03))
    t = np.array([0.0, 150.0, 400.0, 600.0])
    F = co.dominance_blend([seg], t)
    assert F[:3, 3] == pytest.approx(300.0)
    assert F[3, 3] == 0.0  # 450 ms from the centre: outside the window, neutral


def test_two_segments_follow_the_dominance_formula():
    a = co.Segment(0.0, 100.0, _target(100.0), _dom(1.0, 0.02, 0.05))
    b = co.Segment(100.0, 200.0, _target(500.0), _dom(2.0, 0.04, 0.01))
    t = np.linspace(0.0, 200.0, 11)
    F = co.dominance_blend([a, b], t)[:, 3]
    # brute force, written out from the formula: tau = centre - t
    for k, tk in enumerate(t):
        ta, tb = 50.0 - tk, 150.0 - tk
        da = 1.0 * np.exp(-(0.02 if ta >= 0 else 0.05) * abs(ta))
        db = 2.0 * np.exp(-(0.04 if tb >= 0 else 0.01) * abs(tb))
        assert F[k] == pytest.approx((da * 100 + db * 500) / (da + db), rel=1e-12)


def test_a_long_pause_relaxes_to_neutral_and_a_short_one_barely_shows():
    vowel = _dom(1.0, 0.03, 0.03)
    pause = _dom(0.5, 0.03, 0.03)
    segs = [co.Segment(0.0, 100.0, _target(400.0), vowel),
            co.Segment(100.0, 700.0, _target(0.0), pause, True, co.pause_weight(600.0)),
            co.Segment(700.0, 800.0, _target(400.0), vowel),
            co.Segment(800.0, 840.0, _target(0.0), pause, True, co.pause_weight(40.0)),
            co.Segment(840.0, 940.0, _target(400.0), vowel)]
    F = co.dominance_blend(segs, np.array([400.0, 820.0]))[:, 3]
    assert F[0] < 0.01 * 400  # 300 ms into a 600 ms pause: neutral
    assert F[1] > 0.7 * 400   # a 40 ms pause between two vowels keeps the mouth open
    assert co.pause_weight(600.0) == 1.0 and co.pause_weight(40.0) == pytest.approx(1 / 9)


def test_plain_ramps_reach_every_target_and_are_linear_between():
    d = _dom(1.0, 0.03, 0.03)
    segs = [co.Segment(0.0, 100.0, _target(100.0), d),
            co.Segment(100.0, 300.0, _target(500.0), d)]
    F = co.linear_ramps(segs, np.array([0.0, 50.0, 125.0, 200.0, 400.0]))[:, 3]
    assert F == pytest.approx([100.0, 100.0, 300.0, 500.0, 500.0])


def test_closure_holds_the_frame_nearest_each_bilabial_centre():
    fps = 25.0
    t = co.frame_times(1000.0, fps)
    assert len(t) == 25 and t[1] == 40.0
    w = co.closure_weights([97.0, 510.0], t, fps)
    assert w[round(97.0 * fps / 1000)] == 1.0 and w[round(510.0 * fps / 1000)] == 1.0
    assert w[-1] < 1e-6
    values = np.full((len(t), co.SLOTS), 7.0)
    closed = np.zeros(co.SLOTS)
    mask = np.zeros(co.SLOTS, dtype=bool)
    mask[4] = True
    out = co.apply_closure(values, w, closed, mask)
    assert out[2, 4] == 0.0 and out[2, 5] == 7.0 and out[-1, 4] == pytest.approx(7.0)


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_closed_lips_bring_the_inner_lip_points_together(name):
    model = resolve_model(name)
    values, mask = closed_lips(model)
    assert mask[[4, 5, 8, 9, 10, 11, 16, 17, 51, 52]].all()
    kin = kinematics(model)
    m = motion(kin, values)
    pos = {fp: kin.positions[kin.index(fp)] + m.displacement[kin.index(fp)]
           for fp in ("2.2", "2.3", "2.6", "2.7", "2.8", "2.9")}
    assert np.linalg.norm(pos["2.2"] - pos["2.3"]) < 1e-9 * model.size
    # the lateral pairs meet vertically
    assert abs(pos["2.6"][1] - pos["2.8"][1]) < 1e-9 * model.size
    assert abs(pos["2.7"][1] - pos["2.9"][1]) < 1e-9 * model.size
