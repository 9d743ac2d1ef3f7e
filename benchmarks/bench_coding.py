"""FAP stream coding: bit rate and error on every real ``.fap`` file, and coder speed.

For each real file (../shared/data/third_party) and a speech + expression stream made by
``workbench.speech.say`` (25 fps): kbit/s at the file's fps for fap_quant 1, 4, 8, 16, 31
(default masks, and with ``--auto-mask`` at 8), next to gzip -9 and xz -9 of the ``.fap``
text at the same fps, and the lip-FAP error (max and RMS, FAPU, FAPs 3-18 and 51-60, after
the hold rule). Then encode and decode speed in frames/s on a long stream (a real file
repeated), against reading the same frames from ``.fap`` text (``read_fap``) and gunzipping
it, measured in the same run.

    .venv/bin/python benchmarks/bench_coding.py [--json out.json]
"""

from __future__ import annotations

import argparse
import gzip
import json
import lzma
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

from timing import best_of

from workbench.animation.fap import FapFrame, FapSequence, FapStream
from workbench.animation.fapfile import read_fap, write_fap
from workbench.coding.decode import decode
from workbench.coding.encode import EncodeOptions, encode
from workbench.coding.report import coding_report

QUANTS = (1, 4, 8, 16, 31)
SHARED = Path(os.environ.get("FACEWB_SHARED", Path(__file__).resolve().parents[2] / "shared"))
SPEECH_TEXT = "Bob may pay Pam a visit, then we will see what the weather does."


def real_files() -> list[Path]:
    return sorted((SHARED / "data" / "third_party").rglob("*.fap"))


def read(path: Path) -> FapSequence:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_fap(path)


def speech_sequence() -> FapSequence | None:
    """A 25 fps speech stream with a joy expression (None when espeak-ng is unavailable)."""
    try:
        from workbench.speech.say import say

        u = say(None, SPEECH_TEXT, fps=25.0, expression="joy:40")
    except Exception as exc:  # noqa: BLE001 - the benchmark goes on without it
        print(f"(no speech stream: {exc})", file=sys.stderr)
        return None
    return FapSequence(u.header, u.frames)


def text_rates(seq: FapSequence, fps: float) -> tuple[float, float, int]:
    """kbit/s of gzip -9 and xz -9 of the .fap text, and the text's size in bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        path = write_fap(Path(tmp) / "x.fap", FapStream("2.1", "x", fps, len(seq)),
                         seq.frames)
        text = path.read_bytes()
    n = len(seq)
    rate = lambda b: 8 * len(b) * fps / n / 1e3  # noqa: E731
    return rate(gzip.compress(text, 9)), rate(lzma.compress(text, preset=9)), len(text)


def rate_table(name: str, seq: FapSequence, fps: float) -> dict:
    gz, xz, size = text_rates(seq, fps)
    row = {"file": name, "fps": fps, "frames": len(seq), "text_bytes": size,
           "gzip_kbit_s": gz, "xz_kbit_s": xz, "quant": {}}
    for q, auto in [(q, False) for q in QUANTS] + [(8, True)]:
        enc = encode(seq, EncodeOptions(quant=q, fps=fps, auto_mask=auto))
        rep = coding_report(seq, enc)
        key = f"{q}{'+auto' if auto else ''}"
        row["quant"][key] = {"kbit_s": rep["kbit_s"], "bits_per_frame": rep["bits_per_frame"],
                             "intra_frames": rep["intra_frames"],
                             "lip_max_error_fapu": rep["lip_max_error_fapu"],
                             "lip_rms_error_fapu": rep["lip_rms_error_fapu"],
                             "xz_ratio": xz / rep["kbit_s"] if rep["kbit_s"] else None}
    return row


def print_rates(rows: list[dict]) -> None:
    keys = list(rows[0]["quant"])
    head = f"{'file':34s} {'fps':>4s} {'n':>5s} {'gzip':>6s} {'xz':>6s} " + " ".join(
        f"{'q' + k:>15s}" for k in keys)
    print("kbit/s at the file's fps (lip RMS error in FAPU in brackets)")
    print(head)
    for r in rows:
        cells = []
        for k in keys:
            c = r["quant"][k]
            lip = "-" if c["lip_rms_error_fapu"] is None else f"{c['lip_rms_error_fapu']:.1f}"
            cells.append(f"{c['kbit_s']:7.2f} ({lip:>5s})")
        print(f"{r['file'][:34]:34s} {r['fps']:4g} {r['frames']:5d} {r['gzip_kbit_s']:6.2f} "
              f"{r['xz_kbit_s']:6.2f} " + " ".join(f"{c:>15s}" for c in cells))


def speed(seq: FapSequence, repeat: int, quant: int = 8) -> dict:
    """Encode / decode frames per second on ``seq`` repeated ``repeat`` times."""
    frames = [FapFrame(i, f.values, f.mask, f.viseme, f.expression)
              for i, f in enumerate(list(seq.frames) * repeat)]
    fps = seq.header.fps or 25.0
    big = FapSequence(FapStream("2.1", "speed", fps, len(frames), 0), frames)
    opts = EncodeOptions(quant=quant)
    enc = encode(big, opts)
    decode(enc.data)  # warm (kernels loaded)
    n = len(frames)
    t_enc = best_of(lambda: encode(big, opts))
    t_dec = best_of(lambda: decode(enc.data))
    # CPU time too: on a shared machine wall clock mostly measures the other processes
    cpu = []
    for _ in range(3):
        c = time.process_time()
        decode(enc.data)
        cpu.append(time.process_time() - c)
    t_obj = best_of(lambda: decode(enc.data).frames, repeat=1)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_fap(Path(tmp) / "big.fap", big.header, frames)
        t_text = best_of(lambda: read_fap(path), repeat=1)
        gz = gzip.compress(path.read_bytes(), 9)
        t_gunzip = best_of(lambda: gzip.decompress(gz))
    return {"frames": n, "faps_per_frame": int(frames[0].mask[3:].sum()), "quant": quant,
            "encode_frames_s": n / t_enc, "decode_frames_s": n / t_dec,
            "decode_cpu_frames_s": n / min(cpu),
            "decode_to_fapframes_frames_s": n / t_obj, "read_fap_text_frames_s": n / t_text,
            "gunzip_text_frames_s": n / t_gunzip}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = ap.parse_args()
    print(f"load average at start: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f} (2 cores)")
    rows = []
    speech = speech_sequence()
    if speech is not None:
        rows.append(rate_table("say(): speech + joy, 25 fps", speech, 25.0))
    files = real_files()
    for path in files:
        seq = read(path)
        if not len(seq):
            continue
        rows.append(rate_table(str(path.relative_to(SHARED / "data" / "third_party")), seq,
                               seq.header.fps or 25.0))
    print_rates(rows)
    t = time.perf_counter()
    repeat = 500
    sp = speed(read(SHARED / "data" / "third_party" / "xface" / "joy.fap"), repeat)
    print(f"\nspeed on xface/joy.fap x {repeat} ({sp['frames']} frames, "
          f"{sp['faps_per_frame']} FAPs per frame, fap_quant {sp['quant']}), frames/s:")
    base = sp["read_fap_text_frames_s"]
    for k in ("encode_frames_s", "decode_frames_s", "decode_cpu_frames_s",
              "decode_to_fapframes_frames_s",
              "read_fap_text_frames_s", "gunzip_text_frames_s"):
        print(f"  {k:32s} {sp[k]:12.0f}   x{sp[k] / base:7.2f} vs read_fap of the text")
    print(f"(speed part took {time.perf_counter() - t:.1f} s; load average now "
          f"{os.getloadavg()[0]:.2f})")
    if args.json:
        args.json.write_text(json.dumps({"rates": rows, "speed": sp}, indent=1))


if __name__ == "__main__":
    main()
