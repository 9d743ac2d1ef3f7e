"""FAP frames in memory: validation, construction by name, the hold rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from workbench.animation.fap import (
    FAP_SLOTS,
    ExpressionParam,
    FapFrame,
    FapSequence,
    FapStream,
    FapValueError,
    VisemeParam,
    empty_frame,
    frame_from_values,
    hold_values,
    iter_held,
)
from workbench.errors import WorkbenchError


def _frame(number, values=None, viseme=None, expression=None):
    """Frame from {fap number: value} without going through the name lookup."""
    vals = np.zeros(FAP_SLOTS)
    mask = np.zeros(FAP_SLOTS, dtype=bool)
    for k, v in (values or {}).items():
        vals[k] = v
        mask[k] = True
    mask[1] = viseme is not None
    mask[2] = expression is not None
    return FapFrame(number, vals, mask, viseme, expression)


# -- FapFrame ----------------------------------------------------------------


def test_frame_layout_is_indexed_by_fap_number():
    f = _frame(7, {3: 512, 68: -3})
    assert f.values.shape == f.mask.shape == (69,)
    assert f.values[3] == 512 and f.values[68] == -3
    assert list(f.masked) == [3, 68]
    assert f.number == 7


def test_frame_arrays_are_private_and_read_only():
    vals = np.zeros(FAP_SLOTS)
    mask = np.zeros(FAP_SLOTS, dtype=bool)
    vals[3], mask[3] = 10, True
    f = FapFrame(0, vals, mask)
    vals[3], mask[4] = 99, True
    assert f.values[3] == 10 and not f.mask[4]
    with pytest.raises(ValueError):
        f.values[3] = 1
    with pytest.raises(ValueError):
        f.mask[5] = True


def test_negative_zero_in_unmasked_slot_becomes_positive_zero():
    vals = np.zeros(FAP_SLOTS)
    vals[10] = -0.0
    f = FapFrame(0, vals, np.zeros(FAP_SLOTS, dtype=bool))
    assert not np.signbit(f.values).any()


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"values": np.zeros(68)}, "shape (69,)"),
        ({"mask": np.zeros(FAP_SLOTS, dtype=int)}, "bool array"),
        ({"number": -1}, "non-negative"),
        ({"number": True}, "non-negative integer"),
        ({"number": 1.0}, "non-negative integer"),
    ],
)
def test_frame_rejects_bad_arrays(kwargs, fragment):
    args = {"number": 0, "values": np.zeros(FAP_SLOTS), "mask": np.zeros(FAP_SLOTS, dtype=bool)}
    args.update(kwargs)
    with pytest.raises(FapValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        FapFrame(**args)


def test_frame_rejects_inconsistent_contents():
    zeros, none = np.zeros(FAP_SLOTS), np.zeros(FAP_SLOTS, dtype=bool)
    m0 = none.copy()
    m0[0] = True
    with pytest.raises(FapValueError, match="mask\\[0\\]"):
        FapFrame(0, zeros, m0)
    v = zeros.copy()
    v[5] = 3.0
    with pytest.raises(FapValueError, match="FAP 5 has a value but its mask bit is off"):
        FapFrame(0, v, none)
    m = none.copy()
    m[5] = True
    v[5] = np.nan
    with pytest.raises(FapValueError, match="FAP 5 value is not finite"):
        FapFrame(0, v, m)
    v = zeros.copy()
    v[1] = 2.0
    m1 = none.copy()
    m1[1] = True
    with pytest.raises(FapValueError, match="values\\[0..2\\]"):
        FapFrame(0, v, m1, VisemeParam(2))
    with pytest.raises(FapValueError, match="mask\\[1\\]"):
        FapFrame(0, zeros, none, VisemeParam(2))
    with pytest.raises(FapValueError, match="mask\\[1\\]"):
        FapFrame(0, zeros, m1)
    m2 = none.copy()
    m2[2] = True
    with pytest.raises(FapValueError, match="mask\\[2\\]"):
        FapFrame(0, zeros, m2)
    with pytest.raises(FapValueError, match="ExpressionParam record"):
        FapFrame(0, zeros, m2, None, (1, 2, 3, 4, 0, 0))


def test_frame_equality_compares_contents():
    a = _frame(1, {3: 5.5}, viseme=VisemeParam(3, 4, 10, 1))
    b = _frame(1, {3: 5.5}, viseme=VisemeParam(3, 4, 10, 1))
    assert a == b
    assert a != _frame(1, {3: 5.5}, viseme=VisemeParam(3, 4, 11, 1))
    assert a != _frame(2, {3: 5.5}, viseme=VisemeParam(3, 4, 10, 1))
    assert a != _frame(1, {3: 5.25}, viseme=VisemeParam(3, 4, 10, 1))
    assert empty_frame(4) == _frame(4)
    assert "viseme=(3, 4, 10, 1)" in repr(a)


def test_error_family():
    # Bad in-memory input is both a WorkbenchError (the CLI's one-line
    # errors) and a ValueError (what Python code expects).
    assert issubclass(FapValueError, WorkbenchError)
    assert issubclass(FapValueError, ValueError)


# -- FAP 1 / FAP 2 records ------------------------------------------------------


def test_viseme_record_fields_and_ranges():
    v = VisemeParam(1, 14, 0, True)
    assert v.fields() == (1, 14, 0, 1)
    assert VisemeParam(5).fields() == (5, 0, 63, 0)
    for bad in ({"select1": 15}, {"select1": 0, "select2": -1}, {"select1": 0, "blend": 64},
                {"select1": 0, "def_bit": 2}, {"select1": 1.0}):
        with pytest.raises(FapValueError):
            VisemeParam(**bad)


def test_expression_record_follows_d18_order():
    e = ExpressionParam(select1=3, intensity1=40, select2=6, intensity2=20, init_face=1,
                        def_bit=0)
    # select1, intensity1, select2, intensity2, init_face, def (SOURCES.md D18)
    assert e.fields() == (3, 40, 6, 20, 1, 0)
    for bad in ({"select1": 7}, {"select1": 1, "intensity1": 64},
                {"select1": 1, "intensity2": -1}, {"select1": 1, "init_face": 2}):
        with pytest.raises(FapValueError):
            ExpressionParam(**bad)


# -- frame_from_values -------------------------------------------------------------


def test_frame_from_values_by_name_and_number():
    f = frame_from_values({"open_jaw": 512, 19: 100, "head_pitch": -7716.5}, number=3)
    assert f.number == 3
    assert list(f.masked) == [3, 19, 48]
    assert f.values[3] == 512 and f.values[19] == 100 and f.values[48] == -7716.5


def test_frame_from_values_masks_explicit_zero():
    f = frame_from_values({"open_jaw": 0})
    assert f.mask[3] and f.values[3] == 0


def test_frame_from_values_high_level():
    v, e = VisemeParam(2, 3, 30), ExpressionParam(1, 63)
    f = frame_from_values({"viseme": v, "open_jaw": 10}, expression=e)
    assert f.viseme == v and f.expression == e
    assert list(f.masked) == [1, 2, 3]
    assert f.values[1] == f.values[2] == 0
    with pytest.raises(FapValueError, match="VisemeParam"):
        frame_from_values({"viseme": 3})
    with pytest.raises(FapValueError, match="both"):
        frame_from_values({1: v}, viseme=v)


def test_frame_from_values_rejects_bad_keys_and_values():
    with pytest.raises(FapValueError, match="given twice"):
        frame_from_values({"open_jaw": 1, 3: 2})
    with pytest.raises(WorkbenchError, match="no_such_fap"):
        frame_from_values({"no_such_fap": 1})
    with pytest.raises(WorkbenchError):
        frame_from_values({69: 1})
    with pytest.raises(FapValueError, match="takes a number"):
        frame_from_values({"open_jaw": "12"})
    with pytest.raises(FapValueError, match="not finite"):
        frame_from_values({"open_jaw": float("inf")})


# -- hold rule ---------------------------------------------------------------------


def test_hold_rule_small_case_by_hand():
    frames = [
        _frame(0, {3: 100}),
        _frame(1, {4: 7}, viseme=VisemeParam(2)),
        _frame(2, {3: 50, 4: 0}),
        _frame(3),
    ]
    held = hold_values(frames)
    assert held.shape == (4, 69)
    assert held[:, 3].tolist() == [100, 100, 50, 50]
    assert held[:, 4].tolist() == [0, 7, 0, 0]
    assert not held[:, [0, 1, 2] + list(range(5, 69))].any()
    out = list(iter_held(frames))
    assert [f.number for f in out] == [0, 1, 2, 3]
    assert [f.viseme for f in out] == [None, VisemeParam(2), VisemeParam(2), VisemeParam(2)]
    assert all(f.mask[3:].all() for f in out)
    assert [bool(f.mask[1]) for f in out] == [False, True, True, True]
    assert not any(f.mask[2] for f in out)


def test_hold_of_nothing():
    assert hold_values([]).shape == (0, 69)
    assert list(iter_held(iter([]))) == []


def _brute_force_hold(masks: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Oracle: for every frame and FAP, search backwards for the last setter."""
    n = len(masks)
    out = np.zeros((n, FAP_SLOTS))
    for i in range(n):
        for k in range(3, FAP_SLOTS):
            for j in range(i, -1, -1):
                if masks[j, k]:
                    out[i, k] = values[j, k]
                    break
    return out


@st.composite
def _sparse_stream(draw):
    n = draw(st.integers(0, 12))
    # Few FAPs, so that holds across several frames actually happen.
    faps = draw(st.lists(st.integers(3, 68), min_size=1, max_size=5, unique=True))
    masks = np.zeros((n, FAP_SLOTS), dtype=bool)
    values = np.zeros((n, FAP_SLOTS))
    visemes = []
    for i in range(n):
        for k in faps:
            if draw(st.booleans()):
                masks[i, k] = True
                values[i, k] = draw(st.integers(-2000, 2000))
        visemes.append(draw(st.none() | st.integers(0, 14).map(VisemeParam)))
    return masks, values, visemes


@settings(max_examples=60, deadline=None)
@given(_sparse_stream())
def test_hold_rule_matches_brute_force(stream):
    masks, values, visemes = stream
    frames = []
    for i in range(len(masks)):
        m = masks[i].copy()
        m[1] = visemes[i] is not None
        frames.append(FapFrame(i, values[i], m, visemes[i]))
    np.testing.assert_array_equal(hold_values(frames), _brute_force_hold(masks, values))
    np.testing.assert_array_equal(
        FapSequence(FapStream("2.1", "x", 25.0, len(frames)), frames).values_held(),
        _brute_force_hold(masks, values),
    )
    last = None
    for frame, held in zip(frames, iter_held(frames), strict=True):
        last = frame.viseme if frame.viseme is not None else last
        assert held.viseme == last


# -- stream metadata ------------------------------------------------------------------


def test_stream_metadata_validation():
    s = FapStream("2.1", "demo", 25.0, 3, 0)
    assert (s.version, s.name, s.fps, s.n_frames, s.first_frame) == ("2.1", "demo", 25.0, 3, 0)
    assert FapStream(None, "headerless", None, None).fps is None
    with pytest.raises(FapValueError):
        FapStream("2.1", "demo", 0.0, 3)
    with pytest.raises(FapValueError):
        FapStream("2.1", "demo", float("nan"), 3)
    with pytest.raises(FapValueError):
        FapStream("2.1", "demo", 25.0, -1)


def test_sequence_container():
    frames = [_frame(0, {3: 1}), _frame(1, {3: 2})]
    seq = FapSequence(FapStream("2.1", "demo", 25.0, 2, 0), frames)
    assert len(seq) == 2 and seq[1] == frames[1] and list(seq) == frames
    assert isinstance(seq.frames, tuple)


def test_gaps_in_frame_numbers_are_held_in_time():
    from workbench.animation.fap import frame_from_values, iter_held, iter_timed

    frames = [frame_from_values({"open_jaw": v}, number=n) for n, v in ((0, 100), (3, 400),
                                                                         (4, 500))]
    timed = list(iter_timed(iter_held(frames)))
    assert [f.number for f in timed] == [0, 1, 2, 3, 4]
    assert [f.values[3] for f in timed] == [100, 100, 100, 400, 500]
    assert list(iter_timed([])) == []
