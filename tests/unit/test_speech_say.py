"""say(): the lips close at every /p b m/ centre and open for "ah" on the posed default face,
in English and Mandarin, with and without co-articulation and under an expression; the .fap
and WAV written read back identically; audio and frames last as long to within a frame."""

from __future__ import annotations

import numpy as np
import pytest

from workbench import mpeg4
from workbench.animation.fap import ExpressionParam
from workbench.animation.fapfile import read_fap
from workbench.animation.rig import build_rig
from workbench.datasets import resolve_model
from workbench.speech.say import SPEECH_OWNED, SpeechError, phonemes, say, with_expression
from workbench.speech.wav import read_wav
from workbench.view.speechvideo import lip_gaps

#: The issue's threshold: inner-lip gap below 5% of MNS0 at a bilabial centre.
CLOSED = 0.05


@pytest.fixture(scope="module")
def face():
    model = resolve_model("generic-a")
    return model, build_rig(model)


def _posed_gap(rig, frame) -> float:
    """Oracle: distance of 2.2 and 2.3 on the posed skin, in MNS0, measured here."""
    m = rig.model
    skin = rig.pose(frame)[m.skin.name]
    a, b = (skin[m.feature_point(i).vertex] for i in ("2.2", "2.3"))
    return float(np.linalg.norm(a - b)) / mpeg4.measure_fapu(m.positions()).MNS0


def _bilabial_frames(utt) -> list[int]:
    return [int(round(u.centre_ms * utt.fps / 1000.0)) for u in utt.units
            if u.klass == "bilabial"]


@pytest.mark.parametrize("coarticulation", [True, False])
def test_bob_may_pay_pam_closes_the_lips_at_every_bilabial(face, coarticulation):
    model, rig = face
    utt = say(model, "Bob may pay Pam", coarticulation=coarticulation)
    frames = _bilabial_frames(utt)
    assert len(frames) == 6  # b b m p p m
    for k in frames:
        assert _posed_gap(rig, utt.frames[k]) < CLOSED, (k, utt.times_ms[k])
    # between them the lips open (the vowels)
    gaps = lip_gaps(rig, utt.frames)
    assert gaps.max() > 0.3
    assert gaps[frames[0]] == pytest.approx(_posed_gap(rig, utt.frames[frames[0]]))


def test_ah_opens_the_jaw_and_the_lips(face):
    model, rig = face
    utt = say(model, "ah")
    vowel = [u for u in utt.units if u.viseme == 10]
    assert vowel, [u.phoneme for u in utt.units]
    k = int(round(vowel[0].centre_ms * utt.fps / 1000.0))
    assert utt.values[k, 3] > 200  # open_jaw, FAPU
    assert _posed_gap(rig, utt.frames[k]) > 0.3
    # and the chin moves down with it
    chin = rig.model.feature_point("2.1")
    posed = rig.pose(utt.frames[k])[rig.model.skin.name][chin.vertex]
    assert posed[1] < chin.position[1] - 0.1 * mpeg4.measure_fapu(model.positions()).MNS0


def test_mandarin_bilabials_close_and_a_opens(face):
    model, rig = face
    utt = say(model, "爸爸妈妈不怕。", lang="zh")
    frames = _bilabial_frames(utt)
    assert len(frames) == 6  # b b m m b p
    for k in frames:
        assert _posed_gap(rig, utt.frames[k]) < CLOSED
    a = [u for u in utt.units if u.group == "S1_a"]
    k = int(round(a[0].centre_ms * utt.fps / 1000.0))
    assert utt.values[k, 3] > 200 and _posed_gap(rig, utt.frames[k]) > 0.3
    rows = utt.phoneme_rows()
    assert all("group" in r and "syllable" in r and 0 <= r["viseme"] <= 14 for r in rows)


def test_expression_on_top_keeps_the_lips_to_speech(face):
    model, rig = face
    utt = say(model, "Bob may pay Pam", expression="joy:40")
    joy = mpeg4.expression_matrix()[1] * 40 / 63
    for k in _bilabial_frames(utt):
        assert _posed_gap(rig, utt.frames[k]) < CLOSED
    brow = [f for f in range(31, 39) if joy[f]]
    assert brow and np.allclose(utt.values[:, brow], np.rint(joy[brow]))
    # lips, jaw and tongue are speech's alone; the corners add both
    speech = np.random.default_rng(0).uniform(-100, 100, (5, 69))
    mixed = with_expression(speech, ExpressionParam(1, 40))
    assert np.array_equal(mixed[:, list(SPEECH_OWNED)], speech[:, list(SPEECH_OWNED)])
    assert np.allclose(mixed[:, 12], speech[:, 12] + joy[12])


def test_fap_and_wav_read_back_identically(tmp_path, face):
    model, _ = face
    utt = say(model, "Bob may pay Pam", fps=30)
    path = utt.write_fap(tmp_path / "bob.fap")
    seq = read_fap(path)
    # Xface-style layout: a header, then per frame a 68-token 0/1 mask line and a value line
    lines = path.read_text().splitlines()
    assert lines[0].split()[2:] == ["30", str(len(utt.frames))]
    masks = lines[1::2]
    assert all(len(m.split()) == 68 and set(m.split()) <= {"0", "1"} for m in masks)
    assert seq.header.fps == 30 and len(seq) == len(utt.frames)
    assert all(a == b for a, b in zip(seq.frames, utt.frames, strict=True))
    audio, rate = read_wav(utt.write_wav(tmp_path / "bob.wav"))
    assert rate == utt.sample_rate and np.array_equal(audio, utt.audio)
    # the frames last as long as the audio, within one frame
    assert abs(len(utt.frames) / utt.fps - len(audio) / rate) <= 1 / utt.fps


def test_pinyin_input_speaks_like_characters():
    a, _ = phonemes("爸妈", lang="zh")
    b, _ = phonemes("ba4 ma1", lang="zh")
    key = [(u.phoneme, u.group, u.viseme) for u in a if not u.is_pause]
    assert key == [(u.phoneme, u.group, u.viseme) for u in b if not u.is_pause]


@pytest.mark.parametrize("text, lang, fragment", [
    ("", "en", "empty text"),
    ("   ", "en", "empty text"),
    ("hello", "fr", "unsupported language 'fr'"),
    ("...", "en", "nothing to speak"),
    ("。，", "zh", "nothing to speak"),
])
def test_bad_input_is_one_clear_error(text, lang, fragment):
    with pytest.raises(SpeechError) as info:
        phonemes(text, lang)
    assert fragment in str(info.value)


def test_the_same_text_speaks_the_same_after_others():
    from workbench.speech.tts import synthesize

    first = synthesize("Bob may pay Pam", "en")
    synthesize("Something else entirely, to move espeak-ng's state on.", "en")
    synthesize("你好", "cmn")
    again = synthesize("Bob may pay Pam", "en")
    assert np.array_equal(first.audio, again.audio) and first.phonemes == again.phonemes
