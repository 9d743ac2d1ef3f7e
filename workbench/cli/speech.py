"""``facewb say|phonemes``: text -> timed phonemes -> a talking face (.fap, WAV, MP4 with sound)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from workbench.cli.core import JsonOpt, PointsOpt, SizeOpt, View, ViewOpt, app, out, print_json
from workbench.errors import WorkbenchError

LangOpt = Annotated[str, typer.Option("--lang", "-l", help="Language: en, en-us or zh.")]
RateOpt = Annotated[
    int | None, typer.Option("--rate", help="Speaking rate, words per minute (espeak-ng 175).")
]

#: What ``-o`` may name, by suffix.
FAP_SUFFIX, WAV_SUFFIX = ".fap", ".wav"


def _kind(path: Path, option: str) -> str:
    """``video``, ``fap`` or ``wav`` from a file name, or a one-line error."""
    from workbench.view.render import VIDEO_SUFFIXES

    suffix = path.suffix.lower()
    if suffix in VIDEO_SUFFIXES:
        return "video"
    if suffix == FAP_SUFFIX:
        return "fap"
    if suffix == WAV_SUFFIX:
        return "wav"
    raise WorkbenchError(f"{option} {path}: give a {', '.join(VIDEO_SUFFIXES)}, .fap or .wav "
                         "file (the suffix says which)")


def _model_and_text(words: list[str]) -> tuple[str | None, str]:
    if len(words) == 1:
        return None, words[0]
    if len(words) == 2:
        return words[0], words[1]
    raise WorkbenchError(f"say takes [MODEL] \"TEXT\" (got {len(words)} arguments; quote the "
                         "text)")


@app.command()
def phonemes(
    text: Annotated[str, typer.Argument(help="What to say (English, 汉字, or pinyin ni3 hao3).")],
    lang: LangOpt = "en",
    rate: RateOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """The timed phonemes of a text with their MPEG-4 visemes (and Mandarin groups)."""
    from workbench import mpeg4
    from workbench.speech.say import phonemes as run_phonemes

    units, synthesis = run_phonemes(text, lang, rate)
    rows = [u.as_dict() for u in units]
    if as_json:
        print_json(rows)
        return
    zh = any("group" in r for r in rows)
    cols = ["start ms", "end ms", "phoneme", "viseme", "class", "espeak"]
    if zh:
        cols[3:3] = ["group", "syllable", "char"]
    t = Table(*cols, title=f"{synthesis.voice}: {text!r} ({synthesis.duration_ms:.0f} ms)")
    for r in rows:
        cells = [f"{r['start_ms']:.0f}", f"{r['end_ms']:.0f}",
                 r["phoneme"] + (f" ({r['part']})" if "part" in r else ""),
                 f"{r['viseme']} {mpeg4.viseme(r['viseme']).name}", r["class"], r["espeak"]]
        if zh:
            cells[3:3] = [r.get("group", ""), r.get("syllable", ""), r.get("character") or ""]
        t.add_row(*cells)
    out.print(t)


@app.command()
def say(
    words: Annotated[list[str], typer.Argument(help="[MODEL] \"TEXT\": mesh file or dataset "
                                                    "name (default generic-a), then the text.")],
    lang: LangOpt = "en",
    expression: Annotated[
        str | None, typer.Option("--expression", help="Expression NAME[:INTENSITY 0-63] on "
                                                      "top of speech, e.g. joy:40.")
    ] = None,
    fps: Annotated[float, typer.Option("--fps", help="Frames per second.")] = 25.0,
    coarticulation: Annotated[
        bool, typer.Option("--coarticulation/--no-coarticulation",
                           help="Dominance blending, or plain ramps between visemes.")
    ] = True,
    output: Annotated[
        Path, typer.Option("-o", "--output", help="out.mp4 (video with sound), out.fap or "
                                                  "out.wav.")
    ] = Path("say.mp4"),
    fap_out: Annotated[Path | None, typer.Option("--fap-out", help="Also write a .fap.")] = None,
    wav_out: Annotated[Path | None, typer.Option("--wav-out", help="Also write a WAV.")] = None,
    report: Annotated[
        Path | None, typer.Option("--report", help="JSON: fps, timed phonemes, lip gap per "
                                                   "frame (MNS0).")
    ] = None,
    rate: RateOpt = None,
    points: PointsOpt = None,
    size: SizeOpt = "640x480",
    view: ViewOpt = View.front,
) -> None:
    """Make a face say a text: an MP4 with sound, a .fap stream and/or a WAV."""
    from workbench.cli.core import size_of
    from workbench.datasets import resolve_model
    from workbench.speech.say import say as run_say

    model_name, text = _model_and_text(words)
    if not (math.isfinite(fps) and 0 < fps <= 1000):
        raise WorkbenchError(f"--fps {fps}: give a frame rate between 0 and 1000 frames/s")
    kinds = {"video": None, "fap": fap_out, "wav": wav_out}
    main = _kind(output, "-o")
    if kinds[main] is not None and kinds[main] != output:
        raise WorkbenchError(f"-o {output} and --{main}-out {kinds[main]}: give one {main} file")
    kinds[main] = output
    for opt, path, kind in (("--fap-out", fap_out, "fap"), ("--wav-out", wav_out, "wav")):
        if path is not None and _kind(path, opt) != kind:
            raise WorkbenchError(f"{opt} {path}: must end in .{kind}")
    wh = size_of(size) if kinds["video"] is not None else None
    m = resolve_model(model_name, points)
    utt = run_say(m, text, lang=lang, fps=fps, coarticulation=coarticulation,
                  expression=expression, rate=rate)
    rig = None
    if kinds["video"] is not None or report is not None:
        from workbench.animation.rig import build_rig

        rig = build_rig(m)
    doc = None
    if report is not None:  # before any file is written: a model without lips fails here
        from workbench.view.speechvideo import lip_gaps

        gaps = lip_gaps(rig, utt.frames)
        doc = {
            "text": utt.text, "lang": utt.lang, "voice": utt.voice, "model": m.name,
            "fps": utt.fps, "coarticulation": utt.coarticulation,
            "expression": None if utt.expression is None else list(utt.expression.fields()),
            "duration_ms": round(utt.duration_ms, 2), "n_frames": len(utt.frames),
            "phonemes": utt.phoneme_rows(),
            "frames": [{"t_ms": round(float(t), 3), "lip_gap_mns": round(float(g), 5)}
                       for t, g in zip(utt.times_ms, gaps, strict=True)],
        }
    written = []
    if kinds["video"] is not None:
        from workbench.view.speechvideo import speech_video

        written.append(speech_video(rig, utt, kinds["video"], size=wh, view=view.value))
    if kinds["fap"] is not None:
        written.append(utt.write_fap(kinds["fap"]))
    if kinds["wav"] is not None:
        written.append(utt.write_wav(kinds["wav"]))
    if doc is not None:
        from workbench.atomic import atomic_write

        with atomic_write(report) as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")
        written.append(report)
    out.print(f"said {utt.text!r} ({utt.voice}, {utt.duration_ms / 1000:.2f} s, "
              f"{len(utt.frames)} frames at {utt.fps:g} fps): wrote "
              + ", ".join(str(p) for p in written))
