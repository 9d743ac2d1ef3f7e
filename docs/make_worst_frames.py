"""Print the "Worst frames of every real file" table of docs/animation.md.

Every frame of every ``.fap`` file under ``third_party/`` (held values) posed on
generic-a, generic-b and song; per model and file, the most triangles turned over against
the neutral face (all parts, :func:`workbench.animation.quality.pose_changes`, the count of
``facewb pose --report``), the frame where that happens and how many frames fold at all.
Writes the counts as JSON (``--json PATH``) so that two runs can be compared
(``--before PATH`` prints both columns). Needs ``../shared`` (the files are third-party
and are never copied into the repository).

Run: ``.venv/bin/python docs/make_worst_frames.py --json /tmp/after.json [--before B.json]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from workbench.animation.fapfile import read_fap
from workbench.animation.quality import pose_changes
from workbench.animation.rig import build_rig

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_contact_sheet import THIRD, heads  # noqa: E402

MODELS = ("generic-a", "generic-b", "song")


def worst_frames(models=MODELS, files=None) -> dict[str, dict[str, list[int]]]:
    """Model -> file -> [frames, worst count, worst frame, frames folding]."""
    paths = sorted(THIRD.rglob("*.fap")) if files is None else [THIRD / f for f in files]
    out: dict[str, dict[str, list[int]]] = {}
    for model in heads():
        if model.name not in models:
            continue
        rig = build_rig(model)
        row = out.setdefault(model.name, {})
        for path in paths:
            held = read_fap(path).values_held()
            counts = [sum(c.flipped_triangles for c in pose_changes(model, rig.pose(v)).values())
                      for v in held]
            k = int(np.argmax(counts))
            row[str(path.relative_to(THIRD))] = [len(counts), int(counts[k]), k,
                                                 int(np.count_nonzero(counts))]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the counts here")
    ap.add_argument("--before", type=Path, help="counts of an earlier run to compare with")
    ap.add_argument("--models", default=",".join(MODELS))
    args = ap.parse_args()
    if not THIRD.exists():
        print(f"{THIRD} is absent: nothing to measure", file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    table = worst_frames(tuple(args.models.split(",")))
    print(f"# {time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}")
    if args.json:
        args.json.write_text(json.dumps(table, indent=1))
    before = json.loads(args.before.read_text()) if args.before else table
    print("| model | file | frames | worst before (frame) | worst after (frame) "
          "| frames folding before → after |\n|---|---|---:|---:|---:|---|")
    for m, row in table.items():
        for f, (n, worst, k, folding) in row.items():
            b = before.get(m, {}).get(f, [n, 0, 0, 0])
            if worst or b[1]:
                print(f"| {m} | {f} | {n} | {b[1]} ({b[2]}) | {worst} ({k}) "
                      f"| {b[3]} → {folding} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
