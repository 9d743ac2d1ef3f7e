"""The speech package data against the reference tables it was built from
(../shared/reference/speech): English visemes, the 409 syllables, their MPEG-4 sequences and
the Crystal TTVS mouth shapes. Skipped when ../shared is absent."""

from __future__ import annotations

import csv

import pytest

from workbench.speech.english import english_table
from workbench.speech.mandarin import mandarin_shapes, mandarin_units, syllable_table

pytestmark = pytest.mark.shared

#: Our documented departures from the reference's MPEG-4 sequences (mandarin_units.csv):
#: er is e then r; weng (ueng) is merged into ong.
DEPARTURES = {"er": ([11, 9], [9]), "weng": ([14, 5], [14, 11, 5])}


@pytest.fixture
def ref(shared):
    def read(name: str) -> list[dict[str, str]]:
        with open(shared("reference", "speech", name), newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))

    return read


def _ints(text: str) -> tuple[int, ...]:
    return tuple(int(v) for v in text.split())


def test_english_visemes_are_the_references(ref):
    table = english_table()
    rows = ref("english_visemes.csv")
    assert {r["espeak_mnemonic"] for r in rows} == set(table)
    for r in rows:
        ours = table[r["espeak_mnemonic"]]
        assert ours.viseme == int(r["mpeg4_viseme"]), r["espeak_mnemonic"]
        seq = _ints(r["mpeg4_sequence"]) or (ours.viseme,)
        assert ours.sequence == seq
        assert ours.en_us == (_ints(r["mpeg4_en_us_override"]) or seq)


def test_syllables_and_their_viseme_sequences_are_the_references(ref):
    units = mandarin_units()
    table = syllable_table()
    rows = ref("mandarin_syllables.csv")
    assert len(rows) == len(table) == 409
    for r in rows:
        initial, final = table[r["syllable"]]
        assert initial == ("" if r["initial"] == "(zero)" else r["initial"])
        assert final == ("-i" if r["final"].startswith("-i") else r["final"])
        seq = [units[initial].visemes[0]] if initial else []
        seq += list(units[final].visemes) or [units[initial].visemes[0]]
        want = list(_ints(r["mpeg4_viseme_seq"]))
        if r["syllable"] in DEPARTURES:
            assert (seq, want) == DEPARTURES[r["syllable"]]
        else:
            assert seq == want, r["syllable"]


def test_initial_groups_are_crystals_eight_classes(ref):
    units = mandarin_units()
    for r in ref("mandarin_visemes.csv"):
        if r["kind"] == "initial":
            assert units[r["unit"]].group.split("_")[0] == r["seed_group"].split("_")[0]
            assert units[r["unit"]].visemes == (int(r["mpeg4_viseme"]),)


def test_shapes_are_crystals_records(ref):
    records = {r["record_name"]: r for r in ref("crystal_fap_fdb.csv")}
    source = {"I1_labial": "b2", "I2_labiodental": "f", "I3_apical": "d1", "I4_lateral": "l1",
              "I5_velar": "g1", "I6_palatal": "j1", "I7_retroflex": "zh1", "I8_dental": "z1",
              "S1_a": "a", "S2_o": "o", "S3_e": "e", "S4_i": "i", "S5_u": "u", "S6_ü": "v",
              "E1_n": "d1", "E2_ng": "g1"}
    for group, shape in mandarin_shapes().items():
        rec = records[source[group]]
        for f in range(3, 69):
            want = float(rec[f"fap{f}"])
            if f == 14:  # thrust_jaw is unidirectional: negative record values are 0
                want = max(want, 0.0)
            assert shape[f] == want, (group, f)
