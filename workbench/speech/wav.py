"""16-bit mono PCM WAV files (the synthesised speech), written atomically."""

from __future__ import annotations

import os
import wave
from pathlib import Path

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import ParseError


def write_wav(path: str | os.PathLike[str], audio: np.ndarray, sample_rate: int) -> Path:
    """Write int16 mono samples as a WAV file (temporary file, then renamed).

    Parameters
    ----------
    path
        Destination.
    audio
        (n,) samples; converted to little-endian int16.
    sample_rate
        Samples per second.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    samples = np.asarray(audio).astype("<i2", copy=False)
    with atomic_write(path, "wb") as fh, wave.open(fh, "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(int(sample_rate))
        w.writeframes(samples.tobytes())
    return path


def read_wav(path: str | os.PathLike[str]) -> tuple[np.ndarray, int]:
    """Read a 16-bit mono WAV file: ``(samples int16, sample_rate)``.

    Raises
    ------
    ParseError
        Not a WAV file, or not 16-bit mono.
    """
    try:
        with wave.open(str(path), "rb") as w:
            if w.getnchannels() != 1 or w.getsampwidth() != 2:
                raise ParseError(path, None, "16-bit mono PCM",
                                 f"{w.getnchannels()} channels x {8 * w.getsampwidth()} bit")
            data = w.readframes(w.getnframes())
            rate = w.getframerate()
    except (wave.Error, EOFError) as exc:
        raise ParseError(path, None, "a WAV file", str(exc)) from None
    return np.frombuffer(data, dtype="<i2").astype(np.int16), rate
