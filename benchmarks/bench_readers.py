"""Hostile lines: the old whole-line number regex against the linear one (issue 13).

Prints, for a ``.fap`` value line of N values ``1234`` ending in the bad token ``12x``, the
time of the former pattern (``\\d+\\.?\\d*`` repeated: exponential in N, so only small N) and
of the reader's pattern now, each as a ratio to a baseline measured in the same run: a plain
``str.split`` of the same line. Then the reader on a long well-formed file, as a ratio to
the naive parse (split + float per value line) of the same file.

    .venv/bin/python benchmarks/bench_readers.py
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

from timing import best_of

from workbench.animation.fapfile import _NUM_LINE_RE, read_fap

OLD_NUM = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
OLD_LINE = re.compile(rf"{OLD_NUM}(?:\s+{OLD_NUM})*", re.ASCII)


def hostile_line(n: int) -> str:
    return "0 " + " ".join(["1234"] * (n - 1)) + " 12x"


def main() -> None:
    print("value line of N values ending in '12x': time / time of line.split()")
    print(f"{'N':>6} {'old pattern':>14} {'new pattern':>14}")
    for n in (6, 8, 10, 1000, 100_000):
        line = hostile_line(n)
        base = best_of(line.split, repeat=5)
        new = best_of(lambda s=line: _NUM_LINE_RE.fullmatch(s), repeat=5) / base
        old = (f"{best_of(lambda s=line: OLD_LINE.fullmatch(s), repeat=1) / base:14.0f}"
               if n <= 10 else f"{'(hours)':>14}")
        print(f"{n:>6} {old} {new:14.1f}")

    mask = " ".join("1" if 3 <= k <= 50 else "0" for k in range(1, 69))
    values = " ".join(str(k * 7 % 400 - 200) for k in range(48))
    n_frames = 20_000
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "long.fap"
        p.write_text(f"2.1 long 25 {n_frames}\n"
                     + "".join(f"{mask}\n{i} {values}\n" for i in range(n_frames)))

        def naive() -> None:
            with open(p) as fh:
                for k, raw in enumerate(fh):
                    if k and k % 2 == 0:
                        [float(t) for t in raw.split()]

        base = best_of(naive)
        reader = best_of(lambda: read_fap(p))
    print(f"\nread_fap on {n_frames} frames of 48 values: {reader:.3f} s, "
          f"{reader / base:.1f}x the naive split+float parse ({base:.3f} s)")


if __name__ == "__main__":
    main()
