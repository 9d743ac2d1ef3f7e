"""Mandarin: 汉字 or pinyin -> syllables -> the seed paper's groups, timed inside espeak-ng.

The grouping (``data/mandarin_units.csv``): initials in 8 groups, simple finals in 6,
finals endings (-n, -ng) in 2, and 26 compound finals built from simple finals and endings;
each of the 16 initial / simple / ending groups has a mouth shape in the editable library
``data/mandarin_shapes.csv`` (FAP values), and a compound final shows its components one
after the other. Syllables are split into initial and final by ``data/mandarin_syllables.csv``
(all 409 toneless syllables).

Text: Chinese characters are read by :mod:`pypinyin` (context-aware, tone numbers) and
spoken by the espeak-ng ``cmn`` voice; pinyin with or without tone digits (``ni3 hao3``,
``nihao``; ``v`` or ``ü`` for ü) is spoken by ``cmn-latn-pinyin``. Anything else (Latin
words among the characters, digits, characters pypinyin has no reading for) is refused.

Timing: espeak-ng reports the phonemes of every syllable (onset consonant, glide, one vowel
nucleus, a nasal coda). The syllables are found in that stream by their nuclei; the
initial takes the onset consonant's span and the final the rest, split over the final's
components (a glide phoneme gives the medial i/u/ü its span, a coda n/N the ending; the
others share what is left evenly).
"""

from __future__ import annotations

import functools
import itertools
import re
import unicodedata
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workbench import mpeg4
from workbench.errors import ParseError, WorkbenchError
from workbench.speech.tables import DATA, number, read_rows
from workbench.speech.tts import PhonemeEvent, Synthesis
from workbench.speech.units import PAUSES, SpeechWarning, TimedUnit, split_span

UNITS_FILE = "mandarin_units.csv"
SYLLABLES_FILE = "mandarin_syllables.csv"
SHAPES_FILE = "mandarin_shapes.csv"

#: Unit kinds of the grouping table.
KINDS = ("initial", "simple", "ending", "special", "compound")
#: Group label prefix of each counted kind and how many groups the seed paper has.
GROUP_COUNTS = {"initial": 8, "simple": 6, "ending": 2, "compound": 26}

#: espeak-ng ``cmn`` vowel phonemes: one per syllable (the nucleus).
NUCLEI = frozenset({
    "A", "a", "ai", "Au", "@", "@r", "E", "ei", "i", "i[", "i.", "iA", "iAu", "iE", "io",
    "iou", "o", "o-", "ou", "ong", "u", "uA", "ua", "uai", "u@", "uei", "uo", "y", "yu",
    "y&", "yE", "y@", "yi",
})
#: espeak-ng ``cmn`` glides (onset of a final with medial i / u / ü).
GLIDES = frozenset({"j", "w", ";"})
#: espeak-ng ``cmn`` nasal codas.
CODAS = frozenset({"n", "N"})

#: espeak-ng voices for Chinese characters and for pinyin.
VOICE_HANZI = "cmn"
VOICE_PINYIN = "cmn-latn-pinyin"


class MandarinError(WorkbenchError):
    """Text the Mandarin front end cannot read (names the character or syllable)."""


@dataclass(frozen=True)
class MandarinUnit:
    """A pinyin initial or final and its group.

    Attributes
    ----------
    unit
        ``"b"``, ``"a"``, ``"ng"``, ``"-i"``, ``"iang"``...
    kind
        One of :data:`KINDS`.
    group
        Group label (``"I1_labial"``, ``"S1_a"``, ``"E2_ng"``, ``"C25_iang"``).
    components
        Units whose shapes are shown in order (``("=initial",)`` for ``-i``).
    visemes
        MPEG-4 viseme of each component (``()`` for ``-i``: the initial's).
    ipa
        IPA, for people.
    """

    unit: str
    kind: str
    group: str
    components: tuple[str, ...]
    visemes: tuple[int, ...]
    ipa: str


@functools.cache
def mandarin_units() -> dict[str, MandarinUnit]:
    """The grouping table, by unit.

    Raises
    ------
    ParseError
        Malformed file (names the line): unknown kind, components without visemes...
    """
    units: dict[str, MandarinUnit] = {}
    for line, r in read_rows(UNITS_FILE, ("unit", "kind", "group", "components", "visemes",
                                          "ipa")):
        where = (DATA + UNITS_FILE, line)
        if r["kind"] not in KINDS:
            raise ParseError(*where, f"a kind ({', '.join(KINDS)})", r["kind"])
        comps = tuple(r["components"].split("|"))
        if comps == ("=initial",):
            vis: tuple[int, ...] = ()
        else:
            vis = tuple(int(number(UNITS_FILE, line, v, "MPEG-4 visemes 0..14", int))
                        for v in r["visemes"].split("|"))
            if len(vis) != len(comps) or any(not 0 <= v <= 14 for v in vis):
                raise ParseError(*where, "one MPEG-4 viseme 0..14 per component",
                                 r["visemes"])
        if r["unit"] in units:
            raise ParseError(*where, "one row per unit", r["unit"])
        units[r["unit"]] = MandarinUnit(r["unit"], r["kind"], r["group"], comps, vis, r["ipa"])
    for u in units.values():
        for c in u.components:
            if c != "=initial" and c not in units:
                raise ParseError(DATA + UNITS_FILE, None, f"components that are units ({u.unit})",
                                 c)
    return units


@functools.cache
def syllable_table() -> dict[str, tuple[str, str]]:
    """Toneless syllable (``v`` for ü) -> (initial, final); ``""`` is the zero initial."""
    units = mandarin_units()
    out: dict[str, tuple[str, str]] = {}
    for line, r in read_rows(SYLLABLES_FILE, ("syllable", "initial", "final")):
        for key in ("initial", "final"):
            if r[key] and r[key] not in units:
                raise ParseError(DATA + SYLLABLES_FILE, line, f"a {key} of {UNITS_FILE}",
                                 r[key])
        out[r["syllable"]] = (r["initial"], r["final"])
    return out


@functools.cache
def mandarin_shapes() -> dict[str, np.ndarray]:
    """The mouth-shape library: group label -> (69,) FAP values (FAPU / AU), read-only.

    Raises
    ------
    ParseError
        Malformed file: unknown group or FAP, a value outside the FAP's I-frame range or
        a negative value of a unidirectional FAP.
    """
    groups = {u.group for u in mandarin_units().values() if u.kind in ("initial", "simple",
                                                                        "ending")}
    shapes: dict[str, np.ndarray] = {g: np.zeros(69) for g in sorted(groups)}
    for line, r in read_rows(SHAPES_FILE, ("group", "record", "fap", "fap_name", "value")):
        where = (DATA + SHAPES_FILE, line)
        if r["group"] not in shapes:
            raise ParseError(*where, "an initial, simple-final or ending group", r["group"])
        f = int(number(SHAPES_FILE, line, r["fap"], "a FAP number 3..68", int))
        if not 3 <= f <= 68:
            raise ParseError(*where, "a low-level FAP number 3..68", r["fap"])
        fap = mpeg4.fap(f)
        if r["fap_name"] != fap.name:
            raise ParseError(*where, f"FAP {f} named {fap.name!r}", r["fap_name"])
        v = number(SHAPES_FILE, line, r["value"], "a FAP value")
        lo, hi = fap.iframe_range
        if fap.direction == "U":
            lo = max(lo, 0)
        if not (np.isfinite(v) and lo <= v <= hi):
            raise ParseError(*where, f"a value of FAP {f} in {lo}..{hi}", r["value"])
        shapes[r["group"]][f] = v
    for a in shapes.values():
        a.setflags(write=False)
    return shapes


# -- text -> syllables ------------------------------------------------------------------


@dataclass(frozen=True)
class Syllable:
    """One syllable to speak.

    Attributes
    ----------
    pinyin
        With tone digit (``"ba4"``; 5 = neutral tone; no digit when the input gave none).
    toneless
        The syllable without tone, ``v`` for ü (a key of :func:`syllable_table`).
    initial, final
        Its initial (``""``: none) and final.
    character
        The Chinese character (``None`` for pinyin input).
    """

    pinyin: str
    toneless: str
    initial: str
    final: str
    character: str | None = None


def _is_hanzi(ch: str) -> bool:
    return unicodedata.name(ch, "").startswith(("CJK UNIFIED IDEOGRAPH",
                                                "CJK COMPATIBILITY IDEOGRAPH"))


def _is_separator(ch: str) -> bool:
    return ch.isspace() or unicodedata.category(ch)[0] in "PZS"


def _syllable(pinyin: str, character: str | None) -> Syllable:
    toneless = pinyin.rstrip("12345")
    table = syllable_table()
    if toneless not in table:
        what = f"character {character!r} (read {pinyin!r})" if character else f"{pinyin!r}"
        raise MandarinError(f"{what} is not one of the 409 Mandarin syllables")
    initial, final = table[toneless]
    return Syllable(pinyin, toneless, initial, final, character)


def hanzi_syllables(text: str) -> list[Syllable]:
    """The syllables of a text of Chinese characters (punctuation and spaces between).

    Raises
    ------
    MandarinError
        A character that is neither a Chinese character nor punctuation (Latin letters,
        digits), or one pypinyin has no reading for.
    """
    from pypinyin import Style, lazy_pinyin

    out: list[Syllable] = []
    for run in re.split(r"(\W+)", text):
        if not run or all(_is_separator(c) for c in run):
            continue
        for k, ch in enumerate(run):
            if not _is_hanzi(ch):
                raise MandarinError(
                    f"character {ch!r} at position {text.index(run) + k + 1} is not a Chinese "
                    "character pypinyin can read (give Chinese characters, or pinyin alone)")
        readings = lazy_pinyin(run, style=Style.TONE3, neutral_tone_with_five=True,
                               errors=lambda s: [None] * len(s))
        for ch, py in zip(run, readings, strict=True):
            if not py or py == ch:
                raise MandarinError(f"pypinyin cannot read the character {ch!r}")
            out.append(_syllable(py, ch))
    return out


def _segment(letters: str) -> list[str] | None:
    """Split a run of pinyin letters into syllables (longest first, with backtracking)."""
    table = syllable_table()

    @functools.cache
    def split(i: int) -> tuple[str, ...] | None:
        if i == len(letters):
            return ()
        for j in range(min(len(letters), i + 6), i, -1):
            if letters[i:j] in table:
                rest = split(j)
                if rest is not None:
                    return (letters[i:j], *rest)
        return None

    found = split(0)
    return None if found is None else list(found)


def pinyin_syllables(text: str) -> list[Syllable]:
    """The syllables of pinyin text (``"ni3 hao3"``, ``"nihao"``, ``"lv4"`` / ``"lü4"``).

    Raises
    ------
    MandarinError
        A word that is not a sequence of Mandarin syllables (names it).
    """
    norm = text.lower().replace("ü", "v").replace("u:", "v")
    out: list[Syllable] = []
    for word in re.split(r"[^a-z1-5]+", norm):
        if not word:
            continue
        pieces = re.findall(r"([a-z]+)([1-5]?)", word)
        if "".join(a + b for a, b in pieces) != word:
            raise MandarinError(f"{word!r} is not pinyin (tone digits 1-5 follow a syllable)")
        for letters, tone in pieces:
            parts = _segment(letters)
            if parts is None:
                raise MandarinError(f"{letters!r} is not a sequence of Mandarin syllables")
            for k, p in enumerate(parts):
                out.append(_syllable(p + (tone if k == len(parts) - 1 else ""), None))
    return out


def is_pinyin(text: str) -> bool:
    """True when the text has Latin letters and no Chinese characters."""
    return not any(_is_hanzi(c) for c in text) and bool(re.search(r"[A-Za-zü]", text))


def read_text(text: str) -> tuple[list[Syllable], str, str]:
    """Syllables of Mandarin text, the espeak-ng voice and the text to give it.

    Returns
    -------
    (syllables, voice, spoken)
        For pinyin input the spoken text is the syllables written as espeak-ng's pinyin
        voice reads them (``v`` for ü, tone digits kept).
    """
    if is_pinyin(text):
        syllables = pinyin_syllables(text)
        return syllables, VOICE_PINYIN, " ".join(s.pinyin for s in syllables)
    return hanzi_syllables(text), VOICE_HANZI, text


# -- timing ------------------------------------------------------------------------------


def _chunks(phonemes: Sequence[PhonemeEvent], syllables: Sequence[Syllable]
            ) -> list[list[PhonemeEvent]] | None:
    """The espeak-ng phonemes of each syllable, or ``None`` when they do not line up.

    A syllable's chunk is its onset (consonants, glides), one nucleus, and a nasal coda
    when its final ends in n / ng; pauses between syllables belong to no chunk.
    """
    speech = [p for p in phonemes if p.name not in PAUSES]
    if sum(p.name in NUCLEI for p in speech) != len(syllables):
        return None
    chunks: list[list[PhonemeEvent]] = []
    i = 0
    for syl in syllables:
        chunk: list[PhonemeEvent] = []
        while i < len(speech) and speech[i].name not in NUCLEI:
            chunk.append(speech[i])
            i += 1
        chunk.append(speech[i])
        i += 1
        nasal = syl.final.endswith(("n", "ng")) and speech[i - 1].name != "ong"
        if nasal and i < len(speech) and speech[i].name in CODAS:
            chunk.append(speech[i])
            i += 1
        chunks.append(chunk)
    return chunks if i == len(speech) else None


def _even_chunks(phonemes: Sequence[PhonemeEvent], n: int) -> list[tuple[float, float]]:
    """Fallback syllable spans: the speech between the first and last phoneme cut evenly."""
    speech = [p for p in phonemes if p.name not in PAUSES]
    start = speech[0].start_ms if speech else 0.0
    end = speech[-1].end_ms if speech else 0.0
    return split_span(start, end, n)


def _unit(name: str) -> MandarinUnit:
    return mandarin_units()[name]


def _klass(unit: MandarinUnit) -> str:
    if unit.kind == "initial":
        return {"I1_labial": "bilabial", "I2_labiodental": "labiodental"}.get(unit.group,
                                                                               "lingual")
    return "lingual" if unit.kind == "ending" else "vowel"


def _final_units(syl: Syllable, start: float, end: float, events: Sequence[PhonemeEvent]
                 ) -> list[TimedUnit]:
    """The final's components timed over [start, end] with the espeak-ng phonemes in it."""
    fin = _unit(syl.final)
    common = dict(syllable=syl.pinyin, final=syl.final, final_group=fin.group,
                  character=syl.character)
    espeak = " ".join(e.name for e in events)
    if fin.components == ("=initial",):
        # -i: the lips keep the initial's shape
        ini = _unit(syl.initial)
        return [TimedUnit(syl.final, start, end, ini.visemes[0], "vowel", ini.group, espeak,
                          group=fin.group, **common)]
    comps = list(fin.components)
    spans: list[tuple[float, float] | None] = [None] * len(comps)
    lo, hi = start, end
    if len(comps) > 1 and events and events[-1].name in CODAS and _unit(comps[-1]).kind == \
            "ending":
        spans[-1] = (events[-1].start_ms, end)
        hi = events[-1].start_ms
    if len(comps) > 1 and events and events[0].name in GLIDES:
        spans[0] = (start, events[0].end_ms)
        lo = events[0].end_ms
    free = [k for k, s in enumerate(spans) if s is None]
    for k, span in zip(free, split_span(lo, hi, len(free)), strict=True):
        spans[k] = span
    out = []
    for k, (c, (a, b)) in enumerate(zip(comps, spans, strict=True)):
        u = _unit(c)
        part = f"{k + 1}/{len(comps)}" if len(comps) > 1 else None
        klass = "glide" if k == 0 and len(comps) > 1 and c in ("i", "u", "ü") else _klass(u)
        if c == "r":
            klass = "lingual"
        out.append(TimedUnit(c, a, b, fin.visemes[k], klass, u.group, espeak, group=u.group,
                             part=part, **common))
    return out


def _syllable_units(syl: Syllable, start: float, end: float,
                    events: Sequence[PhonemeEvent]) -> list[TimedUnit]:
    """Initial and final of one syllable spoken over [start, end]."""
    onset = list(itertools.takewhile(lambda e: e.name not in NUCLEI and e.name not in GLIDES,
                                     events))
    units: list[TimedUnit] = []
    fstart = start
    if syl.initial:
        ini = _unit(syl.initial)
        if onset:
            fstart = onset[-1].end_ms
        else:  # espeak-ng gave no consonant (or no timing): the initial takes a third
            fstart = start + (end - start) / 3.0
        units.append(TimedUnit(syl.initial, start, fstart, ini.visemes[0], _klass(ini),
                               ini.group, " ".join(e.name for e in onset), group=ini.group,
                               syllable=syl.pinyin, character=syl.character))
    rest = [e for e in events if e not in onset]
    units += _final_units(syl, fstart, end, rest)
    return units


def mandarin_units_timed(synthesis: Synthesis, syllables: Sequence[Syllable]
                         ) -> list[TimedUnit]:
    """Timed units (initials, final components, pauses) of a Mandarin synthesis.

    Parameters
    ----------
    synthesis
        espeak-ng output for the syllables (``cmn`` or ``cmn-latn-pinyin``).
    syllables
        What was spoken (:func:`read_text`).

    Returns
    -------
    list of TimedUnit
        In time order; ``shape`` is a group label of :func:`mandarin_shapes`, pauses
        have shape ``"0"`` (neutral), group ``"pause"`` and syllable ``""``.
    """
    chunks = _chunks(synthesis.phonemes, syllables)
    units: list[TimedUnit] = []
    if chunks is None:
        warnings.warn(SpeechWarning(
            f"espeak-ng's phonemes for {synthesis.text!r} do not line up with its "
            f"{len(syllables)} syllables; the syllables are spread evenly over the speech"),
            stacklevel=2)
        for syl, (a, b) in zip(syllables, _even_chunks(synthesis.phonemes, len(syllables)),
                               strict=True):
            units += _syllable_units(syl, a, b, [])
    else:
        for syl, chunk in zip(syllables, chunks, strict=True):
            units += _syllable_units(syl, chunk[0].start_ms, chunk[-1].end_ms, chunk)
    for p in synthesis.phonemes:
        if p.name in PAUSES:
            units.append(TimedUnit(p.name, p.start_ms, p.end_ms, 0, "pause", "0", p.name,
                                   group="pause", syllable=""))
    return sorted(units, key=lambda u: u.start_ms)
