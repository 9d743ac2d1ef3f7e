"""``python -m facewb_datasets.facegen [--out datasets] [--pictures]``: regenerate both models."""

from __future__ import annotations

import argparse
from pathlib import Path

from facewb_datasets.facegen.dataset import write_dataset
from facewb_datasets.facegen.variants import VARIANTS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m facewb_datasets.facegen", description=__doc__)
    ap.add_argument("--out", default="datasets", help="folder holding one folder per model")
    ap.add_argument("--pictures", action="store_true",
                    help="also render the model cards' pictures (front, side, three-quarter)")
    ap.add_argument("names", nargs="*", default=list(VARIANTS), help="models to generate")
    args = ap.parse_args(argv)
    for name in args.names:
        for p in write_dataset(name, Path(args.out) / name, pictures=args.pictures):
            print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
