"""Timed speech units: what a phoneme (or a part of one) asks of the mouth, and when.

Both languages end up as a sequence of :class:`TimedUnit`: English phonemes from espeak-ng
(diphthongs split over their visemes), Mandarin initials and final components timed inside
the espeak-ng syllables, and pauses. The co-articulation stage only needs each unit's time
span, mouth-shape target and co-articulation class; the rest is for people (the
``facewb phonemes`` table, the ``--report`` JSON).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


class SpeechWarning(UserWarning):
    """Something was spoken that the tables do not know; what was assumed is said."""


#: espeak-ng pause mnemonics (phsource/phonemes): silence, viseme 0.
PAUSES = frozenset({"_", "_:", "_::", "_!", "_|", "||", "_;_", "_^_"})


@dataclass(frozen=True)
class TimedUnit:
    """One mouth-shape target over a span of the audio.

    Attributes
    ----------
    phoneme
        espeak-ng mnemonic (English, pauses) or pinyin unit (Mandarin: ``"b"``, ``"a"``,
        ``"ng"``).
    start_ms, end_ms
        Span in the audio, ms from its first sample.
    viseme
        MPEG-4 viseme 0..14 (0 = silence).
    klass
        Co-articulation class (``coarticulation.csv``): ``vowel``, ``bilabial``, ...
    shape
        Key of the mouth shape in the language's library: ``"10"`` (an MPEG-4 viseme of
        the workbench library) or a Mandarin group label (``"S1_a"``).
    espeak
        The espeak-ng phoneme(s) the unit was timed from.
    group, syllable, final, final_group, character
        Mandarin only: the unit's group (``"I1_labial"``), its syllable with tone
        (``"ba4"``), the syllable's final and its group, the Chinese character.
    part
        ``"k/n"`` when a phoneme or final component was split over several visemes.
    """

    phoneme: str
    start_ms: float
    end_ms: float
    viseme: int
    klass: str
    shape: str
    espeak: str
    group: str | None = None
    syllable: str | None = None
    final: str | None = None
    final_group: str | None = None
    character: str | None = None
    part: str | None = None

    @property
    def centre_ms(self) -> float:
        """Middle of the span, ms."""
        return 0.5 * (self.start_ms + self.end_ms)

    @property
    def is_pause(self) -> bool:
        return self.klass == "pause"

    def as_dict(self) -> dict[str, Any]:
        """The row of ``facewb phonemes --json`` and of the report's ``phonemes``."""
        d: dict[str, Any] = {
            "phoneme": self.phoneme,
            "start_ms": round(self.start_ms, 2),
            "end_ms": round(self.end_ms, 2),
            "viseme": self.viseme,
            "class": self.klass,
            "espeak": self.espeak,
        }
        for key in ("group", "syllable", "final", "final_group", "character", "part"):
            value = getattr(self, key)
            if value is not None:
                d[key] = value
        return d


def split_span(start: float, end: float, n: int) -> list[tuple[float, float]]:
    """``[start, end]`` cut into ``n`` equal consecutive spans (ms)."""
    step = (end - start) / n
    return [(start + k * step, start + (k + 1) * step) for k in range(n)]
