"""Speech tables: English phonemes espeak-ng emits all have visemes; the Mandarin grouping has
the seed paper's counts (8 initial, 6 simple-final, 2 ending and 26 compound-final groups) and
covers every syllable; Mandarin text and pinyin are read as the same syllables."""

from __future__ import annotations

import pytest

from workbench import mpeg4
from workbench.speech.english import english_phoneme, english_table
from workbench.speech.mandarin import (
    GROUP_COUNTS,
    MandarinError,
    hanzi_syllables,
    mandarin_shapes,
    mandarin_units,
    pinyin_syllables,
    read_text,
    syllable_table,
)
from workbench.speech.tts import synthesize
from workbench.speech.units import PAUSES

#: Pangrams (and a few words for the rarer vowels) covering the English phoneme inventory.
PANGRAMS = (
    "The quick brown fox jumps over the lazy dog.",
    "Pack my box with five dozen liquor jugs.",
    "Sphinx of black quartz, judge my vow!",
    "How vexingly quick daft zebras jump.",
    "The five boxing wizards jump quickly.",
    "Jackdaws love my big sphinx of quartz.",
    "Waltz, bad nymph, for quick jigs vex.",
    "Bright vixens jump; dozy fowl quack.",
    "Measure the pleasure of fire, the hour, the choice, near and cure; thought, north, "
    "start, square, nurse, goose, foot, thing, this, loch, button.",
)


@pytest.mark.parametrize("voice", ["en", "en-us"])
def test_every_phoneme_espeak_emits_for_pangrams_has_a_viseme(voice):
    seen: set[str] = set()
    for text in PANGRAMS:
        seen |= {p.name for p in synthesize(text, voice).phonemes}
    speech = seen - PAUSES
    assert len(speech) >= 35  # the pangrams do reach most of the inventory
    missing = sorted(p for p in speech if english_phoneme(p) is None)
    assert missing == []
    for p in speech:
        row = english_phoneme(p)
        assert all(0 <= v <= 14 for v in (row.viseme, *row.sequence, *row.en_us))


def test_english_table_follows_the_mpeg4_viseme_table():
    # Independent fact: the Annex viseme table lists these SAMPA phonemes per viseme; espeak-ng
    # writes them with the same symbols (E = SAMPA e, 0 = SAMPA Q).
    annex = {"p": 1, "b": 1, "m": 1, "f": 2, "v": 2, "T": 3, "D": 3, "t": 4, "d": 4, "k": 5,
             "g": 5, "tS": 6, "dZ": 6, "S": 6, "s": 7, "z": 7, "n": 8, "l": 8, "r": 9,
             "A:": 10, "E": 11, "I": 12, "0": 13, "U": 14}
    table = english_table()
    for phoneme, viseme in annex.items():
        assert table[phoneme].viseme == viseme, phoneme
        assert mpeg4.viseme(viseme).number == viseme


def test_mandarin_group_counts_are_the_seed_papers():
    units = mandarin_units()
    groups: dict[str, set[str]] = {}
    for u in units.values():
        groups.setdefault(u.kind, set()).add(u.group)
    for kind, count in GROUP_COUNTS.items():
        assert len(groups[kind]) == count, kind
    # 21 initials, 6 simple finals, 2 endings, 29 compound spellings (3 merged)
    kinds = [u.kind for u in units.values()]
    assert (kinds.count("initial"), kinds.count("simple"), kinds.count("ending"),
            kinds.count("compound")) == (21, 6, 2, 29)
    # Compound finals are built from simple finals (ê is e) and endings only
    simple_or_ending = groups["simple"] | groups["ending"]
    for u in units.values():
        if u.kind == "compound":
            assert len(u.components) >= 2
            assert {units[c].group for c in u.components} <= simple_or_ending, u.unit
    # Every initial / simple / ending group has a mouth shape; the labial one closes the jaw
    shapes = mandarin_shapes()
    assert set(shapes) == groups["initial"] | groups["simple"] | groups["ending"]
    assert shapes["S1_a"][3] > shapes["S4_i"][3] > shapes["I1_labial"][3]


def test_all_409_syllables_map_to_the_groups():
    units = mandarin_units()
    table = syllable_table()
    assert len(table) == 409
    used = {"initial": set(), "final": set()}
    for syl, (initial, final) in table.items():
        if initial:
            assert units[initial].kind == "initial", syl
            used["initial"].add(units[initial].group)
        assert units[final].kind in ("simple", "special", "compound"), syl
        used["final"].add(units[final].group)
        # the spelling is the initial followed by the final (y/w/ü spelling rules aside)
        assert syl.startswith(initial)
    assert len(used["initial"]) == 8
    compound = {g for g in used["final"] if g.startswith("C")}
    assert len(compound) == 26


def test_hanzi_and_pinyin_give_the_same_syllables():
    a = hanzi_syllables("爸爸妈妈不去，女的绿")
    b = pinyin_syllables("ba4 ba5 ma1 ma5 bu4 qu4 nv3 de5 lü4")
    assert [s.toneless for s in a] == [s.toneless for s in b]
    assert [(s.initial, s.final) for s in a][:3] == [("b", "a"), ("b", "a"), ("m", "a")]
    assert [s.toneless for s in pinyin_syllables("nihao xi'an")] == ["ni", "hao", "xi", "an"]
    assert read_text("ni3 hao3")[1] == "cmn-latn-pinyin"
    assert read_text("你好")[1] == "cmn"


@pytest.mark.parametrize("text, fragment", [
    ("你好 hello", "'h'"),
    ("我有3个", "'3'"),
    ("xyzzy", "not a sequence of Mandarin syllables"),
])
def test_unreadable_mandarin_is_one_clear_error(text, fragment):
    with pytest.raises(MandarinError) as info:
        read_text(text)
    assert fragment in str(info.value)


def test_a_voice_that_fails_to_load_is_one_clear_error():
    from workbench.speech.tts import TtsError

    with pytest.raises(TtsError, match="voice 'no-such-voice' failed to load"):
        synthesize("hello", "no-such-voice")
