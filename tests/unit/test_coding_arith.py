"""The bit layer and the 16-bit adaptive arithmetic coder of the FAP stream.

Oracles: bits worked out by hand from the coder's interval arithmetic (comments show the
steps); an independent count model for the adaptation and halving rule; the ideal code
length -log2 p of that model for the code length; a brute-force scan for start codes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from workbench.coding.arith import MAX_FREQ, MAX_SYMBOLS, Models, decode_block, encode_block
from workbench.coding.bits import (
    BitReader,
    BitWriter,
    pack_payload,
    split_segments,
    start_code,
    stuff,
    unpack_payload,
)


def code(sizes, symbols_per_block, models=None):
    """Bits of consecutive blocks, each coding one symbol per model (or with ``models``)."""
    m = Models(np.array(sizes))
    out = np.zeros(64 * (1 + sum(len(b) for b in symbols_per_block)) * 40, dtype=np.uint8)
    pos = 0
    ends = []
    for block in symbols_per_block:
        which = np.arange(len(block), dtype=np.int64) if models is None else models
        pos = encode_block(out, pos, np.array(block, dtype=np.int64), which, m.cum, m.off,
                           m.n, m.shift)
        ends.append(pos)
    return "".join(map(str, out[:pos])), ends, m


@pytest.mark.parametrize(("symbol", "bits"), [
    # 3 symbols, counts 1 1 1: cum = [3, 2, 1, 0], range 65536.
    # k=0: [43690, 65535]: low >= half -> "1", [10922, 32767] doubled to [21844, 65535];
    # flush: low >= q1 -> "1" + pending "0".
    (0, "110"),
    # k=1: [21845, 43689]: middle -> pending, [10922, 54611]; flush: pending 2, low < q1
    # -> "0" + "11".
    (1, "011"),
    # k=2: [0, 21844]: high < half -> "0", [0, 43689]; flush: low < q1 -> "0" + "1".
    (2, "001"),
])
def test_one_symbol_bits_by_hand(symbol, bits):
    got, ends, _ = code([3], [[symbol]])
    assert got == bits
    assert ends == [len(bits)]


def test_adaptation_by_hand():
    # Symbol 2 twice in one block. After the first: [0, 43689], counts 1 1 2 -> cum
    # [4, 3, 2, 0]; second: range 43690, high = 43690*2//4 - 1 = 21844 < half -> "0",
    # [0, 43689]; flush "01". A model that did not adapt would give "0" "00" "01".
    m = Models(np.array([3]))
    out = np.zeros(64, dtype=np.uint8)
    pos = encode_block(out, 0, np.array([2, 2]), np.array([0, 0]), m.cum, m.off, m.n, m.shift)
    assert "".join(map(str, out[:pos])) == "0" + "0" + "01"
    assert list(m.cum[:4]) == [5, 4, 3, 0]


def python_counts_model(n, symbols):
    """Independent count model: counts from 1, halve (rounding up) when the total has reached
    MAX_FREQ before adding 1 (Witten-Neal-Cleary's order); returns counts and ideal bits."""
    c = [1] * n
    ideal = 0.0
    for k in symbols:
        ideal -= math.log2(c[k] / sum(c))
        if sum(c) >= MAX_FREQ:
            c = [(x + 1) // 2 for x in c]
        c[k] += 1
    return c, ideal


def test_halving_and_code_length_against_count_model():
    rng = np.random.default_rng(7)
    n = 37
    symbols = np.minimum(rng.geometric(0.35, size=40000) - 1, n - 1)  # skewed, > MAX_FREQ
    got, _, m = code([n], [symbols.tolist()], models=np.zeros(len(symbols), dtype=np.int64))
    counts, ideal = python_counts_model(n, symbols.tolist())
    cum = np.concatenate([np.cumsum(counts[::-1])[::-1], [0]])
    assert list(m.cum) == list(cum)  # the same counts after several halvings
    # An integer arithmetic coder is within a few bits plus a tiny per-symbol loss of ideal.
    assert ideal <= len(got) <= ideal * 1.002 + 4


def test_round_trip_blocks_and_large_alphabets():
    rng = np.random.default_rng(3)
    sizes = [1, 2, 121, MAX_SYMBOLS + 5, 600001]  # the last two are split (fixed low bits)
    blocks = [[int(rng.integers(0, s)) for s in sizes] for _ in range(300)]
    bits, ends, enc_models = code(sizes, blocks)
    assert (enc_models.shift[-2:] > 0).all()
    arr = np.array(list(map(int, bits)), dtype=np.uint8)
    dec = Models(np.array(sizes))
    pos = 0
    out = np.zeros(len(sizes), dtype=np.int64)
    for block, end in zip(blocks, ends, strict=True):
        pos = decode_block(arr, pos, len(arr), np.arange(len(sizes)), dec.cum, dec.off, dec.n,
                           dec.shift, out)
        assert pos == end  # the decoder finds where each block ends
        assert out.tolist() == block
    # cut the last block short: the decoder says so instead of reading garbage
    dec.reset()
    assert decode_block(arr, 0, ends[0] - 1, np.arange(len(sizes)), dec.cum, dec.off, dec.n,
                        dec.shift, out) == -1


def test_stuffing_prevents_start_code_emulation():
    rng = np.random.default_rng(11)
    for _ in range(50):
        # long zero runs on purpose
        bits = (rng.random(2000) < 0.02).astype(np.uint8)
        wire = stuff(bits)
        runs = np.diff(np.flatnonzero(np.concatenate([[1], wire, [1]])) ) - 1
        assert runs.max() <= 22
        data = pack_payload(bits)
        assert b"\x00\x00\x01" not in data
        back, where, bad = unpack_payload(data)
        assert bad == -1
        n = len(bits)
        assert np.array_equal(back[:n], bits)
        tail = back[n:]  # padding: 0 then 1s
        assert tail[0] == 0 and tail[1:].all() and len(tail) <= 8


def test_missing_stuffing_bit_is_reported():
    wire = np.zeros(30, dtype=np.uint8)  # 22 zeros and no stuffed 1
    _, _, bad = unpack_payload(np.packbits(np.concatenate([wire, np.ones(2, np.uint8)])))
    assert bad == 22


def test_split_segments_brute_force():
    data = (b"xx" + start_code(0xBA) + b"ab" + start_code(0xB2) + start_code(0xB1) + b"\x00\x00")
    garbage, segs = split_segments(data)
    brute = [i for i in range(len(data) - 3) if data[i:i + 3] == b"\x00\x00\x01"]
    assert garbage == 2
    assert [s.offset for s in segs] == brute
    assert [(s.code, s.payload) for s in segs] == [(0xBA, b"ab"), (0xB2, b""), (0xB1, b"\x00\x00")]


def test_bit_writer_reader():
    w = BitWriter(8)
    w.put(5, 3)
    w.put(0x1234, 16)
    w.put(1, 1)
    r = BitReader(w.bits())
    assert (r.get(3), r.get(16), r.get(1)) == (5, 0x1234, 1)
    with pytest.raises(EOFError):
        r.get(1)
    with pytest.raises(ValueError):
        w.put(8, 3)
