"""``facewb say`` / ``facewb phonemes`` as a user runs them: the JSON contracts, the MP4 with
sound lasting as long as its audio (±1 frame, measured by decoding both streams with ffmpeg),
and bad input as one line, exit code 2 and no file left behind."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from workbench.cli.core import main
from workbench.speech.wav import read_wav
from workbench.view.speechvideo import ffmpeg_exe


def facewb(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """Run ``facewb`` in this process: (exit code, stdout, stderr)."""
    monkeypatch.setattr(sys, "argv", ["facewb", *args])
    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit) as done:
        main()
    captured = capsys.readouterr()
    return int(done.value.code or 0), captured.out, captured.err


def test_phonemes_json_has_the_contract_keys(monkeypatch, capsys):
    code, out, _ = facewb(monkeypatch, capsys, "phonemes", "Bob may pay Pam", "--json")
    assert code == 0
    rows = json.loads(out)
    assert {"phoneme", "start_ms", "end_ms", "viseme"} <= set(rows[0])
    assert [r["viseme"] for r in rows if r["phoneme"] in "bpm"] == [1] * 6
    code, out, _ = facewb(monkeypatch, capsys, "phonemes", "爸妈", "--lang", "zh", "--json")
    rows = json.loads(out)
    assert all({"phoneme", "start_ms", "end_ms", "viseme", "group", "syllable"} <= set(r)
               for r in rows)
    assert [r["group"] for r in rows if r["phoneme"] == "b"] == ["I1_labial"]
    code, out, _ = facewb(monkeypatch, capsys, "phonemes", "ni3 hao3", "--lang", "zh")
    assert code == 0 and "I3_apical" in out


def _stream_seconds(path) -> tuple[float, float]:
    """(video, audio) durations of an MP4, by decoding each stream with ffmpeg to the end."""
    res = subprocess.run([ffmpeg_exe(), "-hide_banner", "-nostats", "-i", str(path), "-map",
                          "0:v:0", "-f", "null", "-", "-map", "0:a:0", "-f", "wav", "-"],
                         capture_output=True, check=True)
    text = res.stderr.decode("utf-8", "replace")
    frames = int(re.findall(r"frame=\s*(\d+)", text)[-1])
    fps = float(re.search(r"(\d+(?:\.\d+)?) fps", text).group(1))
    rate = int(re.search(r"Audio: aac.*?, (\d+) Hz", text).group(1))
    wav = res.stdout
    n_samples = (len(wav) - 44) // 2  # 16-bit mono PCM after the 44-byte RIFF header
    return frames / fps, n_samples / rate


def test_say_writes_mp4_with_sound_fap_wav_and_report(monkeypatch, capsys, tmp_path):
    mp4, fap, wav, rep = (tmp_path / n for n in ("a.mp4", "a.fap", "a.wav", "r.json"))
    code, out, err = facewb(monkeypatch, capsys, "say", "generic-a", "Bob may pay Pam.",
                            "-o", str(mp4), "--fap-out", str(fap), "--wav-out", str(wav),
                            "--report", str(rep), "--size", "160x120")
    assert code == 0, err
    doc = json.loads(rep.read_text())
    assert doc["fps"] == 25
    assert all({"phoneme", "start_ms", "end_ms", "viseme"} <= set(r) for r in doc["phonemes"])
    frames = doc["frames"]
    assert {"t_ms", "lip_gap_mns"} <= set(frames[0])
    audio, rate = read_wav(wav)
    assert len(frames) == round(len(audio) / rate * 25)
    # the lips are closed at every bilabial centre of the report, open in between
    gaps = np.array([f["lip_gap_mns"] for f in frames])
    for r in doc["phonemes"]:
        if r["phoneme"] in ("b", "p", "m"):
            k = int(round((r["start_ms"] + r["end_ms"]) / 2 * 25 / 1000))
            assert gaps[k] < 0.05
    assert gaps.max() > 0.3
    video_s, audio_s = _stream_seconds(mp4)
    assert abs(video_s - len(frames) / 25) < 1e-6
    # AAC adds encoder padding (< 1 frame); the sound is the WAV's
    assert abs(audio_s - len(audio) / rate) <= 1 / 25
    assert abs(video_s - audio_s) <= 1 / 25
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.fap", "a.mp4", "a.wav", "r.json"]


@pytest.mark.parametrize("args, fragment", [
    (["say", "", "-o", "x.fap"], "empty text"),
    (["say", "hello", "--lang", "fr", "-o", "x.fap"], "unsupported language 'fr'"),
    (["say", "...", "-o", "x.fap"], "nothing to speak"),
    (["say", "你好 world", "--lang", "zh", "-o", "x.wav"], "pypinyin"),
    (["say", "我有3个", "--lang", "zh", "-o", "x.mp4"], "'3'"),
    (["say", "hello", "-o", "x.txt"], "the suffix says which"),
    (["say", "hello", "--expression", "glee:40", "-o", "x.fap"], "--expression"),
    (["say", "hello", "--fps", "0", "-o", "x.fap"], "--fps"),
    (["say", "generic-a", "hello", "extra", "-o", "x.fap"], "quote the text"),
    (["phonemes", "", "--lang", "en"], "empty text"),
    (["phonemes", "hi", "--lang", "xx"], "unsupported language"),
])
def test_bad_input_is_one_line_exit_2_and_no_file(monkeypatch, capsys, tmp_path, args, fragment):
    monkeypatch.chdir(tmp_path)
    code, _, err = facewb(monkeypatch, capsys, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("facewb: error:"), err
    assert fragment in lines[0]
    assert list(tmp_path.iterdir()) == []
