"""Runs of predicted (P) frames as numba kernels: the hot loop of the FAP stream.

A P frame is ``is_intra`` (1 bit, 0), ``fba_object_mask`` (2 bits, ``01`` = FAPs),
``skip_frames`` (1 bit; when 1, the number of frames skipped in 4-bit chunks, a chunk of 15
meaning "add 15 and read another"), then its blocks: each block is a run of arithmetic-coded
symbols (:func:`workbench.coding.arith.encode_block`) followed by a few raw flag bits
(``viseme_def``; ``init_face`` and ``expression_def``). Which blocks and models a frame has
is fixed by the last intra frame, so a whole run is coded and decoded by one call.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from workbench.coding.arith import decode_row, encode_block
from workbench.coding.bits import is_padding

#: Status of :func:`decode_p_run`.
END = 0  # padding before the next start code reached
INTRA = 1  # an intra frame starts here (is_intra = 1)
BAD_OBJECT_MASK = 2  # fba_object_mask is not 01 (FAPs)
TRUNCATED = 3  # the payload ends inside a frame
FULL = 4  # the output arrays are full; call again
BAD_SKIP = 5  # skip_frames runs past MAX_SKIP

#: Largest skip_frames value the decoder accepts (a corrupt chunk chain stops here).
MAX_SKIP = 1 << 24

STATUS_TEXT = {
    BAD_OBJECT_MASK: ("fba_object_mask 01 (FAPs)", "another value"),
    TRUNCATED: ("the rest of the frame", "the end of the payload"),
    BAD_SKIP: (f"skip_frames below {MAX_SKIP}", "a longer chain of chunks"),
}


@nb.njit(cache=True, inline="always")
def put_skip(out, p, skip):
    """Write the ``skip_frames`` field; returns the new position."""
    if skip == 0:
        out[p] = 0
        return p + 1
    out[p] = 1
    p += 1
    while True:
        c = skip if skip < 15 else 15
        for i in range(4):
            out[p + i] = (c >> (3 - i)) & 1
        p += 4
        skip -= c
        if c < 15:
            return p


@nb.njit(cache=True)
def encode_p_run(out, pos, skips, index, raw, models, blk_cols, blk_raw, cum, off, n, shift):
    """Code P frames ``f = 0..len(skips)-1``.

    Parameters
    ----------
    out
        uint8 bit buffer (room must be there), written from ``pos``.
    skips
        Frames skipped before each frame.
    index
        (frames, columns) symbol indices within each column's P alphabet.
    raw
        (frames, raw bits) the flag bits.
    models
        Model of each column.
    blk_cols, blk_raw
        (blocks + 1) boundaries of each block's columns and raw bits.

    Returns
    -------
    numpy.ndarray
        Positions: frame ``f`` occupies ``[starts[f], starts[f + 1])``.
    """
    starts = np.empty(len(skips) + 1, dtype=np.int64)
    p = pos
    for f in range(len(skips)):
        starts[f] = p
        out[p] = 0
        out[p + 1] = 0
        out[p + 2] = 1
        p = put_skip(out, p + 3, skips[f])
        for b in range(len(blk_cols) - 1):
            c0 = blk_cols[b]
            c1 = blk_cols[b + 1]
            if c1 > c0:
                p = encode_block(out, p, index[f, c0:c1], models[c0:c1], cum, off, n, shift)
            for r in range(blk_raw[b], blk_raw[b + 1]):
                out[p] = raw[f, r]
                p += 1
    starts[len(skips)] = p
    return starts


@nb.njit(cache=True)
def decode_p_run(bits, pos, end, models, blk_cols, blk_raw, cum, off, n, shift,
                 out_index, out_raw, out_skip, out_pos):
    """Decode P frames from ``pos`` until padding, an intra frame, an error or full arrays.

    Returns
    -------
    (int, int, int)
        Frames decoded ``k`` (rows ``0..k-1`` of the outputs, ``out_pos[0..k]`` their
        start positions and the end of the last), the position reached and the status
        (:data:`END`, :data:`INTRA`, :data:`FULL` or an error code; on an error the
        position is where the failing frame starts).
    """
    cap = len(out_skip)
    k = 0
    p = pos
    while True:
        out_pos[k] = p
        if is_padding(bits, p, end):
            return k, p, END
        if k == cap:
            return k, p, FULL
        if p + 4 > end:
            return k, p, TRUNCATED
        if bits[p] == 1:
            return k, p, INTRA
        if bits[p + 1] != 0 or bits[p + 2] != 1:
            return k, p, BAD_OBJECT_MASK
        q = p + 3
        skip = 0
        if bits[q] == 1:
            q += 1
            while True:
                if q + 4 > end:
                    return k, p, TRUNCATED
                c = 8 * bits[q] + 4 * bits[q + 1] + 2 * bits[q + 2] + bits[q + 3]
                q += 4
                skip += c
                if c < 15:
                    break
                if skip > MAX_SKIP:
                    return k, p, BAD_SKIP
        else:
            q += 1
        out_skip[k] = skip
        for b in range(len(blk_cols) - 1):
            c0 = blk_cols[b]
            c1 = blk_cols[b + 1]
            if c1 > c0:
                q = decode_row(bits, q, end, models, c0, c1, cum, off, n, shift, out_index, k)
                if q < 0:
                    return k, p, TRUNCATED
            r0 = blk_raw[b]
            r1 = blk_raw[b + 1]
            if q + (r1 - r0) > end:
                return k, p, TRUNCATED
            for r in range(r0, r1):
                out_raw[k, r] = bits[q]
                q += 1
        p = q
        k += 1


@nb.njit(cache=True)
def quantise_predict(x, step):
    """The reference quantiser with prediction from the previous reconstruction.

    Parameters
    ----------
    x
        (frames, columns) values (FAPU, or the viseme/expression fields); row 0 is the
        intra frame.
    step
        (columns,) quantisation step of each column (> 0).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        int64 symbols: the level of row 0 and, after it, the level of each residual
        ``x[t] - recon[t-1]``; and the float64 reconstruction (sum of ``level x step``).
        The quantiser (reference codec): level 0 if ``|v| <= step/2``, else
        ``floor((|v| + step/2) / step)`` with the sign of ``v``.
    """
    nf, nc = x.shape
    sym = np.zeros((nf, nc), dtype=np.int64)
    rec = np.zeros((nf, nc), dtype=np.float64)
    for c in range(nc):
        s = step[c]
        prev = 0.0
        for t in range(nf):
            v = x[t, c] - prev
            a = abs(v)
            if a <= s / 2:
                lev = 0
            else:
                lev = int(np.floor((a + s / 2) / s))
                if v < 0:
                    lev = -lev
            sym[t, c] = lev
            prev = prev + lev * s
            rec[t, c] = prev
    return sym, rec
