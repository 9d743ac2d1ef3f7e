"""Text -> a talking face's FAP stream and audio: the speech pipeline and :func:`say`.

Steps (one function each):

1. :func:`phonemes` — espeak-ng speaks the text (:mod:`.tts`) and the phonemes become
   timed units: MPEG-4 visemes for English (:mod:`.english`), the seed paper's Mandarin
   groups for Chinese (:mod:`.mandarin`).
2. :func:`segments` — each unit becomes a timed target: its mouth shape's FAP values (the
   workbench viseme library for English, ``mandarin_shapes.csv`` for Mandarin) and its
   co-articulation class.
3. :func:`speech_tracks` — the targets are joined by dominance blending (or by plain linear
   ramps) at the output frame rate, then the lips are closed at every /p b m/ centre with
   the closed-lips values solved on the model (:mod:`.closure`).
4. :func:`with_expression` — an optional expression (FAP 2 semantics: one of the six
   primary expressions and an intensity 0..63) is laid on top: the lips, jaw and tongue
   follow speech, the mouth corners add both, the rest of the face is the expression's.

:func:`say` runs them and returns an :class:`Utterance`: FAP frames (low-level FAPs in
FAPU, every frame setting the same FAPs), the audio and the timing, with writers for
``.fap`` and WAV.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import ExpressionParam, FapFrame, FapStream
from workbench.animation.fapfile import write_fap
from workbench.errors import WorkbenchError
from workbench.model import FaceModel
from workbench.speech import coarticulation as co
from workbench.speech.closure import closed_lips
from workbench.speech.english import english_units
from workbench.speech.mandarin import mandarin_shapes, mandarin_units_timed, read_text
from workbench.speech.tts import Synthesis, synthesize
from workbench.speech.units import TimedUnit
from workbench.speech.wav import write_wav

#: Languages: name -> (language family, espeak-ng voice). ``zh`` picks its voice by the text.
LANGUAGES: dict[str, tuple[str, str | None]] = {
    "en": ("en", "en"),
    "en-us": ("en", "en-us"),
    "zh": ("zh", None),
    "cmn": ("zh", None),
}
#: FAPs whose speech value replaces the expression's (lips, jaw, tongue).
SPEECH_OWNED = tuple(f for ch in ("open", "jaw", "protrusion", "tongue")
                     for f in co.CHANNELS[ch])
#: FAPs where speech and expression add (the mouth corners: a smile while talking).
SHARED = co.CHANNELS["width"]
#: Silence the stream ends with (ms): the audio is padded so that the face relaxes to neutral
#: after the last phoneme even when espeak-ng stops right after it.
TAIL_MS = 200.0
#: Longest text accepted, characters (espeak-ng itself has no limit; this keeps the FAP
#: stream of one call in memory comfortably).
MAX_TEXT = 20000


class SpeechError(WorkbenchError):
    """Text, language, frame rate or expression that cannot be spoken (one clear line)."""


def _language(lang: str) -> tuple[str, str | None]:
    key = lang.strip().lower()
    if key not in LANGUAGES:
        raise SpeechError(f"unsupported language {lang!r} (one of {', '.join(LANGUAGES)})")
    return LANGUAGES[key]


def _check_text(text: str) -> str:
    if not isinstance(text, str) or not text.strip():
        raise SpeechError("empty text: give something to say")
    if len(text) > MAX_TEXT:
        raise SpeechError(f"text of {len(text)} characters is longer than {MAX_TEXT}; "
                          "split it into utterances")
    return text.strip()


def phonemes(text: str, lang: str = "en", rate: int | None = None
             ) -> tuple[list[TimedUnit], Synthesis]:
    """Speak ``text`` and time its phonemes.

    Parameters
    ----------
    text
        English text, Chinese characters, or pinyin (``ni3 hao3``) for ``lang="zh"``.
    lang
        ``"en"``, ``"en-us"`` or ``"zh"`` (alias ``"cmn"``).
    rate
        Speaking rate, words per minute (espeak-ng's 175 when ``None``).

    Returns
    -------
    (units, synthesis)
        Timed units in time order (:class:`~workbench.speech.units.TimedUnit`, ms) and
        the espeak-ng output (audio, phoneme events).

    Raises
    ------
    SpeechError
        Empty text, an unsupported language, or text with nothing to speak.
    MandarinError
        Mandarin text with characters pypinyin cannot read.
    TtsError
        espeak-ng or its voice failed to load.
    """
    text = _check_text(text)
    family, voice = _language(lang)
    if family == "zh":
        syllables, voice, spoken = read_text(text)
        if not syllables:
            raise SpeechError(f"nothing to speak in {text!r} (no Chinese syllables)")
        synthesis = synthesize(spoken, voice, rate)
        units = mandarin_units_timed(synthesis, syllables)
    else:
        synthesis = synthesize(text, voice, rate)
        units = english_units(synthesis, us=voice == "en-us")
    if not any(not u.is_pause for u in units):
        raise SpeechError(f"nothing to speak in {text!r} (espeak-ng found no phonemes)")
    return units, synthesis


def shape_of(unit: TimedUnit) -> np.ndarray:
    """The (69,) FAP values (FAPU / AU) of a unit's mouth shape.

    English shapes (and pauses) are visemes of the workbench library
    (:func:`workbench.mpeg4.viseme_matrix`); Mandarin ones are groups of
    ``mandarin_shapes.csv``.
    """
    if unit.shape.isdigit():
        return mpeg4.viseme_matrix()[int(unit.shape)]
    return mandarin_shapes()[unit.shape]


def segments(units: Sequence[TimedUnit], duration_ms: float) -> list[co.Segment]:
    """Timed targets of the units, plus neutral pauses before and after the speech.

    The leading and trailing silences of the audio (and beyond, for the blend's window)
    are pauses, so the face starts and ends neutral.
    """
    table = co.dominance_table()
    out = [co.Segment(u.start_ms, u.end_ms, shape_of(u), table[u.klass], u.is_pause,
                      co.pause_weight(u.end_ms - u.start_ms) if u.is_pause else 1.0)
           for u in units if u.end_ms > u.start_ms]
    neutral = np.zeros(co.SLOTS)
    first = min((u.start_ms for u in units), default=0.0)
    last = max((u.end_ms for u in units), default=0.0)
    out.insert(0, co.Segment(-co.WINDOW_MS, first, neutral, table["pause"], True))
    out.append(co.Segment(last, max(last, duration_ms) + co.WINDOW_MS, neutral,
                          table["pause"], True))
    return out


def speech_tracks(units: Sequence[TimedUnit], times_ms: np.ndarray, duration_ms: float,
                  closed: tuple[np.ndarray, np.ndarray] | None, fps: float,
                  coarticulation: bool = True) -> np.ndarray:
    """The speech FAP tracks sampled at ``times_ms``.

    Parameters
    ----------
    units
        Timed units (ms).
    times_ms
        (n,) frame times, ms.
    duration_ms
        Length of the audio, ms.
    closed
        The model's closed-lips ``(values, mask)`` (:func:`closed_lips`), or ``None`` to
        leave the lips as the blend makes them.
    fps
        Frame rate (the closure holds half a frame around each bilabial centre).
    coarticulation
        Dominance blending; ``False``: plain linear ramps between the targets.

    Returns
    -------
    numpy.ndarray
        (n, 69) FAP values, FAPU / AU; only :data:`coarticulation.SPEECH_FAPS` non-zero.
    """
    segs = segments(units, duration_ms)
    blend = co.dominance_blend if coarticulation else co.linear_ramps
    values = blend(segs, times_ms)
    keep = np.zeros(co.SLOTS, dtype=bool)
    keep[list(co.SPEECH_FAPS)] = True
    values[:, ~keep] = 0.0
    if closed is not None and closed[1].any():
        centres = [u.centre_ms for u in units if u.klass == "bilabial"]
        w = co.closure_weights(centres, times_ms, fps)
        values = co.apply_closure(values, w, closed[0], closed[1])
    return values


def parse_expression(text: str | None) -> ExpressionParam | None:
    """``"joy:40"`` (or ``"joy"``, intensity 63) -> an FAP 2 record; ``None`` passes.

    Raises
    ------
    SpeechError
        Unknown expression name or an intensity outside 0..63.
    """
    if text is None or not str(text).strip():
        return None
    name, _, level = str(text).partition(":")
    try:
        number = mpeg4.expression(name.strip()).number
        return ExpressionParam(number, int(level) if level.strip() else 63)
    except (WorkbenchError, ValueError) as exc:
        raise SpeechError(f"--expression {text!r}: {exc} (NAME[:INTENSITY 0-63], e.g. "
                          "joy:40)") from None


def with_expression(speech: np.ndarray, expression: ExpressionParam | None) -> np.ndarray:
    """Lay an expression on speech tracks: lips follow speech, the rest the expression.

    Parameters
    ----------
    speech
        (n, 69) speech FAP values.
    expression
        FAP 2 record (``select1`` at ``intensity1``; a second expression is added the same
        way), or ``None``.

    Returns
    -------
    numpy.ndarray
        (n, 69): speech on the lip / jaw / tongue FAPs, speech plus expression on the
        mouth corners, the expression elsewhere.
    """
    if expression is None:
        return speech
    from workbench.animation.motion import blend_expressions

    e = blend_expressions(expression.select1, expression.intensity1, expression.select2,
                          expression.intensity2)
    out = np.array(speech, dtype=np.float64)
    rest = np.ones(co.SLOTS, dtype=bool)
    rest[:3] = False
    rest[list(SPEECH_OWNED)] = False
    out[:, rest] += e[rest]
    return out


def with_tail(audio: np.ndarray, sample_rate: int, units: Sequence[TimedUnit]) -> np.ndarray:
    """The audio padded with silence so that it ends :data:`TAIL_MS` after the last phoneme.

    Parameters
    ----------
    audio
        (n,) int16 samples.
    sample_rate
        Samples per second.
    units
        The timed units (ms); pauses do not count as phonemes.

    Returns
    -------
    numpy.ndarray
        ``audio`` itself when it already ends in that much silence, else a padded copy.
    """
    last = max((u.end_ms for u in units if not u.is_pause), default=0.0)
    want = int(np.ceil((last + TAIL_MS) * sample_rate / 1000.0))
    if want <= len(audio):
        return audio
    return np.concatenate([audio, np.zeros(want - len(audio), dtype=audio.dtype)])


@functools.cache
def _ranges() -> tuple[np.ndarray, np.ndarray]:
    lo, hi = np.zeros(co.SLOTS), np.zeros(co.SLOTS)
    for f in mpeg4.faps()[2:]:
        lo[f.number], hi[f.number] = f.iframe_range
        if f.direction == "U":
            lo[f.number] = max(lo[f.number], 0.0)
    return lo, hi


def _frames(values: np.ndarray, mask: np.ndarray) -> tuple[FapFrame, ...]:
    return tuple(FapFrame(k, row * mask, mask) for k, row in enumerate(values))


@dataclass(frozen=True, eq=False)
class Utterance:
    """A spoken text on a face: FAP stream, audio and timing (what :func:`say` returns).

    Attributes
    ----------
    text, lang, voice
        What was said, the language key and the espeak-ng voice.
    fps
        Frame rate of :attr:`frames`.
    coarticulation
        Whether dominance blending was used (``False``: plain ramps).
    expression
        The FAP 2 record laid on top, or ``None``.
    units
        Timed phonemes (:class:`~workbench.speech.units.TimedUnit`), ms.
    times_ms
        (n,) presentation time of each frame, ``k * 1000 / fps``.
    values
        (n, 69) low-level FAP values of each frame (FAPU / AU, integers), index = FAP number.
    mask
        (69,) the FAPs every frame sets.
    audio
        (m,) int16 mono PCM.
    sample_rate
        Audio samples per second.
    """

    text: str
    lang: str
    voice: str
    fps: float
    coarticulation: bool
    expression: ExpressionParam | None
    units: tuple[TimedUnit, ...]
    times_ms: np.ndarray
    values: np.ndarray
    mask: np.ndarray
    audio: np.ndarray
    sample_rate: int

    @property
    def duration_ms(self) -> float:
        """Length of the audio, ms (the video lasts ``len(frames) / fps``, within half a
        frame of it)."""
        return 1000.0 * len(self.audio) / self.sample_rate

    @functools.cached_property
    def frames(self) -> tuple[FapFrame, ...]:
        """The FAP frames, numbered from 0 (every frame sets :attr:`mask`)."""
        return _frames(self.values, self.mask)

    @property
    def header(self) -> FapStream:
        """The stream header (name from the text, fps, frame count)."""
        name = "".join(c if c.isalnum() else "_" for c in self.text[:40]).strip("_") or "say"
        return FapStream("2.1", name, self.fps, len(self.values), 0)

    def phoneme_rows(self) -> list[dict[str, Any]]:
        """The timed units as JSON-ready dicts (``phoneme``, ``start_ms``, ``end_ms``,
        ``viseme``, and ``group`` / ``syllable`` for Mandarin)."""
        return [u.as_dict() for u in self.units]

    def write_fap(self, path: str | os.PathLike[str]) -> Path:
        """Write the frames as a ``.fap`` file (atomically); returns the path."""
        return write_fap(path, self.header, self.frames)

    def write_wav(self, path: str | os.PathLike[str]) -> Path:
        """Write the audio as a 16-bit mono WAV file (atomically); returns the path."""
        return write_wav(path, self.audio, self.sample_rate)


def say(model: FaceModel | str | None, text: str, lang: str = "en", fps: float = 25.0,
        coarticulation: bool = True, expression: ExpressionParam | str | None = None,
        rate: int | None = None) -> Utterance:
    """Make a face say ``text``: FAP frames, audio and timing.

    Parameters
    ----------
    model
        The face (a :class:`~workbench.model.FaceModel`, a mesh file or dataset name;
        ``None`` = the default embedded model, generic-a). It decides the closed-lips
        values of /p b m/; the FAP stream plays on any face.
    text
        English text, Chinese characters, or pinyin (``ni3 hao3``) with ``lang="zh"``.
    lang
        ``"en"`` (espeak-ng British English), ``"en-us"`` or ``"zh"`` (Mandarin).
    fps
        Frames per second of the stream (0 < fps <= 1000).
    coarticulation
        Dominance blending (``True``) or plain linear ramps (``False``).
    expression
        ``"joy:40"`` / an :class:`~workbench.animation.fap.ExpressionParam`, or ``None``.
    rate
        Speaking rate, words per minute (espeak-ng's 175 when ``None``).

    Returns
    -------
    Utterance

    Raises
    ------
    SpeechError, MandarinError, TtsError
        Bad text, language, frame rate or expression; unreadable Chinese characters;
        espeak-ng or its voice failing (all :class:`~workbench.errors.WorkbenchError`).

    Examples
    --------
    >>> u = say("generic-a", "Bob may pay Pam")          # doctest: +SKIP
    >>> u.write_fap("bob.fap"); u.write_wav("bob.wav")   # doctest: +SKIP
    """
    if not (isinstance(fps, int | float) and np.isfinite(fps) and 0 < fps <= 1000):
        raise SpeechError(f"fps {fps!r}: give a frame rate between 0 and 1000 frames/s")
    expr = expression if isinstance(expression, ExpressionParam) or expression is None \
        else parse_expression(expression)
    if not isinstance(model, FaceModel):
        from workbench.datasets import resolve_model

        model = resolve_model(model)
    units, synthesis = phonemes(text, lang, rate)
    audio = with_tail(synthesis.audio, synthesis.sample_rate, units)
    duration = 1000.0 * len(audio) / synthesis.sample_rate
    times = co.frame_times(duration, fps)
    speech = speech_tracks(units, times, duration, closed_lips(model), fps, coarticulation)
    values = with_expression(speech, expr)
    lo, hi = _ranges()
    values = np.clip(np.rint(values), lo, hi) + 0.0  # integers, as the standard writes them
    mask = np.zeros(co.SLOTS, dtype=bool)
    mask[list(co.SPEECH_FAPS)] = True
    mask |= (values != 0).any(axis=0)
    mask[:3] = False
    values[:, ~mask] = 0.0
    for a in (times, values, mask):
        a.setflags(write=False)
    return Utterance(text.strip(), lang, synthesis.voice, float(fps), coarticulation, expr,
                     tuple(units), times, values, mask, audio, synthesis.sample_rate)
