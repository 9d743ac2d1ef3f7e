"""What the page's *Say* panel does without the web: an utterance as frames, sound and marks.

The panel (:mod:`workbench.app.panels.say`) speaks a text with :func:`workbench.speech.say`
and keeps the :class:`~workbench.speech.say.Utterance`. The browser plays its sound in an
HTML audio element (the WAV sent as a ``data:`` URL, :func:`wav_data_url`); the audio
element is the clock: the page asks for the frame due at its current time
(:func:`frame_at`), and the panel poses the face with that frame's FAPs
(:func:`frame_faps`). :func:`phoneme_marks` places the phonemes along the scrub bar.
"""

from __future__ import annotations

import base64
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from workbench.animation.fap import FIRST_LOW_LEVEL, FapFrame
from workbench.errors import WorkbenchError

#: Languages the panel offers: value -> label (keys of :data:`workbench.speech.say.LANGUAGES`).
LANGUAGES = {"en": "English", "zh": "Mandarin (汉字 or pinyin)"}
#: The expressions a speaker may wear (FAP 2 names; "none" for speech alone).
EXPRESSIONS = ("none", "joy", "sadness", "anger", "fear", "disgust", "surprise")


def expression_spec(name: str | None, intensity: float | int) -> str | None:
    """The ``NAME:INTENSITY`` text :func:`workbench.speech.say` reads (``None``: no expression).

    Parameters
    ----------
    name
        One of :data:`EXPRESSIONS` (``"none"`` or empty for none).
    intensity
        0..63, FAP 2's intensity scale.

    Raises
    ------
    WorkbenchError
        An intensity outside 0..63 or not a number.
    """
    if not name or name == "none":
        return None
    try:
        level = round(float(intensity))
    except (TypeError, ValueError):
        raise WorkbenchError(f"expression intensity {intensity!r}: give 0..63") from None
    if not 0 <= level <= 63:
        raise WorkbenchError(f"expression intensity {intensity!r}: give 0..63")
    return f"{name}:{level}"


def frame_at(seconds: float, fps: float, n_frames: int) -> int:
    """Index of the frame shown at audio time ``seconds``.

    Frame ``k`` is presented from ``k / fps`` until the next one (as the MP4 that
    ``facewb say`` writes shows it), so the index is ``floor(seconds * fps)``, clamped to
    ``0 .. n_frames - 1``; a time that is not a finite number shows frame 0.
    """
    if n_frames <= 0:
        raise WorkbenchError("the utterance has no frames")
    t = float(seconds) if seconds is not None else 0.0
    if not np.isfinite(t):
        t = 0.0
    # a time a float step short of a frame boundary belongs to the frame starting there
    k = int(np.floor(t * fps + 1e-6))
    return min(max(k, 0), n_frames - 1)


def frame_faps(frame: FapFrame) -> dict[int, float]:
    """The low-level FAP values a frame sets, by FAP number (FAPU, AU for rotations)."""
    return {int(k): float(frame.values[k]) for k in np.flatnonzero(frame.mask)
            if k >= FIRST_LOW_LEVEL}


def wav_bytes(utterance) -> bytes:
    """The utterance's sound as the WAV file :meth:`Utterance.write_wav` writes."""
    with tempfile.TemporaryDirectory(prefix="facewb-say-") as tmp:
        return utterance.write_wav(Path(tmp) / "say.wav").read_bytes()


def wav_data_url(utterance) -> str:
    """The utterance's sound as a ``data:audio/wav;base64,...`` URL for an audio element."""
    return "data:audio/wav;base64," + base64.b64encode(wav_bytes(utterance)).decode("ascii")


def phoneme_marks(utterance) -> list[dict[str, Any]]:
    """The spoken phonemes placed on the frames, for labels along the scrub bar.

    Returns
    -------
    list of dict
        One per phoneme that is not a pause: ``phoneme``, ``viseme`` (MPEG-4 viseme
        number), ``start_ms``, ``end_ms`` and ``frame``, the frame shown at the phoneme's
        centre (:func:`frame_at`); Mandarin ones carry ``syllable`` (with its tone) and
        ``group`` (the seed paper's initial / final group) too.
    """
    n = len(utterance.values)
    marks = []
    for row, unit in zip(utterance.phoneme_rows(), utterance.units, strict=True):
        if unit.is_pause:
            continue
        mark = {k: row[k] for k in ("phoneme", "viseme", "start_ms", "end_ms", "syllable",
                                    "group")
                if k in row}
        mark["frame"] = frame_at(unit.centre_ms / 1000.0, utterance.fps, n)
        marks.append(mark)
    return marks
