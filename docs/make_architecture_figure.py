"""Render docs/img/architecture-stages.png: the package's stages in data-flow order.

The stages and their order are read from the import-order contract itself
(``RANKS`` in ``tests/unit/test_layers.py``, parsed, not imported) and the
modules of each stage from the source tree, so the picture shows what the
contract test enforces. Run from the repository root:

``.venv/bin/python docs/make_architecture_figure.py``
"""

from __future__ import annotations

import ast
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

from workbench.atomic import atomic_path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "img" / "architecture-stages.png"

#: What each stage is for, one short line (the boxes' subtitles).
ROLE = {
    "errors": "one error family",
    "entrypoints": "registries: plugins, methods",
    "interrupts": "Ctrl-C and SIGTERM, never lost",
    "atomic": "complete files or none",
    "geometry": "face-agnostic mesh maths",
    "mpeg4": "the standard's tables, FAPU",
    "model": "FaceModel, Part, FeaturePoint",
    "io": "readers and writers",
    "datasets": "embedded models",
    "prepare": "clean-up, calibration",
    "animation": "FAPs, rig, motion",
    "speech": "text to visemes",
    "coding": "FAP streams",
    "methods": "deformation methods",
    "view": "session, plugin API, render",
    "study": "batch comparisons",
    "app": "trame web workbench",
    "api": "Workbench (Python)",
    "cli": "facewb commands",
}
#: Face-agnostic stages (drawn apart in colour: they never import the face layers).
AGNOSTIC = {"errors", "entrypoints", "interrupts", "atomic", "geometry"}
COLOURS = {"agnostic": "#dfe9f5", "face": "#f7e6d4", "front": "#e3f1df", "plugins": "#efe1f2"}
FRONT = {"view", "study", "app", "api", "cli"}


def ranks() -> list[tuple[str, ...]]:
    """``RANKS`` of the contract test, read from its source."""
    tree = ast.parse((REPO / "tests" / "unit" / "test_layers.py").read_text(encoding="utf-8"))
    for node in tree.body:
        target = node.target if isinstance(node, ast.AnnAssign) else None
        if target is None and isinstance(node, ast.Assign):
            target = node.targets[0]
        if isinstance(target, ast.Name) and target.id == "RANKS":
            return [tuple(r) for r in ast.literal_eval(node.value)]
    raise SystemExit("tests/unit/test_layers.py defines no RANKS")


def modules(stage: str) -> list[str]:
    """The modules (and ``subpackages/``) of a stage package; none for a single module."""
    pkg = REPO / "workbench" / stage
    if not pkg.is_dir():
        return []
    subs = [f"{p.parent.name}/" for p in pkg.glob("*/__init__.py")]
    return sorted(p.stem for p in pkg.glob("*.py") if p.stem != "__init__") + sorted(subs)


def plugins() -> list[str]:
    root = REPO / "plugins" / "facewb_plugins"
    return sorted(p.stem for p in root.glob("*.py") if p.stem != "__init__")


def wrap(words: list[str], width: int) -> str:
    lines, line = [], ""
    for w in words:
        if line and len(line) + 2 + len(w) > width:
            lines.append(line + ",")
            line = w
        else:
            line = f"{line}, {w}" if line else w
    if line:
        lines.append(line)
    return "\n".join(lines)


def box(ax, x, y, w, h, colour, title, subtitle, body):
    ax.add_patch(FancyBboxPatch((x, y), w, h, boxstyle="round,pad=0.02,rounding_size=0.08",
                                facecolor=colour, edgecolor="#555555", linewidth=0.8))
    ax.text(x + 0.08, y + h - 0.1, title, fontsize=10, fontweight="bold", va="top")
    ax.text(x + 0.08, y + h - 0.34, subtitle, fontsize=7.5, style="italic", va="top",
            color="#333333")
    if body:
        below = 0.3 + 0.22 * (subtitle.count("\n") + 1)
        ax.text(x + 0.08, y + h - below, body, fontsize=6.5, va="top", family="monospace",
                color="#222222")


def main() -> None:
    rows = ranks()
    width, gap = 9.0, 0.18
    # one text block per box, then each row as tall as its longest block
    blocks = []
    for stages in rows:
        w = (width - 0.15 * (len(stages) - 1)) / len(stages)
        blocks.append([(stage, w, wrap(modules(stage), int(w * 12.5))) for stage in stages])
    heights = [0.62 + 0.17 * max(b.count("\n") + (1 if b else 0) for _, _, b in row)
               for row in blocks]
    height = sum(heights) + gap * len(rows)
    fig, ax = plt.subplots(figsize=(width + 3.6, height * 0.85 + 0.8))
    ax.set_xlim(-1.2, width + 2.6)
    ax.set_ylim(-0.4, height + 0.5)
    ax.axis("off")
    y = height
    for row, row_h in zip(blocks, heights, strict=True):
        y -= row_h + gap
        for k, (stage, w, body) in enumerate(row):
            kind = "agnostic" if stage in AGNOSTIC else "front" if stage in FRONT else "face"
            name = f"workbench/{stage}/" if body else f"workbench/{stage}.py"
            box(ax, k * (w + 0.15), y, w, row_h, COLOURS[kind], name, ROLE.get(stage, ""), body)
        if any(stage == "view" for stage, _, _ in row):
            body = wrap(plugins(), 28)
            h = 0.9 + 0.17 * (body.count("\n") + 1)
            box(ax, width + 0.25, y + row_h - h, 2.3, h, COLOURS["plugins"],
                "facewb_plugins/", "plugins: view and earlier,\nnever each other", body)
            ax.annotate("", xy=(width + 0.25, y + row_h / 2), xytext=(width, y + row_h / 2),
                        arrowprops=dict(arrowstyle="<-", color="#7a4b86", lw=1.2))
    ax.add_patch(FancyArrowPatch((-0.6, height - 0.2), (-0.6, 0.0), arrowstyle="-|>",
                                 mutation_scale=18, color="#444444", lw=1.5))
    ax.text(-0.85, height / 2, "data flow: a stage imports only the stages above it\n"
            "(stages side by side never import each other)", rotation=90, va="center",
            ha="center", fontsize=9)
    ax.text(0, height + 0.3, "Stages of the workbench package (tests/unit/test_layers.py "
            "enforces this order)", fontsize=12, fontweight="bold")
    legend = [("face-agnostic", "agnostic"), ("face pipeline", "face"),
              ("front ends", "front"), ("plugins", "plugins")]
    for k, (text, kind) in enumerate(legend):
        ax.add_patch(FancyBboxPatch((width + 0.3, height - 0.5 - 0.4 * k), 0.3, 0.25,
                                    boxstyle="round,pad=0.01", facecolor=COLOURS[kind],
                                    edgecolor="#555555", linewidth=0.6))
        ax.text(width + 0.7, height - 0.38 - 0.4 * k, text, fontsize=8.5, va="center")
    with atomic_path(OUT, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
