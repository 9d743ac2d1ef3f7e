"""English: espeak-ng phonemes -> MPEG-4 visemes (``data/english_visemes.csv``).

Mouth shapes are the workbench's viseme library (:func:`workbench.mpeg4.viseme_matrix`): an
English unit's ``shape`` is its viseme number. Diphthongs, r-coloured vowels and ``@L`` are
split evenly over the visemes of their sequence, so that "eI" moves from E to ih.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

from workbench.errors import ParseError
from workbench.speech.tables import DATA, number, read_rows
from workbench.speech.tts import Synthesis
from workbench.speech.units import PAUSES, SpeechWarning, TimedUnit, split_span

FILE = "english_visemes.csv"
COLUMNS = ("phoneme", "viseme", "sequence", "en_us", "class", "ipa")
#: Co-articulation classes a phoneme may have (coarticulation.csv).
CLASSES = ("bilabial", "labiodental", "lingual", "glide", "glottal", "vowel", "pause")


@dataclass(frozen=True)
class EnglishPhoneme:
    """One row of the English table.

    Attributes
    ----------
    phoneme
        espeak-ng mnemonic.
    viseme
        MPEG-4 viseme 0..14 of the whole phoneme.
    sequence, en_us
        Visemes in order for the ``en`` and the ``en-us`` voice (one element for a
        plain phoneme).
    klass
        Co-articulation class.
    ipa
        IPA, for people.
    """

    phoneme: str
    viseme: int
    sequence: tuple[int, ...]
    en_us: tuple[int, ...]
    klass: str
    ipa: str


def _visemes(text: str, line: int, default: tuple[int, ...]) -> tuple[int, ...]:
    if not text:
        return default
    return tuple(int(number(FILE, line, v, "MPEG-4 visemes 0..14 separated by '|'", int))
                 for v in text.split("|"))


@functools.cache
def english_table() -> dict[str, EnglishPhoneme]:
    """The English phoneme table, by espeak-ng mnemonic.

    Raises
    ------
    ParseError
        The data file is malformed (names the line).
    """
    table: dict[str, EnglishPhoneme] = {}
    for line, r in read_rows(FILE, COLUMNS):
        v = int(number(FILE, line, r["viseme"], "an MPEG-4 viseme 0..14", int))
        seq = _visemes(r["sequence"], line, (v,))
        us = _visemes(r["en_us"], line, seq)
        if any(not 0 <= x <= 14 for x in (v, *seq, *us)):
            raise ParseError(DATA + FILE, line, "MPEG-4 visemes 0..14", r["viseme"])
        if r["class"] not in CLASSES:
            raise ParseError(DATA + FILE, line, f"a class ({', '.join(CLASSES)})", r["class"])
        if r["phoneme"] in table:
            raise ParseError(DATA + FILE, line, "one row per phoneme", r["phoneme"])
        table[r["phoneme"]] = EnglishPhoneme(r["phoneme"], v, seq, us, r["class"], r["ipa"])
    return table


def english_phoneme(name: str) -> EnglishPhoneme | None:
    """The table row of an espeak-ng mnemonic (``None`` when the table lacks it)."""
    table = english_table()
    if name in table:
        return table[name]
    # espeak-ng marks variants with a trailing digit or '#' ("I2", "@5"): try the base.
    base = name.rstrip("0123456789#")
    return table.get(base) if base else None


def english_units(synthesis: Synthesis, us: bool = False) -> list[TimedUnit]:
    """Timed viseme units of an English synthesis.

    Parameters
    ----------
    synthesis
        espeak-ng output (``en`` or ``en-us`` voice).
    us
        Use the ``en-us`` sequences (GenAm r-colouring, LOT = aa).

    Returns
    -------
    list of TimedUnit
        One per phoneme, or one per viseme of a diphthong's sequence (``part`` "k/n");
        ``shape`` is the viseme number as text. Times in ms.
    """
    units: list[TimedUnit] = []
    for p in synthesis.phonemes:
        if p.name in PAUSES:
            units.append(TimedUnit(p.name, p.start_ms, p.end_ms, 0, "pause", "0", p.name))
            continue
        row = english_phoneme(p.name)
        if row is None:
            warnings.warn(SpeechWarning(
                f"espeak-ng phoneme {p.name!r} is not in {DATA}{FILE}; shown as the "
                "neutral mouth (viseme 0)"), stacklevel=2)
            units.append(TimedUnit(p.name, p.start_ms, p.end_ms, 0, "glottal", "0", p.name))
            continue
        seq = row.en_us if us else row.sequence
        spans = split_span(p.start_ms, p.end_ms, len(seq))
        for k, (v, (a, b)) in enumerate(zip(seq, spans, strict=True)):
            part = f"{k + 1}/{len(seq)}" if len(seq) > 1 else None
            units.append(TimedUnit(p.name, a, b, v, row.klass, str(v), p.name, part=part))
    return units
