"""The 16-bit adaptive arithmetic coder of the MPEG-4 FAP stream (numba kernels).

An integer coder of the Witten-Neal-Cleary type as in the reference FBA codec
(``shared/reference/coding/fap_coding.md`` §2): code values 0..65535, quarter points
16384 / 32768 / 49152; one adaptive frequency model per coded quantity. Cumulative counts
are stored in descending order (``cum[0]`` = total, ``cum[n]`` = 0; symbol ``k`` owns
``[cum[k+1], cum[k])``). Coding symbol ``k`` on ``[low, high]``::

    range = high - low + 1
    high  = low + range * cum[k] // cum[0] - 1
    low   = low + range * cum[k+1] // cum[0]

then renormalise (emit 0 if high < half; emit 1 and subtract half if low >= half; count a
pending opposite bit and subtract a quarter if q1 <= low and high < q3; double). A block
(visemes, expressions, low-level FAPs) ends with a flush: one more pending bit, then 0 if
low < q1 else 1 -- two bits in all, which lets the decoder find where the block ended (its
16-bit look-ahead minus 14).

Models start uniform (all counts 1), are rebuilt at every intra frame, add 1 to the coded
symbol's count, and halve all counts (rounding up) when the total has reached
:data:`MAX_FREQ` = 16383 -- checked *before* the increment, as in Witten-Neal-Cleary's
``update_model`` (the reference says only "halved when the total reaches 16383"; the order
is tested in ``tests/unit/test_coding_arith.py``).

Alphabets larger than :data:`MAX_SYMBOLS` (possible at fap_quant 0 or with ranges beyond the
standard's) are split: the high part of the symbol index is coded adaptively and the
``shift`` low bits each with a fixed 1/2 : 1/2 model (exactly one bit each). The reference
codec has no such case (its alphabets are at most 3721 symbols); this keeps every total
below MAX_FREQ.
"""

from __future__ import annotations

import numba as nb
import numpy as np

TOP = 65535
Q1 = 16384
HALF = 32768
Q3 = 49152
#: Largest total count of a model (the counts are halved when it is reached).
MAX_FREQ = 16383
#: Largest adaptive alphabet; bigger alphabets code their low bits with a fixed model.
MAX_SYMBOLS = 4096
#: Bits a block's flush adds after the last symbol.
FLUSH_BITS = 2


class Models:
    """Adaptive frequency models for a list of alphabets, in one flat array.

    Parameters
    ----------
    sizes
        Alphabet size of each model (>= 1).

    Attributes
    ----------
    off, n, shift
        Per model: offset of its counts in :attr:`cum`, adaptive alphabet size, number of
        low bits coded with the fixed model.
    cum
        Descending cumulative counts, ``n + 1`` entries per model.
    """

    def __init__(self, sizes: np.ndarray) -> None:
        sizes = np.asarray(sizes, dtype=np.int64)
        if (sizes < 1).any():
            raise ValueError("every alphabet needs at least one symbol")
        shift = np.zeros(len(sizes), dtype=np.int64)
        n = sizes.copy()
        while (n > MAX_SYMBOLS).any():
            big = n > MAX_SYMBOLS
            shift[big] += 1
            n = -(-sizes // (1 << shift))
        self.sizes = sizes
        self.n = n
        self.shift = shift
        self.off = np.concatenate([[0], np.cumsum(n + 1)[:-1]]).astype(np.int64)
        self.cum = np.zeros(int((n + 1).sum()), dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """All counts 1 (what an intra frame does)."""
        _reset(self.cum, self.off, self.n)

    def __len__(self) -> int:
        return len(self.n)


@nb.njit(cache=True)
def _reset(cum, off, n):
    for m in range(len(n)):
        o = off[m]
        for k in range(n[m] + 1):
            cum[o + k] = n[m] - k


@nb.njit(cache=True, inline="always")
def _update(cum, o, n, k):
    if cum[o] >= MAX_FREQ:
        acc = 0
        prev = 0
        for j in range(n - 1, -1, -1):
            f = cum[o + j] - prev
            prev = cum[o + j]
            acc += (f + 1) // 2
            cum[o + j] = acc
    for j in range(k + 1):
        cum[o + j] += 1


# -- encoder ---------------------------------------------------------------------------
# st = [low, high, pending, pos]


@nb.njit(cache=True, inline="always")
def _emit(st, out, bit):
    p = st[3]
    out[p] = bit
    p += 1
    while st[2] > 0:
        out[p] = 1 - bit
        p += 1
        st[2] -= 1
    st[3] = p


@nb.njit(cache=True, inline="always")
def _encode_interval(st, out, c_hi, c_lo, tot):
    low = st[0]
    high = st[1]
    rng = high - low + 1
    high = low + rng * c_hi // tot - 1
    low = low + rng * c_lo // tot
    while True:
        if high < HALF:
            _emit(st, out, 0)
        elif low >= HALF:
            _emit(st, out, 1)
            low -= HALF
            high -= HALF
        elif low >= Q1 and high < Q3:
            st[2] += 1
            low -= Q1
            high -= Q1
        else:
            break
        low = 2 * low
        high = 2 * high + 1
    st[0] = low
    st[1] = high


@nb.njit(cache=True, inline="always")
def _encode_symbol(st, out, cum, off, n, shift, m, index):
    o = off[m]
    s = shift[m]
    k = index >> s
    _encode_interval(st, out, cum[o + k], cum[o + k + 1], cum[o])
    _update(cum, o, n[m], k)
    for b in range(s - 1, -1, -1):
        bit = (index >> b) & 1
        _encode_interval(st, out, 2 - bit, 1 - bit, 2)


@nb.njit(cache=True)
def encode_block(out, pos, index, models, cum, off, n, shift):
    """Code ``index[j]`` with model ``models[j]`` for all j, then flush.

    Parameters
    ----------
    out
        uint8 bit buffer, written from ``pos`` (room must be there: at most
        ``16 + 15 + shift`` bits per symbol plus the flush).
    index
        Symbol indices (0-based within each model's alphabet).

    Returns
    -------
    int
        The position after the block.
    """
    st = np.empty(4, dtype=np.int64)
    st[0] = 0
    st[1] = TOP
    st[2] = 0
    st[3] = pos
    for j in range(len(models)):
        _encode_symbol(st, out, cum, off, n, shift, models[j], index[j])
    st[2] += 1
    if st[0] < Q1:
        _emit(st, out, 0)
    else:
        _emit(st, out, 1)
    return st[3]


# -- decoder ---------------------------------------------------------------------------
# bits beyond `end` read as 0


@nb.njit(cache=True, inline="always")
def _bit(bits, p, end):
    return bits[p] if p < end else 0


@nb.njit(cache=True, inline="always")
def _narrow(low, high, value, p, bits, end, c_hi, c_lo, tot):
    rng = high - low + 1
    high = low + rng * c_hi // tot - 1
    low = low + rng * c_lo // tot
    while True:
        if high < HALF:
            pass
        elif low >= HALF:
            value -= HALF
            low -= HALF
            high -= HALF
        elif low >= Q1 and high < Q3:
            value -= Q1
            low -= Q1
            high -= Q1
        else:
            break
        low = 2 * low
        high = 2 * high + 1
        value = 2 * value + _bit(bits, p, end)
        p += 1
    return low, high, value, p


@nb.njit(cache=True, inline="always")
def _decode_symbol(low, high, value, p, bits, end, cum, off, n, shift, m):
    # The decoder state travels as scalars (no per-block array): this is the hot loop.
    o = off[m]
    nm = n[m]
    tot = cum[o]
    rng = high - low + 1
    t = ((value - low + 1) * tot - 1) // rng
    lo = 0
    hi = nm - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if cum[o + mid + 1] > t:
            lo = mid + 1
        else:
            hi = mid
    k = lo
    low, high, value, p = _narrow(low, high, value, p, bits, end, cum[o + k], cum[o + k + 1],
                                  tot)
    _update(cum, o, nm, k)
    index = k
    for _ in range(shift[m]):
        rng = high - low + 1
        t = ((value - low + 1) * 2 - 1) // rng
        bit = 0 if t >= 1 else 1
        low, high, value, p = _narrow(low, high, value, p, bits, end, 2 - bit, 1 - bit, 2)
        index = 2 * index + bit
    return index, low, high, value, p


@nb.njit(cache=True)
def decode_block(bits, pos, end, models, cum, off, n, shift, out):
    """Decode one symbol per entry of ``models`` into ``out``; the inverse of :func:`encode_block`.

    Returns
    -------
    int
        The position after the block (after its two flush bits), or -1 when the block runs
        past ``end`` (a truncated stream).
    """
    out2 = out.reshape((1, len(out)))
    return decode_row(bits, pos, end, models, 0, len(models), cum, off, n, shift, out2, 0)


@nb.njit(cache=True, inline="always")
def decode_row(bits, pos, end, models, c0, c1, cum, off, n, shift, out, row):
    """:func:`decode_block` for columns ``c0:c1`` of ``models``, into ``out[row, c0:c1]``
    (no array views: the P-frame loop calls it for every block of every frame)."""
    v = 0
    for i in range(16):
        v = 2 * v + _bit(bits, pos + i, end)
    low = 0
    high = TOP
    p = pos + 16
    for j in range(c0, c1):
        out[row, j], low, high, v, p = _decode_symbol(low, high, v, p, bits, end, cum, off, n,
                                                      shift, models[j])
    after = p - 16 + FLUSH_BITS
    if after > end:
        return -1
    return after
