"""Render docs/img/generic-{a,b}-{front,side,three-quarter}.png: the generic faces unlabelled.

The model cards in datasets/ show the same views with the feature points labelled.
Run: ``.venv/bin/python docs/make_model_pictures.py``.
"""

from __future__ import annotations

from pathlib import Path

from workbench.datasets import resolve_model
from workbench.view.render import VIEWS, render_model

HERE = Path(__file__).resolve().parent


def main() -> None:
    for name in ("generic-a", "generic-b"):
        model = resolve_model(name)
        for view in VIEWS:
            out = render_model(model, HERE / "img" / f"{name}-{view}.png", size=(600, 600),
                               view=view)
            print(f"wrote {out}")


if __name__ == "__main__":
    main()
