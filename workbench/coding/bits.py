"""Bits of the FBA stream: start codes, emulation prevention, payload segments.

A coded stream is a sequence of 32-bit start codes (``00 00 01 xx``), each followed by a
payload. Inside the coder a payload is an array of *logical* bits (``uint8`` 0/1, one per
element); on the wire it is *stuffed*: after 22 consecutive 0 bits a 1 bit is inserted, so
that no payload contains the 23 zeros of a start code prefix and a byte scan for
``00 00 01`` finds exactly the start codes. A payload ends with ``next_start_code`` padding:
one 0 bit, then 1 bits up to the next byte boundary.

Sources (``shared/reference/mpeg4/fap_file_format.md`` §4.1): the visage copy of the
reference codec stuffs only the arithmetic coder's output (``bit_in_psc_layer``); here every
payload bit (headers, raw flag bits and arithmetic code alike) passes through the stuffing
layer, which is a superset of that rule and guarantees that header fields cannot emulate a
start code either (tested in ``tests/unit/test_coding_bits.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

#: Zero bits after which a 1 is stuffed (the start code prefix has 23).
ZERO_RUN = 22

#: Start code prefix (three bytes) and the start code values of the FBA stream.
PREFIX = b"\x00\x00\x01"
OBJECT_START = 0xBA  # fba_object_start_code
PLANE_START = 0xBB  # fba_object_plane_start_code (optional before a frame; always before intra)
USER_DATA = 0xB2  # user_data_start_code
SEQUENCE_END = 0xB1  # visual_object_sequence_end_code

START_CODE_NAMES = {OBJECT_START: "FBA object start", PLANE_START: "FBA object plane start",
                    USER_DATA: "user data", SEQUENCE_END: "end of sequence"}


def start_code(value: int) -> bytes:
    """The four bytes of start code ``value`` (``0xBA`` -> ``00 00 01 BA``)."""
    return PREFIX + bytes([value])


@nb.njit(cache=True)
def _stuff(bits: np.ndarray) -> np.ndarray:
    out = np.empty(len(bits) + len(bits) // ZERO_RUN + 1, dtype=np.uint8)
    n = 0
    run = 0
    for b in bits:
        out[n] = b
        n += 1
        if b:
            run = 0
        else:
            run += 1
            if run == ZERO_RUN:
                out[n] = 1
                n += 1
                run = 0
    return out[:n]


@nb.njit(cache=True)
def _destuff(bits: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    # Returns the logical bits, the wire index of each, and the wire index of the first
    # bad stuffing bit (a 0 where a stuffed 1 must be), or -1.
    out = np.empty(len(bits), dtype=np.uint8)
    where = np.empty(len(bits), dtype=np.int64)
    n = 0
    run = 0
    i = 0
    bad = -1
    while i < len(bits):
        b = bits[i]
        out[n] = b
        where[n] = i
        n += 1
        i += 1
        if b:
            run = 0
        else:
            run += 1
            if run == ZERO_RUN:
                if i < len(bits) and bits[i] == 0 and bad < 0:
                    bad = i
                i += 1  # the stuffed 1
                run = 0
    return out[:n], where[:n], bad


def stuff(bits: np.ndarray) -> np.ndarray:
    """Insert a 1 after every run of 22 zeros (logical bits -> wire bits)."""
    return _stuff(np.ascontiguousarray(bits, dtype=np.uint8))


def pack_payload(bits: np.ndarray) -> bytes:
    """Logical payload bits -> stuffed, ``next_start_code``-padded bytes.

    The padding is one 0 bit (stuffed like payload) and then 1 bits to the byte boundary.
    """
    wire = stuff(np.append(np.asarray(bits, dtype=np.uint8), np.uint8(0)))
    pad = (-len(wire)) % 8
    if pad:
        wire = np.concatenate([wire, np.ones(pad, dtype=np.uint8)])
    return np.packbits(wire).tobytes()


def unpack_payload(data: bytes | np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Wire payload bytes -> ``(logical bits, wire bit index of each, bad stuffing index)``.

    The third item is the wire bit index of the first place where a stuffed 1 was due and a
    0 was found (a corrupt payload), or -1. Padding stays in the logical bits; the decoder
    recognises it (:func:`is_padding`).
    """
    wire = np.unpackbits(np.frombuffer(bytes(data), dtype=np.uint8))
    return _destuff(wire)


@nb.njit(cache=True)
def is_padding(bits: np.ndarray, pos: int, end: int) -> bool:
    """True when ``bits[pos:end]`` is ``next_start_code`` padding (``0 1*``, at most 8 bits)
    or empty."""
    n = end - pos
    if n == 0:
        return True
    if n > 8 or bits[pos] != 0:
        return False
    for i in range(pos + 1, end):
        if bits[i] != 1:
            return False
    return True


@dataclass(frozen=True)
class Segment:
    """One start code and its payload in a coded stream.

    Attributes
    ----------
    code
        The start code value (``0xBA``, ``0xBB``, ``0xB2``, ``0xB1``, or anything else found).
    offset
        Byte offset of the start code in the stream.
    payload
        The bytes up to the next start code (still stuffed and padded).
    """

    code: int
    offset: int
    payload: bytes

    @property
    def payload_offset(self) -> int:
        """Byte offset of the first payload byte."""
        return self.offset + 4


def split_segments(data: bytes) -> tuple[int, list[Segment]]:
    """Cut a stream at its start codes.

    Returns
    -------
    (int, list of Segment)
        The number of bytes before the first start code (garbage, 0 in a clean stream) and
        the segments in stream order. A start code cut off by the end of the data is not a
        segment (its bytes are the previous payload's tail).
    """
    data = bytes(data)
    starts = []
    i = data.find(PREFIX)
    while i >= 0 and i + 3 < len(data):
        starts.append(i)
        i = data.find(PREFIX, i + 3)
    segments = []
    for k, s in enumerate(starts):
        e = starts[k + 1] if k + 1 < len(starts) else len(data)
        segments.append(Segment(data[s + 3], s, data[s + 4:e]))
    return (starts[0] if starts else len(data)), segments


class BitWriter:
    """Logical payload bits, written MSB first into a growing ``uint8`` array.

    The arithmetic coder kernels write into :attr:`buf` directly from :attr:`pos`
    (:meth:`reserve` makes room first).
    """

    def __init__(self, size: int = 1024) -> None:
        self.buf = np.zeros(max(size, 64), dtype=np.uint8)
        self.pos = 0

    def reserve(self, n: int) -> None:
        """Make room for ``n`` more bits."""
        need = self.pos + n
        if need > len(self.buf):
            grown = np.zeros(max(need, 2 * len(self.buf)), dtype=np.uint8)
            grown[: self.pos] = self.buf[: self.pos]
            self.buf = grown

    def put(self, value: int, nbits: int) -> None:
        """Write the ``nbits`` low bits of ``value``, most significant first."""
        value = int(value)
        if value < 0 or value >> nbits:
            raise ValueError(f"{value} does not fit in {nbits} bits")
        self.reserve(nbits)
        for i in range(nbits):
            self.buf[self.pos + i] = (value >> (nbits - 1 - i)) & 1
        self.pos += nbits

    def bits(self) -> np.ndarray:
        """The bits written so far (a view)."""
        return self.buf[: self.pos]


#: bytes 0/1 -> ASCII "0"/"1" (BitReader parses fields with int(text, 2)).
_ASCII = bytes.maketrans(b"\x00\x01", b"01")


class BitReader:
    """Reads fixed-length fields from logical bits ``bits[pos:end]``.

    Reading past ``end`` raises :class:`EOFError` (the caller names the byte and frame).
    """

    def __init__(self, bits: np.ndarray, pos: int = 0, end: int | None = None) -> None:
        self.end = len(bits) if end is None else end
        self.text = np.asarray(bits[: self.end], dtype=np.uint8).tobytes().translate(_ASCII)
        self.pos = pos

    def get(self, nbits: int) -> int:
        """The next ``nbits`` as an unsigned integer, most significant first."""
        if self.pos + nbits > self.end:
            raise EOFError
        v = int(self.text[self.pos: self.pos + nbits], 2) if nbits else 0
        self.pos += nbits
        return v
