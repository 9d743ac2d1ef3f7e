"""The Say panel: the utterance's frames, sound and phoneme marks (headless), and speaking
with sound in the page, the face in step with the audio element (browser)."""

from __future__ import annotations

import base64
import io
import re
import wave

import numpy as np
import pytest

from workbench.app.speaking import (
    expression_spec,
    frame_at,
    frame_faps,
    phoneme_marks,
    wav_data_url,
)
from workbench.errors import WorkbenchError


@pytest.fixture(scope="module")
def bob():
    from workbench.speech.say import say

    return say("generic-a", "Bob may pay Pam")


def test_frame_at_is_the_frame_presented_at_that_time():
    fps, n = 25.0, 30
    # frame k shows from k/fps (40 ms) until the next one
    assert [frame_at(t, fps, n) for t in (0.0, 0.039, 0.040, 0.0799, 0.080)] == [0, 0, 1, 1, 2]
    assert frame_at(3 / fps, fps, n) == 3  # 0.12 is 2.9999... frames in floats
    assert frame_at(-1.0, fps, n) == 0 and frame_at(99.0, fps, n) == n - 1
    assert frame_at(float("nan"), fps, n) == 0
    with pytest.raises(WorkbenchError):
        frame_at(0.0, fps, 0)


def test_expression_spec_is_what_say_reads():
    from workbench.speech.say import parse_expression

    assert expression_spec("none", 40) is None and expression_spec("", 40) is None
    spec = expression_spec("joy", 40.4)
    assert spec == "joy:40"
    e = parse_expression(spec)
    assert (e.select1, e.intensity1) == (1, 40)  # FAP 2: joy is expression 1
    for bad in (64, -1, "x"):
        with pytest.raises(WorkbenchError, match="0..63"):
            expression_spec("joy", bad)


def test_wav_data_url_carries_the_utterance_audio(bob):
    url = wav_data_url(bob)
    head, _, data = url.partition(",")
    assert head == "data:audio/wav;base64"
    with wave.open(io.BytesIO(base64.b64decode(data))) as w:  # the standard library reads it
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate()) == (1, 2, bob.sample_rate)
        samples = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    np.testing.assert_array_equal(samples, bob.audio)


def test_phoneme_marks_sit_on_the_frame_shown_at_their_centre(bob):
    marks = phoneme_marks(bob)
    spoken = [u for u in bob.units if not u.is_pause]
    assert [m["phoneme"] for m in marks] == [u.phoneme for u in spoken]
    period = 1000.0 / bob.fps
    for m, u in zip(marks, spoken, strict=True):
        t = bob.times_ms[m["frame"]]
        assert t <= u.centre_ms + 1e-6 < t + period
        assert m["start_ms"] <= u.centre_ms <= m["end_ms"]
    # "Bob may pay Pam": b, b, m, p, p, m are bilabials (viseme 1)
    assert sum(m["viseme"] == 1 for m in marks) == 6


def test_mandarin_marks_name_their_syllables():
    from workbench.speech.say import say

    u = say("generic-a", "爸妈不", lang="zh")
    marks = phoneme_marks(u)
    assert all("syllable" in m and "group" in m for m in marks)  # every Mandarin unit
    assert [m["syllable"] for m in marks] == ["ba4", "ba4", "ma1", "ma1", "bu4", "bu4"]
    assert [m["group"] for m in marks if m["phoneme"] in "bm"] == ["I1_labial"] * 3
    assert all(m["viseme"] in range(15) for m in marks)
    assert [m["frame"] for m in marks] == sorted(m["frame"] for m in marks)


def test_frame_faps_are_the_frame_values_it_sets(bob):
    f = bob.frames[len(bob.frames) // 3]
    got = frame_faps(f)
    assert set(got) == {int(k) for k in np.flatnonzero(bob.mask)}
    for k, v in got.items():
        assert v == bob.values[f.number, k]


# -- in the browser --------------------------------------------------------------------------


def _say_state(page, key):
    return page.evaluate(f"window.trame.state.get('{key}')")


def test_speak_plays_with_sound_and_the_face_follows(page):
    from browsing import docs_screenshot, poll, view_image, wait_for_change

    page.locator("#panel-say-title").click()
    page.locator("#say-text textarea, textarea#say-text").first.fill("Bob may pay Pam")
    page.locator("#say-speak").click()
    audio = page.locator("#say-audio")
    # the sound arrives and plays (the Speak click is the gesture autoplay needs)
    poll(page, lambda: True if audio.evaluate("a => !!a.src && a.currentTime > 0") else None,
         "the utterance's sound to play")
    n, fps = _say_state(page, "say_n"), _say_state(page, "say_fps")
    duration = audio.evaluate("a => a.duration")
    assert abs(duration - n / fps) <= 1.0 / fps  # audio and frames agree to one frame
    # the frames follow the sound (no screenshots while it plays: they would slow the page)
    poll(page, lambda: True if audio.evaluate("a => a.ended") else None, "the sound to end")
    # the last request is the audio's end: the face shows the last frame
    poll(page, lambda: True if _say_state(page, "say_frame") == n - 1 else None,
         "the last frame after the sound ended")
    sent = int(_say_state(page, "say_stats").split()[0])
    assert sent >= 3  # Speak's frame 0, at least one while it played, the last
    print(f"\nSay: {n} frames over {duration:.2f} s of sound; {sent} pictures sent "
          f"({sent / duration:.1f} frames/s shown)")
    # scrub: a phoneme label seeks the sound and shows its frame (the open "a" of "Pam")
    marks = _say_state(page, "say_marks")
    p = next(m for m in marks if m["phoneme"] == "a")
    last = view_image(page)
    page.locator("#say-phonemes .v-chip", has_text=re.compile("^a$")).first.click()
    poll(page, lambda: True if _say_state(page, "say_frame") == p["frame"] else None,
         "the frame of the clicked phoneme")
    t = audio.evaluate("a => a.currentTime")
    assert frame_at(t, fps, n) == p["frame"]
    wait_for_change(page, last)
    docs_screenshot(page, "say")
    # nothing to say is one line in the page; the utterance stays
    page.locator("#say-text textarea, textarea#say-text").first.fill("   ")
    page.locator("#say-speak").click()
    poll(page, lambda: True if page.locator("#error-message").count() and "empty text" in
         page.locator("#error-message").inner_text() else None, "the message about no text")
    assert _say_state(page, "say_n") == n
