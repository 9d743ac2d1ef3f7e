"""Render the pictures of ``docs/coding.md`` (matplotlib, and one plugin render).

- ``docs/img/coding-rate-error.png``: bit rate (kbit/s) against lip RMS error (FAPU) for
  fap_quant 1..31 on a speech stream and four real files, default masks and --auto-mask,
  with xz of the ``.fap`` text marked on the rate axis;
- ``coding-bits.png``: bits of every frame of Xface's ``beg.fap`` at fap_quant 8 (intra frames
  at its mask changes) and with --auto-mask (one intra frame);
- ``coding-trajectory.png``: open_jaw and lower_t_midlip of the speech stream, original and
  decoded at fap_quant 4 and 16, and the error within half a step;
- ``coding-latency.png``: the live path on loopback: send -> decoded-frame latency of a 25 fps
  stream played in real time into a ``LiveReceiver``;
- ``coding-plugin.png``: the coding-error plugin on generic-a at fap_quant 16.

The real files are third-party (``../shared``); without them only the speech stream is drawn.
Run from the repository:
``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow .venv/bin/python docs/make_coding_figures.py``.
"""

from __future__ import annotations

import asyncio
import os
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from workbench.animation.fap import FapSequence, hold_values  # noqa: E402
from workbench.animation.fapfile import read_fap  # noqa: E402
from workbench.coding.decode import decode  # noqa: E402
from workbench.coding.encode import EncodeOptions, encode  # noqa: E402
from workbench.coding.report import coding_report  # noqa: E402

HERE = Path(__file__).resolve().parent
IMG = HERE / "img"
THIRD = Path(os.environ.get("FACEWB_SHARED", HERE.parents[1] / "shared")) / "data" / "third_party"
FILES = ("xface/joy.fap", "xface/beg.fap", "greta_cpp/bari21_1.fap", "vreng/jag.fap")
QUANTS = (1, 2, 4, 8, 16, 31)
SPEECH = ("Bob may pay Pam a visit, then we will see what the weather does. The quick brown "
          "fox jumps over the lazy dog.")


def speech() -> FapSequence:
    from workbench.speech.say import say

    u = say(None, SPEECH, fps=25.0, expression="joy:40")
    return FapSequence(u.header, u.frames)


def streams() -> dict[str, FapSequence]:
    out = {"say(): speech + joy": speech()}
    for name in FILES:
        path = THIRD / name
        if path.exists():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                out[name] = read_fap(path)
    return out


def xz_rate(seq: FapSequence) -> float:
    import lzma
    import tempfile

    from workbench.animation.fapfile import write_fap

    with tempfile.TemporaryDirectory() as tmp:
        text = write_fap(Path(tmp) / "x.fap", seq.header, seq.frames).read_bytes()
    return 8 * len(lzma.compress(text, preset=9)) * seq.header.fps / len(seq) / 1e3


def rate_error(all_streams: dict[str, FapSequence]) -> None:
    fig, ax = plt.subplots(figsize=(8, 5.2), dpi=110)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ax.axvspan(0, 1.0, ymax=3.0 / 20, color="#d9f0d3", zorder=0)
    ax.text(0.32, 3.3, "goal: <= 1 kbit/s, lip RMS < 3 FAPU", fontsize=8, color="#2d7a2d")
    for c, (name, seq) in zip(colours, all_streams.items(), strict=False):
        for auto, style in ((False, "-o"), (True, "--s")):
            pts = []
            for q in QUANTS:
                rep = coding_report(seq, encode(seq, EncodeOptions(quant=q, auto_mask=auto)))
                pts.append((rep["kbit_s"], rep["lip_rms_error_fapu"]))
            x, y = np.array(pts).T
            ax.plot(x, y, style, color=c, ms=4, lw=1.4,
                    label=f"{name}{' (auto-mask)' if auto else ''}")
            if not auto:
                for q, xi, yi in zip(QUANTS, x, y, strict=True):
                    if q in (1, 8, 31):
                        ax.annotate(f"q{q}", (xi, yi), fontsize=7, xytext=(3, 3),
                                    textcoords="offset points", color=c)
        ax.plot([xz_rate(seq)], [0], "x", color=c, ms=9, mew=2, clip_on=False)
    ax.set_xscale("log")
    ax.set_xlim(0.3, 12)
    ax.set_ylim(0, 20)
    ax.set_xlabel("bit rate at the stream's frame rate (kbit/s, log)   x: xz -9 of the .fap text")
    ax.set_ylabel("lip RMS error (FAPU, FAPs 3-18, 51-60)")
    ax.set_title("MPEG-4 FAP stream: rate against lip error, fap_quant 1..31")
    ax.legend(fontsize=7, ncol=2, loc="upper right")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(IMG / "coding-rate-error.png")
    plt.close(fig)


def bits_per_frame(seq: FapSequence) -> None:
    fig, ax = plt.subplots(figsize=(8, 3.4), dpi=110)
    for auto, colour in ((False, "#c0392b"), (True, "#2471a3")):
        enc = encode(seq, EncodeOptions(quant=8, auto_mask=auto))
        ax.step(np.arange(enc.n_frames), enc.frame_bits, where="mid", color=colour, lw=1.2,
                label=f"{'auto-mask' if auto else 'masks of the file'}: {enc.kbit_s:.2f} kbit/s, "
                      f"{int(enc.intra.sum())} intra frames")
    ax.set_yscale("log")
    ax.set_xlabel("frame")
    ax.set_ylabel("bits (log)")
    ax.set_title("Bits per frame, xface/beg.fap at fap_quant 8: an intra frame at every mask "
                 "change", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(IMG / "coding-bits.png")
    plt.close(fig)


def trajectory(seq: FapSequence) -> None:
    faps = (3, 4)
    orig = hold_values(seq.frames)
    t = 1000 * np.arange(len(seq)) / seq.header.fps
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), dpi=110, sharex=True,
                             gridspec_kw={"height_ratios": [2, 1]})
    for k, colour in zip(faps, ("#1f77b4", "#ff7f0e"), strict=True):
        axes[0].plot(t, orig[:, k], color=colour, lw=2, label=f"FAP {k} original")
    for q, marker in ((4, "."), (16, "x")):
        back = hold_values(decode(encode(seq, EncodeOptions(quant=q)).data).frames)
        for k, colour in zip(faps, ("#1f77b4", "#ff7f0e"), strict=True):
            axes[0].plot(t, back[:, k], marker, color=colour, ms=4,
                         label=f"FAP {k} decoded, fap_quant {q}")
            axes[1].plot(t, back[:, k] - orig[:, k], marker + "-" if marker == "." else marker,
                         color=colour, lw=0.6, ms=3, label=f"FAP {k}, q {q}")
        for qp in (2, 4):  # half a step of lower_t_midlip (QP 2) and open_jaw (QP 4)
            axes[1].axhline(qp * q / 2, color="grey", lw=0.6, ls=":")
            axes[1].axhline(-qp * q / 2, color="grey", lw=0.6, ls=":")
    axes[0].set_ylabel("FAPU")
    axes[0].set_title("Speech stream (say()): original and decoded lip FAPs", fontsize=10)
    axes[0].legend(fontsize=7, ncol=3)
    axes[1].set_ylabel("decoded - original")
    axes[1].set_title("dotted: half a step (QP x fap_quant / 2) of FAP 4 (QP 2) and FAP 3 "
                      "(QP 4)", fontsize=8)
    axes[1].set_xlabel("ms")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(IMG / "coding-trajectory.png")
    plt.close(fig)


def latency(seq: FapSequence) -> dict:
    from workbench.coding.live import LiveReceiver, Prepared, send_stream

    enc = encode(seq, EncodeOptions(quant=4, intra_every=25))
    prep = Prepared(tuple(enc.messages()), tuple(float(n) / 25 for n in enc.numbers), 25.0,
                    enc.name)
    with LiveReceiver() as rx:
        asyncio.run(send_stream(rx.url, prep, realtime=True))
        rx.wait_frames(enc.n_frames, 30)
        lat = np.array(rx.latencies())
        st = rx.stats()
    load = os.getloadavg()[0]
    fig, ax = plt.subplots(figsize=(6.5, 3.2), dpi=110)
    ax.hist(lat, bins=40, color="#2471a3")
    ax.set_xlabel("send -> decoded frame (ms), loopback")
    ax.set_ylabel("frames")
    ax.set_title(f"Live path: {st.frames_received} frames at 25 fps, dropped {st.frames_dropped}; "
                 f"median {np.median(lat):.2f} ms, 99% {np.percentile(lat, 99):.2f} ms "
                 f"(load {load:.1f})", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(IMG / "coding-latency.png")
    plt.close(fig)
    return {"median_ms": float(np.median(lat)), "p99_ms": float(np.percentile(lat, 99)),
            "frames": st.frames_received, "dropped": st.frames_dropped, "load": load}


def plugin_picture() -> None:
    from workbench.api import Workbench

    Workbench("generic-a").save("coding-error", IMG / "coding-plugin.png", quant=16)


def main() -> None:
    IMG.mkdir(exist_ok=True)
    all_streams = streams()
    rate_error(all_streams)
    if "xface/beg.fap" in all_streams:
        bits_per_frame(all_streams["xface/beg.fap"])
    sp = all_streams["say(): speech + joy"]
    trajectory(sp)
    print("latency", latency(sp))
    plugin_picture()


if __name__ == "__main__":
    main()
