"""The FBA stream syntax: a hand-built stream, round trips, masks, damage and resync.

The hand-built stream is written field by field from the syntax (fba.py docstring), with
the arithmetic-coded blocks worked out by hand (test_coding_arith.py shows the method); it
checks the decoder without the encoder.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.fap import (
    ExpressionParam,
    FapSequence,
    FapStream,
    VisemeParam,
    frame_from_values,
    hold_values,
)
from workbench.coding import tables
from workbench.coding.bits import start_code
from workbench.coding.decode import StreamError, decode
from workbench.coding.encode import EncodeError, EncodeOptions, encode
from workbench.coding.fba import MASK_INTERPOLATE


def to_bytes(bits: str) -> bytes:
    assert len(bits) % 8 == 0
    return bytes(int(bits[i:i + 8], 2) for i in range(0, len(bits), 8))


def hand_built_stream() -> bytes:
    groups_3_to_10 = "1" + "00"  # marker, mask type 0
    intra = "".join([
        "1", "01",  # is_intra, fba_object_mask (FAPs)
        "1", "00011001", "0000", "0",  # is_frame_rate: 25 + 0/16 fps, no NTSC offset
        "0",  # no time code
        "0",  # no skip
        "11111",  # fap_quant 31
        "1", "00",  # group 1: marker, type 0
        "1", "01", "1" + "0" * 15,  # group 2: type 1, mask: open_jaw (FAP 3) only
        groups_3_to_10 * 8,
        "0", "0",  # gender, coding_type 0 (predictive)
        "1", "1", "1", "1",  # new i_max, i_min, p_max, p_min
        # per kind: groups 2..10 with a marker before FAPs 1, 5, 9, 13 of a group, 5 bits
        # for open_jaw; group sizes 16 12 8 4 5 3 10 4 4 -> markers 4 3 2 1 2 1 3 1 1
        "1" + "00001" + "111" + "1" * 14,  # i_max open_jaw: 1 x 60
        "1" + "00000" + "111" + "1" * 14,  # i_min: 0
        "1" + "00001" + "111" + "1" * 14,  # p_max: 1 x 60
        "1" + "00001" + "111" + "1" * 14,  # p_min: -1 x 60
        # step = QP 4 x 31 = 124 FAPU; I alphabet [0, ceil(60/31) = 2], P [-2, 2].
        # open_jaw = 124 -> level 1 = index 1 of 3, uniform: "011"
        "011",
    ])
    p1 = "0" + "01" + "0" + "010"  # P frame, no skip; residual +1 = index 3 of 5: "010"
    # P frame skipping 2 frames; residual 0 = index 2; counts now 1 1 1 2 1: "1001"
    p2 = "0" + "01" + "1" + "0010" + "1001"
    payload = intra + p1 + p2 + "0"
    payload += "1" * (-len(payload) % 8)  # next_start_code padding
    return start_code(0xBA) + start_code(0xBB) + to_bytes(payload) + start_code(0xB1)


def test_hand_built_stream_decodes_to_known_values():
    d = decode(hand_built_stream())
    assert d.fps == 25
    assert d.numbers.tolist() == [0, 1, 4]
    assert d.values[:, 3].tolist() == [124.0, 248.0, 248.0]
    assert d.mask[:, 3].all() and d.mask.sum() == 3
    assert d.intra.tolist() == [True, False, False]


def test_hand_built_stream_table_ranges():
    # No ranges announced: tongue_roll (FAP 47, QP 512) takes the table's I range [0, 300]
    # and P range +/-60 (the P minimum mirrors the maximum, tables.py). At fap_quant 31:
    # I levels [0, ceil(300/31) = 10] (11 symbols), P levels [-2, 2].
    # I: level 10 = index 10 of 11: [0, 65536//11 - 1 = 5956] -> "0" x 3 to [0, 47655];
    #    flush "01".
    # P: residual -1 = index 1 of 5: [39321, 52427] -> "1", [13106, 39319]; flush "01".
    none = "1" + "00"
    intra = "".join([
        "1", "01", "0", "0", "0",  # intra, FAPs, no frame rate, no time code, no skip
        "11111",  # fap_quant 31
        none * 5,  # groups 1..5
        "1", "01", "00001",  # group 6 (FAPs 43..47): tongue_roll only
        none * 4,  # groups 7..10
        "0", "0", "0000",  # gender, predictive, no new ranges
        "0000" + "1",
    ])
    p1 = "0" + "01" + "0" + "101"
    payload = intra + p1 + "0"
    payload += "1" * (-len(payload) % 8)
    d = decode(start_code(0xBA) + start_code(0xBB) + to_bytes(payload) + start_code(0xB1))
    assert d.fps is None
    assert d.values[:, 47].tolist() == [10 * 512 * 31, 9 * 512 * 31]


def seq_of(frames, fps=25.0, name="synthetic"):
    return FapSequence(FapStream("2.1", name, fps, len(frames), frames[0].number), frames)


def synthetic(n=60, seed=0):
    rng = np.random.default_rng(seed)
    frames = []
    t = np.arange(n)
    jaw = np.round(300 + 250 * np.sin(t / 5))
    for i in range(n):
        vals = {"open_jaw": float(jaw[i]), "stretch_l_cornerlip": float(rng.integers(-50, 50)),
                "raise_b_midlip": -float(jaw[i]) // 3, "head_yaw": float(rng.integers(-3000, 3000))}
        if i >= 20:  # a mask change: a new intra frame
            vals["close_t_l_eyelid"] = float(rng.integers(0, 500))
        vis = VisemeParam(int(i % 15), int((i + 3) % 15), int(i % 64), i % 2) if i % 7 else None
        exp = ExpressionParam(1 + i % 6, 40, 2, 63 - i % 64, 0, 1) if i > 40 else None
        frames.append(frame_from_values(vals, number=i + (5 if i > 30 else 0), viseme=vis,
                                        expression=exp))
    return seq_of(frames)


def test_round_trip_exact_at_quant_0():
    seq = synthetic()
    enc = encode(seq, EncodeOptions(quant=0))
    d = decode(enc.data)
    assert d.frames == list(seq.frames)  # numbers, masks, records and values identical
    assert d.name == "synthetic" and d.fps == 25
    assert enc.frame_bits.sum() == 8 * len(enc.data)


@pytest.mark.parametrize("q", [1, 4, 31])
def test_within_half_a_step(q):
    seq = synthetic()
    d = decode(encode(seq, EncodeOptions(quant=q, intra_every=10)).data)
    step = tables.quant_steps() * q
    err = np.abs(hold_values(d.frames) - hold_values(seq.frames))
    assert (err <= step / 2).all()
    for a, b in zip(d.frames, seq.frames, strict=True):
        assert a.number == b.number and np.array_equal(a.mask, b.mask)
        if b.viseme is not None:
            assert (a.viseme.select1, a.viseme.select2) == (b.viseme.select1, b.viseme.select2)
            assert abs(a.viseme.blend - b.viseme.blend) <= q / 2 + (1 if q > 1 else 0)


def test_intra_every_and_mask_changes():
    seq = synthetic()
    enc = encode(seq, EncodeOptions(quant=2, intra_every=10))
    starts = np.flatnonzero(enc.intra)
    assert starts[0] == 0 and (np.diff(starts) <= 10).all()
    masks = np.stack([f.mask for f in seq.frames])
    changed = np.flatnonzero((masks[1:] != masks[:-1]).any(axis=1)) + 1
    assert set(changed) <= set(starts)


def test_auto_mask_drops_still_and_mirrored_faps():
    frames = []
    for i in range(30):
        v = float(10 * i)
        frames.append(frame_from_values({
            "open_jaw": v, "raise_l_cornerlip": v / 2, "raise_r_cornerlip": v / 2,  # mirrored
            "lower_t_midlip": 0.0,  # never moves
            "stretch_l_cornerlip": 7.0, "stretch_r_cornerlip": 7.0,  # constant, not 0
        }, number=i))
    seq = seq_of(frames)
    enc = encode(seq, EncodeOptions(quant=1, auto_mask=True))
    h = enc.segments[0].header
    assert not h.sent[4]  # held at 0
    assert h.sent[12] != h.sent[13] and h.sent[6] != h.sent[7]  # one of each mirrored pair
    assert h.mask_types[1] == MASK_INTERPOLATE
    d = decode(enc.data)
    err = np.abs(hold_values(d.frames) - hold_values(seq.frames))
    assert (err <= tables.quant_steps() / 2).all()
    # a type-2 group must not invent values: with only the left corner stretched, the
    # right one (held at 0) would be copied from it, so group 2 falls back to type 1
    lone = [frame_from_values({"open_jaw": 10.0 * i, "stretch_l_cornerlip": 7.0,
                               "raise_l_cornerlip": 5.0 * i, "raise_r_cornerlip": 5.0 * i},
                              number=i) for i in range(10)]
    h2 = encode(seq_of(lone), EncodeOptions(quant=1, auto_mask=True)).segments[0].header
    assert h2.mask_types[1] != MASK_INTERPOLATE and h2.sent[12] and h2.sent[13]
    plain = encode(seq, EncodeOptions(quant=1))
    assert len(enc.data) < len(plain.data)


def test_bad_options():
    seq = synthetic(5)
    with pytest.raises(EncodeError, match="fap_quant"):
        encode(seq, EncodeOptions(quant=32))
    no_fps = FapSequence(FapStream(None, "x", None, 5, 0), seq.frames)
    with pytest.raises(EncodeError, match="frame rate"):
        encode(no_fps)
    assert len(decode(encode(no_fps, EncodeOptions(fps=10)).data)) == 5


# -- damage ------------------------------------------------------------------------------


def damaged_streams(data: bytes, rng: np.random.Generator, n: int):
    for _ in range(n):
        kind = rng.integers(0, 3)
        b = bytearray(data)
        if kind == 0:  # random byte flips
            for i in rng.integers(0, len(b), size=int(rng.integers(1, 4))):
                b[i] ^= int(rng.integers(1, 256))
        elif kind == 1:  # truncation
            b = b[: int(rng.integers(0, len(b)))]
        else:  # a start code removed
            starts = [i for i in range(len(b) - 3) if b[i:i + 3] == b"\x00\x00\x01"]
            i = starts[int(rng.integers(0, len(starts)))]
            del b[i:i + 4]
        yield bytes(b)


def test_damage_never_crashes_and_errors_name_byte_and_frame():
    data = encode(synthetic(), EncodeOptions(quant=4, intra_every=8)).data
    rng = np.random.default_rng(2024)
    for bad in damaged_streams(data, rng, 40):
        try:
            decode(bad, file="x.fba")
        except StreamError as exc:
            assert str(exc).startswith("x.fba: byte ")
            assert ", frame " in str(exc)
            assert 0 <= exc.offset <= len(bad)
        d = decode(bad, resync=True)  # never raises
        assert len(d.numbers) == len(d.values)


def test_resync_recovers_frames_after_the_next_intra_frame():
    seq = synthetic()
    enc = encode(seq, EncodeOptions(quant=4, intra_every=8))
    clean = decode(enc.data)
    starts = [i for i in range(len(enc.data) - 3) if enc.data[i:i + 4] == start_code(0xBB)]
    # Damage the second plane: flip bits in its payload, just after its start code.
    b = bytearray(enc.data)
    at = starts[1] + 6
    b[at] ^= 0xFF
    with pytest.raises(StreamError):
        decode(bytes(b))
    d = decode(bytes(b), resync=True)
    assert d.losses and d.losses[0].resumed_offset is not None
    resumed_number = clean.numbers[np.flatnonzero(clean.intra)[2]]
    # every frame from the next intra frame on is exactly the clean one
    tail_clean = [f for f in clean.frames if f.number >= resumed_number]
    tail = [f for f in d.frames if f.number >= resumed_number]
    assert tail == tail_clean
    lost = sum(x.frames_lost or 0 for x in d.losses)
    assert len(d) + lost >= len(clean) - 1


def test_missing_start_code_and_truncation_messages():
    data = encode(synthetic(20), EncodeOptions(quant=4)).data
    with pytest.raises(StreamError, match="byte 0, frame 0: expected the FBA object start"):
        decode(data[4:])
    with pytest.raises(StreamError, match="end of sequence"):
        decode(data[:-4])
    d = decode(data[:-4], resync=True)
    assert len(d) == 20 and d.losses[-1].resumed_offset is None


def test_no_start_code_emulation_in_a_still_stream():
    # 300 frames of zeros (the longest zero runs the syntax makes): the only 00 00 01 in
    # the stream are its start codes (object, name, per segment user data + plane, end).
    frames = [frame_from_values({"open_jaw": 0.0, "head_pitch": 0.0}, number=i)
              for i in range(300)]
    enc = encode(seq_of(frames), EncodeOptions(quant=31, intra_every=100))
    found = [i for i in range(len(enc.data) - 2) if enc.data[i:i + 3] == b"\x00\x00\x01"]
    assert len(found) == 2 + 2 * len(enc.segments) + 1
    assert decode(enc.data).frames == frames


def test_hand_built_mask_type_2_interpolates_the_mirror():
    # Group 2 with mask type 2 (interpolate) sending only stretch_l_cornerlip (FAP 6): the
    # decoder must fill stretch_r_cornerlip (FAP 7) from it. Table range: FAP 6 (QP 2) I
    # [-600, 600] -> at fap_quant 31 levels [-20, 20] (41 symbols). Level 20 = index 40:
    # [0, 65536//41 - 1 = 1597] -> "0" x 5 to [0, 51135]; flush "01". Value 20 x 2 x 31.
    none = "1" + "00"
    payload = "".join([
        "1", "01", "0", "0", "0", "11111",
        none,  # group 1
        "1", "10", "0001000000000000",  # group 2: type 2, FAP 6 only
        none * 8,
        "0", "0", "0000",
        "00000" + "01",
        "0",
    ])
    payload += "1" * (-len(payload) % 8)
    d = decode(start_code(0xBA) + start_code(0xBB) + to_bytes(payload) + start_code(0xB1))
    assert d.values[0, 6] == d.values[0, 7] == 1240.0
    assert d.mask[0, 6] and d.mask[0, 7] and not d.mask[0, 53]
    assert d.mask[0].sum() == 2  # no other FAP of the group has a source


def test_interpolation_rule_order():
    from workbench.coding.tables import interpolation_source

    def sent(*faps):
        m = np.zeros(69, dtype=bool)
        m[list(faps)] = True
        return m

    assert interpolation_source(7, sent(6, 54)) == 6  # the mirror first
    assert interpolation_source(54, sent(7, 6)) == 7  # then the inner/outer counterpart
    assert interpolation_source(54, sent(6)) == 6  # then the counterpart's mirror
    assert interpolation_source(3, sent(4, 5)) is None  # open_jaw has neither: hold


def test_frame_rate_fields():
    from workbench.coding.fba import fps_of, frame_rate_fields

    assert frame_rate_fields(25) == (25, 0, 0)
    assert frame_rate_fields(12.5) == (12, 8, 0)
    assert frame_rate_fields(30000 / 1001) == (30, 0, 1)  # NTSC
    assert fps_of(*frame_rate_fields(30000 / 1001)) == pytest.approx(30000 / 1001)
    with pytest.raises(ValueError):
        frame_rate_fields(7.3)


def test_random_payloads_after_start_codes():
    # Garbage behind valid start codes reaches the intra header parser, the range fields and
    # the arithmetic decoder with arbitrary values: only StreamError may come out.
    rng = np.random.default_rng(99)
    for _ in range(80):
        payload = rng.integers(0, 256, size=int(rng.integers(0, 120)), dtype=np.uint8)
        payload[0:1] |= 0x80  # is_intra = 1, so the header is parsed
        data = (start_code(0xBA) + start_code(0xBB) + payload.tobytes().replace(
            b"\x00\x00\x01", b"\x00\x01\x01") + start_code(0xB1))
        try:
            d = decode(data)
            assert len(d.frames) == len(d)
        except StreamError as exc:
            assert ", frame " in str(exc)
