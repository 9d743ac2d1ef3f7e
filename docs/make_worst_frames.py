"""Print the "Worst frames of every real file" table of docs/animation.md.

Every frame of every ``.fap`` file under ``third_party/`` (held values) posed on every head
the contact sheet shows, twice: the rig's own displacement (``Rig.pose(...,
untangle=False)``) and the picture's pose, with the fold guard
(:mod:`workbench.animation.foldguard`). Per model and file, the most triangles turned over
against the neutral face turned as the frame turns each part (all parts,
:func:`workbench.animation.quality.pose_changes` with the motion's turns, the count of
``facewb pose --report``), the frame where that happens and how many frames fold
at all, without and with the guard; and the guard's largest CPU time on one frame
(``time.process_time``). Writes the counts as JSON (``--json PATH``). Needs ``../shared``
(the files are third-party and are never copied into the repository).

Run: ``.venv/bin/python docs/make_worst_frames.py --json /tmp/worst.json [--models a,b]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from workbench.animation.fapfile import read_fap
from workbench.animation.quality import motion_turns, pose_changes
from workbench.animation.rig import build_rig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_contact_sheet import THIRD, heads  # noqa: E402


def _flips(model, posed, turns) -> int:
    return sum(c.flipped_triangles for c in pose_changes(model, posed, turns).values())


def _worst(counts: list[int]) -> list[int]:
    k = int(np.argmax(counts))
    return [int(counts[k]), k, int(np.count_nonzero(counts))]


def worst_frames(models=None, files=None) -> dict[str, dict[str, list]]:
    """Model -> file -> [frames, worst raw, its frame, frames folding raw, worst guarded,
    its frame, frames folding guarded, largest guard CPU time on a frame (ms)]."""
    paths = sorted(THIRD.rglob("*.fap")) if files is None else [THIRD / f for f in files]
    out: dict[str, dict[str, list]] = {}
    for model in heads():
        if models is not None and model.name not in models:
            continue
        rig = build_rig(model)
        row = out.setdefault(model.name, {})
        for path in paths:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the files' format remarks, not ours
                held = read_fap(path).values_held()
            raw, guarded, cost = [], [], 0.0
            for v in held:
                m = rig.motion(v)
                t0 = time.process_time()
                a = rig.pose(m, untangle=False)
                t1 = time.process_time()
                b = rig.pose(m)
                cost = max(cost, (time.process_time() - t1) - (t1 - t0))
                turns = motion_turns(model, m)
                raw.append(_flips(model, a, turns))
                guarded.append(_flips(model, b, turns))
            row[str(path.relative_to(THIRD))] = [len(held), *_worst(raw), *_worst(guarded),
                                                 round(1e3 * cost, 1)]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the counts here")
    ap.add_argument("--models", help="comma-separated head names (default: every head)")
    args = ap.parse_args()
    if not THIRD.exists():
        print(f"{THIRD} is absent: nothing to measure", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    table = worst_frames(None if not args.models else tuple(args.models.split(",")))
    print(f"# {time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}")
    if args.json:
        args.json.write_text(json.dumps(table, indent=1))
    print("| model | file | frames | worst without the guard (frame) | worst with it (frame) "
          "| frames folding without → with | guard's slowest frame (ms CPU) |\n"
          "|---|---|---:|---:|---:|---|---:|")
    for m, row in table.items():
        for f, (n, worst, k, folding, gworst, gk, gfolding, cost) in row.items():
            if worst or gworst:
                print(f"| {m} | {f} | {n} | {worst} ({k}) | {gworst} ({gk}) "
                      f"| {folding} → {gfolding} | {cost:g} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
