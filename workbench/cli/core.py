"""The ``facewb`` application, its shared option types and its error handling.

Every :class:`~workbench.errors.WorkbenchError` becomes one line on stderr and exit code 2; so
do unreadable or unwritable files. Command modules (``workbench.cli.models``, ``.animation``,
``.plugins``, ...) register their commands on :data:`app`; heavy modules (PyVista, pymeshlab)
are imported inside the commands that need them, so ``facewb --help`` stays fast.
"""

from __future__ import annotations

import json
import re
import signal
import sys
import warnings
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from workbench.errors import WorkbenchError
from workbench.interrupts import received, stop_on_signals

app = typer.Typer(
    name="facewb",
    help="MPEG-4 facial animation workbench: models, feature points, FAPs, analysis.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
class _Console(Console):
    """A console whose markup is only the commands' own style tags.

    ``out.print(f"[yellow]{message}[/yellow]")`` keeps its colour, while any other
    ``[...]`` in the text (a path such as ``/data/[/x]/a.png``, a part name, a line of a
    file) is printed as it is instead of being taken for markup (or failing as a tag
    that closes nothing); only text holding one of the five tags below exactly (say a
    folder named ``[red]``) still loses it. ``emoji=False``: ":100:" in a file name is
    text, not an emoji code.
    """

    _TAGS = re.compile(r"\[/?(?:bold|yellow|red|green|dim)?\]")

    def render_str(self, text: str, *, markup: bool | None = None, **kwargs: Any):
        if markup is not False and (markup or self._markup):
            pieces, pos = [], 0
            for m in self._TAGS.finditer(text):
                if m.group() != "[]":
                    pieces += [escape(text[pos:m.start()]), m.group()]
                    pos = m.end()
            text = "".join([*pieces, escape(text[pos:])])
        return super().render_str(text, markup=markup, **kwargs)


# Errors and warnings print with markup off altogether (see main, _show_warning).
out = _Console(emoji=False)
err = _Console(stderr=True, emoji=False)

#: Largest picture side ``--size`` accepts, pixels (a 100000x100000 window aborts VTK).
MAX_SIDE = 8192

ModelArg = Annotated[
    str | None,
    typer.Argument(help="Mesh file (.wrl/.obj/.ply/.stl/.wfm/.vtx) or embedded dataset name."),
]
PointsOpt = Annotated[
    Path | None, typer.Option("--points", help="Feature-point file (.fp.json or Xface .fdp).")
]
# metavar "": a flag takes no value (typer would show "<bool>", inviting "--json true").
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON document.", metavar="")]
SizeOpt = Annotated[str, typer.Option("--size", help="WIDTHxHEIGHT in pixels.")]
FapOpt = Annotated[
    list[str] | None, typer.Option("--fap", help="FAP value NAME_OR_NUMBER=VALUE (FAPU).")
]


class View(str, Enum):
    front = "front"
    side = "side"
    three_quarter = "three-quarter"


ViewOpt = Annotated[View, typer.Option("--view", help="Camera: front, side, three-quarter.")]
MethodOpt = Annotated[
    str, typer.Option("--method", help="Deformation method of the rigs (see facewb methods).")
]


class Antialias(str, Enum):
    none = "none"
    fxaa = "fxaa"
    msaa = "msaa"


AntialiasOpt = Annotated[Antialias, typer.Option(
    "--antialias", help="Edges of video frames: none (fastest: video rate), fxaa (smoothed, "
    "half the rate without a GPU), msaa (the stills' multisampling, slowest).")]


class Table_(str, Enum):
    faps = "faps"
    points = "points"
    fapu = "fapu"
    visemes = "visemes"
    expressions = "expressions"


def size_of(text: str) -> tuple[int, int]:
    from workbench.view.render import parse_size

    try:
        w, h = parse_size(text)
    except ValueError as exc:
        raise WorkbenchError(f"--size: {exc}") from None
    if max(w, h) > MAX_SIDE:
        raise WorkbenchError(f"--size {text}: at most {MAX_SIDE} pixels a side")
    return w, h


def keep_names_whole(table: Table, names: list[str], column: int = 0) -> Table:
    """Never cut the names in ``table``'s ``column`` (nor numbers): in a narrow terminal the
    other text columns fold onto more lines instead of ending a part name in "..."."""
    table.padding = (0, 0)  # 2 characters a column more for the text
    for k, col in enumerate(table.columns):
        if k == column:
            col.no_wrap = True
            col.min_width = max([len(n) for n in names] + [len(str(col.header))])
        else:
            col.overflow = "fold"
            cells = [str(c) for c in col.cells]
            if cells and all(c.replace("/", "").replace(".", "").isdigit() for c in cells):
                col.min_width = max(map(len, cells))  # counts stay whole too
    return table


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=False) + "\n")


def fmt(x: float | None, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}"




def fap_values(pairs: list[str]) -> dict[str, float]:
    """``--fap NAME_OR_NUMBER=VALUE`` options as ``{name: value in FAPU}``.

    A value beyond its FAP's standard range (in magnitude) warns; one beyond
    100 times that range, or not finite, is refused naming the option.
    """
    values: dict[str, float] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        try:
            values[key.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep:
            raise WorkbenchError(f"--fap takes NAME_OR_NUMBER=VALUE (in FAPU), got {pair!r}")
        _check_fap_value(pair, key.strip(), values[key.strip()])
    return values


def _check_fap_value(pair: str, key: str, value: float) -> None:
    import numpy as np

    from workbench import mpeg4
    from workbench.animation.fap import (
        FIRST_LOW_LEVEL,
        REFUSE_FACTOR,
        range_text,
        standard_extent,
    )

    try:
        k = mpeg4.fap(key).number
    except (WorkbenchError, LookupError, ValueError):
        raise WorkbenchError(f"--fap {pair}: unknown FAP {key!r} (facewb standard faps lists "
                             "them)") from None
    if k < FIRST_LOW_LEVEL:
        raise WorkbenchError(f"--fap {pair}: FAP {k} is high-level; set it with --viseme or "
                             "--expression")
    extent = standard_extent()[k]
    if not np.isfinite(value) or abs(value) > REFUSE_FACTOR * extent:
        raise WorkbenchError(f"--fap {pair}: give a finite value within {REFUSE_FACTOR:g}x the "
                             f"standard's range ({range_text(k)})")
    if abs(value) > extent:
        warnings.warn(f"--fap {pair}: outside the standard's range ({range_text(k)}); "
                      "applied as given", stacklevel=3)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    # soft_wrap: one line whatever the terminal width, so logs and grep see it whole.
    _say(f"facewb: warning: {message}")


def _say(text: str) -> None:
    """One line on stderr, printed literally (no markup, no emoji codes, no highlighting)."""
    err.print(text, markup=False, emoji=False, highlight=False, soft_wrap=True)


def _interrupted(signum: int) -> SystemExit:
    _say(f"facewb: interrupted by {signal.Signals(signum).name}: stopped; outputs not replaced")
    return SystemExit(128 + signum)


def main() -> None:
    """Console entry point: errors become one line on stderr and exit code 2.

    Ctrl-C and SIGTERM stop the command (temporary files removed, existing
    outputs untouched, :mod:`workbench.interrupts`) with exit code 130 / 143.
    """
    warnings.showwarning = _show_warning
    with stop_on_signals():
        try:
            app()
        except KeyboardInterrupt:
            raise _interrupted(received() or signal.SIGINT) from None
        except SystemExit:
            if received():  # click turns KeyboardInterrupt into "Aborted!" and exit 1
                raise _interrupted(received()) from None
            raise
        except WorkbenchError as exc:
            if received():  # e.g. ffmpeg died of the same Ctrl-C first
                raise _interrupted(received()) from None
            _say(f"facewb: error: {exc}")
            raise SystemExit(2) from None
        except OSError as exc:
            if received():
                raise _interrupted(received()) from None
            where = f"{exc.filename}: " if exc.filename else ""
            _say(f"facewb: error: {where}{exc.strerror or exc}")
            raise SystemExit(2) from None


