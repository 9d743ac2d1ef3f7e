"""The ``facewb`` application, its shared option types and its error handling.

Every :class:`~workbench.errors.WorkbenchError` becomes one line on stderr and exit code 2; so
do unreadable or unwritable files. Command modules (``workbench.cli.models``, ``.animation``,
``.plugins``, ...) register their commands on :data:`app`; heavy modules (PyVista, pymeshlab)
are imported inside the commands that need them, so ``facewb --help`` stays fast.
"""

from __future__ import annotations

import json
import sys
import warnings
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from workbench.errors import WorkbenchError

app = typer.Typer(
    name="facewb",
    help="MPEG-4 facial animation workbench: models, feature points, FAPs, analysis.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
out = Console()
err = Console(stderr=True)

ModelArg = Annotated[
    str | None,
    typer.Argument(help="Mesh file (.wrl/.obj/.ply/.stl/.wfm/.vtx) or embedded dataset name."),
]
PointsOpt = Annotated[
    Path | None, typer.Option("--points", help="Feature-point file (.fp.json or Xface .fdp).")
]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON document.")]
SizeOpt = Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT in pixels.")]
FapOpt = Annotated[
    list[str] | None, typer.Option("--fap", help="FAP value NAME_OR_NUMBER=VALUE (FAPU).")
]


class View(str, Enum):
    front = "front"
    side = "side"
    three_quarter = "three-quarter"


ViewOpt = Annotated[View, typer.Option("--view", help="Camera: front, side, three-quarter.")]


class Table_(str, Enum):
    faps = "faps"
    points = "points"
    fapu = "fapu"
    visemes = "visemes"
    expressions = "expressions"


def size_of(text: str) -> tuple[int, int]:
    from workbench.view.render import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise WorkbenchError(str(exc)) from None


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=False) + "\n")


def fmt(x: float | None, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}"




def fap_values(pairs: list[str]) -> dict[str, float]:
    """``--fap NAME_OR_NUMBER=VALUE`` options as ``{name: value in FAPU}``."""
    values: dict[str, float] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        try:
            values[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise WorkbenchError(f"--fap takes NAME_OR_NUMBER=VALUE (in FAPU), got {pair!r}")
    return values


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # soft_wrap: one line whatever the terminal width, so logs and grep see it whole.
    err.print(f"facewb: warning: {message}", markup=False, highlight=False, soft_wrap=True)


def main() -> None:
    """Console entry point: errors become one line on stderr and exit code 2."""
    warnings.showwarning = _show_warning
    try:
        app()
    except WorkbenchError as exc:
        err.print(f"facewb: error: {exc}", markup=False, highlight=False, soft_wrap=True)
        raise SystemExit(2) from None
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        err.print(f"facewb: error: {where}{exc.strerror or exc}", markup=False,
                  highlight=False, soft_wrap=True)
        raise SystemExit(2) from None


