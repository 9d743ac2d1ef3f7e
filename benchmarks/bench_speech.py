"""Speech speed: real-time factor of text -> FAP stream, and render time per second of speech.

Times, in the same run, on one core (numba / BLAS threads pinned to 1):

- baseline: espeak-ng alone speaking the text (``workbench.speech.tts.synthesize``: the
  forked engine, audio and phoneme events), the floor of any text -> speech pipeline here;
- ``say``: the whole text -> FAP stream pipeline (TTS, phonemes -> visemes / Mandarin
  groups, targets, dominance blending at 25 fps, closed lips at every /p b m/, expression,
  FAP frames), with and without co-articulation;

printing seconds of speech per second of computing (real-time factor, aim >= 50x) and the
ratio to the baseline; then, for a short sentence, the MP4 with sound on generic-a
(``workbench.view.speechvideo.speech_video``: the project's animate path plus the mux)
against the silent render alone, as seconds of computing per second of speech.

    python benchmarks/bench_speech.py [--repeat 3] [--size 320x240] [--no-render]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

from timing import best_of  # noqa: E402

from workbench.datasets import resolve_model  # noqa: E402
from workbench.speech.say import LANGUAGES, say  # noqa: E402
from workbench.speech.tts import synthesize  # noqa: E402

TEXTS = {
    "en": ("The quick brown fox jumps over the lazy dog. Pack my box with five dozen liquor "
           "jugs. Bob may pay Pam, and the five boxing wizards jump quickly, while Sphinx of "
           "black quartz judges my vow."),
    "zh": ("爸爸妈妈不怕。我们喜欢学习中文，黄鹤楼在武汉。今天天气很好，我们一起去公园散步吧。"),
}
SHORT = "Bob may pay Pam."


def bench_stream(model, repeat: int) -> None:
    print("text -> FAP stream (no rendering), one core")
    print(f"{'lang':5} {'speech s':>9} {'espeak ms':>10} {'say ms':>8} {'plain ms':>9} "
          f"{'RTF say':>8} {'RTF plain':>9} {'say/espeak':>11}")
    for lang, text in TEXTS.items():
        from workbench.speech.mandarin import read_text

        voice = LANGUAGES[lang][1]
        spoken = text
        if voice is None:
            _, voice, spoken = read_text(text)
        duration = synthesize(spoken, voice).duration_ms / 1000.0
        t_tts = best_of(lambda: synthesize(spoken, voice), repeat)  # noqa: B023
        t_say = best_of(lambda: say(model, text, lang=lang), repeat)  # noqa: B023
        t_plain = best_of(lambda: say(model, text, lang=lang, coarticulation=False),  # noqa: B023
                          repeat)
        print(f"{lang:5} {duration:9.2f} {1000 * t_tts:10.1f} {1000 * t_say:8.1f} "
              f"{1000 * t_plain:9.1f} {duration / t_say:7.0f}x {duration / t_plain:8.0f}x "
              f"{t_say / t_tts:10.2f}x")


def bench_render(model, size: tuple[int, int]) -> None:
    from workbench.animation.rig import build_rig
    from workbench.view.render import animate
    from workbench.view.speechvideo import speech_video

    rig = build_rig(model)
    utt = say(model, SHORT)
    seconds = utt.duration_ms / 1000.0
    with tempfile.TemporaryDirectory() as tmp:
        animate(rig, utt.frames[:2], Path(tmp) / "warm.mp4", fps=utt.fps, size=size,
                progress=False)  # shaders, codec
        t = time.perf_counter()
        animate(rig, utt.frames, Path(tmp) / "silent.mp4", fps=utt.fps, size=size,
                progress=False)
        t_silent = time.perf_counter() - t
        t = time.perf_counter()
        speech_video(rig, utt, Path(tmp) / "say.mp4", size=size, progress=False)
        t_video = time.perf_counter() - t
    print(f"\nrender included, generic-a {size[0]}x{size[1]}, {SHORT!r} ({seconds:.2f} s, "
          f"{len(utt.frames)} frames)")
    print(f"silent animate (baseline): {t_silent / seconds:6.2f} s per second of speech")
    print(f"MP4 with sound           : {t_video / seconds:6.2f} s per second of speech "
          f"({t_video / t_silent:.2f}x the baseline)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--no-render", action="store_true")
    args = ap.parse_args()
    print(f"load average: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f} (2 cores)")
    model = resolve_model("generic-a")
    say(model, SHORT)  # warm-up: the espeak-ng helper process, numpy paths
    bench_stream(model, args.repeat)
    if not args.no_render:
        w, h = (int(v) for v in args.size.lower().split("x"))
        bench_render(model, (w, h))


if __name__ == "__main__":
    main()
