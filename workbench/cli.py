"""``facewb``: the command-line front end (thin: parse, call, print).

Every :class:`~workbench.errors.WorkbenchError` becomes one line on stderr
and exit code 2; so do unreadable or unwritable files. Heavy modules
(PyVista, pymeshlab) are imported inside the commands that need them, so
``facewb --help`` stays fast.
"""

from __future__ import annotations

import json
import math
import sys
import warnings
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from .errors import WorkbenchError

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


def _size(text: str) -> tuple[int, int]:
    from .render import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise WorkbenchError(str(exc)) from None


def _print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, sort_keys=False) + "\n")


def _fmt(x: float | None, digits: int = 4) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


@app.command()
def datasets(as_json: JsonOpt = False) -> None:
    """List the embedded face models."""
    from .datasets import DEFAULT_MODEL, list_datasets

    items = list_datasets()
    if as_json:
        _print_json(
            [{"name": d.name, "path": str(d.path), "description": d.description} for d in items]
        )
        return
    t = Table("name", "description", title="embedded datasets")
    for d in items:
        t.add_row(d.name + (" (default)" if d.name == DEFAULT_MODEL else ""), d.description)
    out.print(t)


@app.command()
def info(model: ModelArg = None, points: PointsOpt = None, as_json: JsonOpt = False) -> None:
    """Parts, counts, topology, feature points, FAPU and violated constraints of a model."""
    from .datasets import resolve_model
    from .summary import summarize

    s = summarize(resolve_model(model, points))
    if as_json:
        _print_json(s)
        return
    out.print(
        f"[bold]{s['name']}[/bold]  units: {s['units']}  size: {s['size']:.4g}  "
        f"source: {s['provenance']['source']} ({s['provenance']['format']})"
    )
    t = Table(
        "part",
        "role",
        "vertices",
        "faces",
        "boundary loops",
        "non-manifold e/v",
        "components",
        "genus",
        title="parts",
    )
    for p in s["parts"]:
        topo = p["topology"]
        t.add_row(
            p["name"],
            p["role"],
            str(p["n_vertices"]),
            str(p["n_faces"]),
            str(topo["n_boundary_loops"]),
            f"{topo['n_non_manifold_edges']}/{topo['n_non_manifold_vertices']}",
            str(topo["n_components"]),
            str(topo["genus"]),
        )
    out.print(t)
    fp = s["feature_points"]
    t = Table("group", "defined", "missing", title=f"feature points: {len(fp['defined'])} of 84")
    for g, slot in fp["by_group"].items():
        t.add_row(g, str(len(slot["defined"])), " ".join(slot["missing"]) or "—")
    out.print(t)
    t = Table("FAPU", "base distance", "unit (/1024)", title=f"FAPU ({s['units']})")
    for name, v in s["fapu"].items():
        t.add_row(name, _fmt(v), _fmt(s["fapu_units"].get(name.removesuffix("0"))))
    out.print(t)
    for problem in s["fapu_problems"]:
        out.print(f"[yellow]FAPU {problem}[/yellow]")
    for note in s["fapu_notes"]:
        out.print(f"FAPU note: {note}")
    if s["constraints"]:
        t = Table(
            "point", "constraint", "axis", "residual", "relative", title="violated constraints"
        )
        for v in s["constraints"]:
            t.add_row(
                v["point"], v["constraint"], v["axis"], _fmt(v["residual"]), f"{v['relative']:.2%}"
            )
        out.print(t)
    else:
        out.print(f"constraints: none violated ({len(s['constraints_unchecked'])} not checkable)")


@app.command()
def clean(
    model: Annotated[str, typer.Argument(help="Mesh file or dataset name.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Cleaned model (.wrl/.obj).")],
    points: PointsOpt = None,
    report: Annotated[Path | None, typer.Option("--report", help="Write the JSON report.")] = None,
    close_holes: Annotated[
        int, typer.Option("--close-holes", help="Close holes up to this many edges (0 = off).")
    ] = 0,
) -> None:
    """Clean an imported model (pymeshlab) and write it with its feature points."""
    from .cleanup import clean as run_clean
    from .datasets import resolve_model
    from .io import save_model

    m = resolve_model(model, points)
    cleaned, rep = run_clean(m, close_holes=close_holes > 0, max_hole_edges=max(close_holes, 3))
    written = save_model(cleaned, output)
    if report is not None:
        rep.to_json(report)
        written.append(report)
    d = rep.as_dict()
    t = Table(
        "part",
        "step",
        "vertices removed",
        "faces removed",
        "added v/f",
        "holes closed",
        title=f"clean-up of {m.name}" + ("" if d["changed"] else ": nothing to fix"),
    )
    for p in d["parts"]:
        for st in p["steps"]:
            if (
                st["vertices_removed"]
                or st["faces_removed"]
                or st["vertices_added"]
                or st["faces_added"]
                or st["holes_closed"]
            ):
                t.add_row(
                    p["part"],
                    st["step"],
                    str(st["vertices_removed"]),
                    str(st["faces_removed"]),
                    f"{st['vertices_added']}/{st['faces_added']}",
                    str(st["holes_closed"]),
                )
    out.print(t)
    for r in d["rebound"]:
        out.print(f"[yellow]feature point re-bound: {r}[/yellow]")
    for p in written:
        out.print(f"wrote {p}")


@app.command()
def render(
    model: ModelArg = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("face.png"),
    points: PointsOpt = None,
    size: SizeOpt = "800x600",
    view: ViewOpt = View.front,
    labels: Annotated[bool, typer.Option("--labels", help="Label the feature points.")] = False,
) -> None:
    """Render a model offscreen to a PNG (deterministic camera, lights, colours)."""
    from .datasets import resolve_model
    from .render import render_model

    wh = _size(size)
    m = resolve_model(model, points)
    render_model(m, output, size=wh, view=view.value, labels=labels)
    out.print(f"wrote {output}")


class Method(str, Enum):
    sibson = "sibson"
    rbf_thin_plate = "rbf-thin-plate"
    rbf_gaussian = "rbf-gaussian"


@app.command()
def calibrate(
    model: Annotated[str, typer.Argument(help="The generic model (file or dataset name).")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Calibrated model (.wrl/.obj).")],
    targets: Annotated[
        str | None,
        typer.Option("--targets", help="Target points: .fp.json, Xface .fdp, or a model."),
    ] = None,
    front: Annotated[Path | None, typer.Option("--front", help="Front photo points JSON.")] = None,
    side: Annotated[Path | None, typer.Option("--side", help="Side photo points JSON.")] = None,
    points: PointsOpt = None,
    method: Annotated[Method, typer.Option("--method")] = Method.sibson,
    report: Annotated[Path | None, typer.Option("--report", help="Write the JSON report.")] = None,
    keep_targets: Annotated[
        bool,
        typer.Option(
            "--keep-targets",
            help="Honour every target as given: no separation of coincident targets, no "
            "dropping of targets out of the standard's vertical order.",
        ),
    ] = False,
    no_untangle: Annotated[
        bool,
        typer.Option("--no-untangle", help="Leave flipped triangles as the interpolant made them."),
    ] = False,
) -> None:
    """Deform a generic model so its feature points land on targets (Sibson DFFD or RBF)."""
    from . import calibrate as cal
    from .atomic import atomic_write
    from .datasets import resolve_model
    from .io import save_model

    m = resolve_model(model, points)
    extra: dict[str, Any] = {}
    if targets is not None and (front or side):
        raise WorkbenchError("give either --targets or --front/--side, not both")
    surface = None
    units = None
    if targets is not None:
        tgt, desc, target_model = cal.load_targets(targets)
        if target_model is not None:
            surface = (target_model.skin.vertices, target_model.skin.faces)
            units = target_model.units
    elif front is not None and side is not None:
        from .photos import read_photo_points, targets_from_photos

        tgt, prep = targets_from_photos(read_photo_points(front), read_photo_points(side), m)
        desc = f"photos {front.name} + {side.name}"
        extra["photos"] = prep.as_dict()
        units = m.units  # the photos' cameras measure in the prior model's units
    else:
        raise WorkbenchError("calibrate needs --targets FILE|MODEL, or both --front and --side")
    out_model, rep = cal.calibrate(
        m, tgt, method=method.value, target_surface=surface,
        target_policy="keep" if keep_targets else "repair", untangle=not no_untangle,
        name=output.name.split(".")[0], units=units,
    )
    written = save_model(out_model, output)
    d = {"model": m.name, "targets": desc, **rep.as_dict(), **extra}
    if report is not None:
        with atomic_write(report) as fh:
            json.dump(d, fh, indent=2)
        written.append(report)
    out.print(
        f"calibrated {m.name} to {desc} ({method.value}): {len(rep.residuals)} skin points, "
        f"max residual {rep.extra['max_relative_residual_honoured']:.2e} of the face size "
        f"(on the targets used as given), "
        f"{rep.flipped_faces} flipped, {rep.degenerate_faces} new degenerate and "
        f"{rep.extra['self_intersections']} newly self-intersecting triangles"
    )
    if "surface_distance" in rep.extra:
        sd = rep.extra["surface_distance"]
        back = rep.extra["surface_distance_from_target"]
        out.print(
            f"surface distance to the target skin: mean {sd['mean']:.4g}, "
            f"max {sd['max']:.4g}; from it: mean {back['mean']:.4g}, max {back['max']:.4g} "
            "model units"
        )
    for k, v in rep.extra.get("merged_sites", {}).items():
        if v <= 1e-9 * rep.face_size:
            continue
        out.print(
            f"[yellow]coincident points {k} merged; their targets differ by up to {v:.4g}[/yellow]"
        )
    fixes = rep.extra["target_repairs"]
    for k, v in fixes["separated"].items():
        out.print(f"[yellow]targets of {k} coincide; moved apart by the model's offset "
                  f"{v:.4g}[/yellow]")
    for k, why in fixes["dropped"].items():
        out.print(f"[yellow]target of {k} dropped: {why}[/yellow]")
    if not fixes["dropped"]:
        for inv in rep.extra["order_inversions"]:
            out.print(f"[yellow]targets out of the standard's order: {inv}[/yellow]")
    if rep.extra["untangle"] and rep.extra["untangle"]["moved"]:
        u = rep.extra["untangle"]
        out.print(f"untangled {u['flipped_before']} flipped triangles ({u['moved']} vertices "
                  f"moved, at most {u['max_change']:.3g}; {u['flipped_after']} left)")
    if rep.flipped_faces:
        near = ", ".join(f"{k} ({v})" for k, v in rep.extra["flipped_near"].items())
        out.print(
            f"[yellow]flipped triangles near: {near}; check the order of those targets[/yellow]"
        )
    for p in written:
        out.print(f"wrote {p}")


def _frame_from_options(fap: list[str], viseme: str | None, expression: str | None):
    """One FapFrame from --fap NAME=VALUE, --viseme A[:B[:BLEND]], --expression E[:INTENSITY]."""
    from . import mpeg4
    from .fap import ExpressionParam, VisemeParam, frame_from_values

    values: dict[Any, Any] = dict(_fap_values(fap))
    try:
        if viseme:
            a, _, rest = viseme.partition(":")
            b, _, blend = rest.partition(":")
            values["viseme"] = VisemeParam(
                mpeg4.viseme(a).number,
                mpeg4.viseme(b).number if b else 0,
                int(blend) if blend else 63,
            )
        if expression:
            e, _, level = expression.partition(":")
            values["expression"] = ExpressionParam(
                mpeg4.expression(e).number, int(level) if level else 63
            )
    except ValueError as exc:
        raise WorkbenchError(f"--viseme/--expression: {exc}") from None
    return frame_from_values(values)


@app.command()
def pose(
    model: ModelArg = None,
    fap: FapOpt = None,
    viseme: Annotated[
        str | None, typer.Option("--viseme", help="Viseme A[:B[:BLEND 0-63]], e.g. aa:ou:31.")
    ] = None,
    expression: Annotated[
        str | None, typer.Option("--expression", help="Expression NAME[:INTENSITY 0-63].")
    ] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("pose.png"),
    points: PointsOpt = None,
    size: SizeOpt = "800x600",
    view: ViewOpt = View.front,
) -> None:
    """Pose a model with FAP values and render it (e.g. --fap open_jaw=512)."""
    from .datasets import resolve_model
    from .render import render_model
    from .rig import build_rig

    wh = _size(size)
    m = resolve_model(model, points)
    frame = _frame_from_options(fap or [], viseme, expression)
    rig = build_rig(m)
    mot = rig.motion(frame)
    render_model(m, output, size=wh, view=view.value, vertices=rig.pose(mot))
    for n in getattr(mot, "ignored", ()) or ():
        out.print(
            f"[yellow]FAP {n} has no effect on {m.name} (its feature point is missing)[/yellow]"
        )
    out.print(f"wrote {output}")


@app.command()
def animate(
    model: Annotated[str, typer.Argument(help="Mesh file or dataset name.")],
    fap_file: Annotated[Path, typer.Argument(help=".fap file to play.")],
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Video (.mp4) or a folder for PNG frames.")
    ] = Path("out.mp4"),
    fps: Annotated[
        float | None, typer.Option("--fps", help="Frame rate (default: the file's).")
    ] = None,
    points: PointsOpt = None,
    size: SizeOpt = "640x480",
    view: ViewOpt = View.front,
) -> None:
    """Play a .fap file on a model into an MP4 video or PNG frames (with a progress bar)."""
    from .datasets import resolve_model
    from .fap import iter_held, iter_timed
    from .fapfile import open_fap
    from .render import animate as run_animate
    from .rig import build_rig

    wh = _size(size)
    if fps is not None and not (math.isfinite(fps) and 0 < fps <= 1000):
        raise WorkbenchError(f"--fps {fps}: give a frame rate between 0 and 1000 frames/s")
    m = resolve_model(model, points)
    rig = build_rig(m)
    shown = 0

    def counted(frames):
        nonlocal shown
        for f in frames:
            shown += 1
            yield f

    with open_fap(fap_file) as reader:
        header = reader.header
        rate = fps or header.fps
        if not rate:
            rate = 25.0
            warnings.warn(f"{fap_file}: no frame rate in the file; playing at 25 fps "
                          "(--fps sets another)", stacklevel=1)
        run_animate(
            rig,
            counted(iter_timed(iter_held(reader))),
            output,
            fps=rate,
            size=wh,
            view=view.value,
            n_frames=header.n_frames,
        )
    out.print(f"wrote {output} ({shown} frames at {rate:g} fps)")


@app.command()
def standard(
    table: Annotated[Table_, typer.Argument(help="Which table.")], as_json: JsonOpt = False
) -> None:
    """The MPEG-4 standard's tables: faps, points, fapu, visemes, expressions."""
    from . import mpeg4

    rows = {
        "faps": mpeg4.faps,
        "points": mpeg4.feature_points,
        "fapu": mpeg4.fapu_defs,
        "visemes": mpeg4.visemes,
        "expressions": mpeg4.expressions,
    }[table.value]()
    dicts = [r.as_dict() for r in rows]
    if as_json:
        _print_json(dicts)
        return
    columns = {
        "faps": [
            "number",
            "name",
            "units",
            "direction",
            "positive_motion",
            "group",
            "fp",
            "quant_step",
        ],
        "points": ["id", "side", "description", "faps"],
        "fapu": ["name", "definition", "unit_value"],
        "visemes": ["number", "name", "phonemes", "examples"],
        "expressions": ["number", "name", "description"],
    }[table.value]
    columns = [c for c in columns if dicts and c in dicts[0]] or list(dicts[0])
    t = Table(*columns, title=f"MPEG-4 {table.value}")
    for d in dicts:
        t.add_row(
            *(
                "—"
                if d[c] is None
                else ", ".join(map(str, d[c]))
                if isinstance(d[c], list | tuple)
                else str(d[c])
                for c in columns
            )
        )
    out.print(t)


@app.command("fap-info")
def fap_info(
    file: Annotated[Path, typer.Argument(help=".fap file")], as_json: JsonOpt = False
) -> None:
    """Header, frame count, masked FAPs and value ranges of a .fap file."""
    from .fapfile import fap_info as run_info

    d = run_info(file)
    if as_json:
        _print_json(d)
        return
    version = d["version"] or "unknown (no header)"
    fps = "unknown fps" if d["fps"] is None else f"{d['fps']:g} fps"
    out.print(
        f"[bold]{file}[/bold]: version {version}, name {d['name']!r}, {fps}, {d['n_frames']} frames"
    )
    out.print(f"masked FAPs: {_ranges(d['masked'])}")
    if d.get("ranges"):
        from . import mpeg4

        t = Table("FAP", "name", "min", "max", title="value ranges (FAPU)")
        for num, (lo, hi) in d["ranges"].items():
            t.add_row(str(num), mpeg4.fap(int(num)).name, f"{lo:g}", f"{hi:g}")
        out.print(t)
    for w in d.get("warnings", []):
        out.print(f"[yellow]warning: {w}[/yellow]")


def _ranges(nums: list[int]) -> str:
    """[3, 4, 5, 9] -> '3-5, 9'."""
    if not nums:
        return "none"
    parts, start, prev = [], nums[0], nums[0]
    for n in [*nums[1:], None]:
        if n is not None and n == prev + 1:
            prev = n
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if n is not None:
            start = prev = n
    return ", ".join(parts)


@app.command()
def plugins(as_json: JsonOpt = False) -> None:
    """List the workbench plugins (entry-point group facewb.plugins) and their parameters."""
    from .plugin import available

    items = available()
    if as_json:
        _print_json(
            [
                {
                    "name": e.name,
                    "target": e.target,
                    "distribution": e.distribution,
                    "title": p.title if p else None,
                    "description": p.description if p else None,
                    "parameters": [q.as_dict() for q in p.parameters] if p else [],
                    "error": error,
                }
                for e, p, error in items
            ]
        )
        return
    t = Table("name", "title", "parameters", title=f"plugins ({len(items)})")
    for e, p, error in items:
        if p is None:
            t.add_row(e.name, f"[red]failed to load[/red]: {error}", "")
        else:
            params = ", ".join(f"{q.name}={q.default}" for q in p.parameters)
            t.add_row(e.name, p.title, params)
    out.print(t)


def _plugin_params(pairs: list[str]) -> dict[str, str]:
    params = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise WorkbenchError(f"--param takes NAME=VALUE, got {pair!r}")
        params[key.strip()] = value.strip()
    return params


def _fap_values(pairs: list[str]) -> dict[str, float]:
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


@app.command()
def show(
    model: ModelArg = None,
    plugin: Annotated[str, typer.Option("--plugin", help="Plugin name (see facewb plugins).")] = (
        "sibson-weights"
    ),
    param: Annotated[
        list[str] | None, typer.Option("--param", help="Plugin parameter NAME=VALUE.")
    ] = None,
    fap: FapOpt = None,
    other: Annotated[
        str | None, typer.Option("--with", help="A second model (for compare-models).")
    ] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("shot.png"),
    points: PointsOpt = None,
    size: SizeOpt = "800x600",
    view: ViewOpt = View.front,
) -> None:
    """Render any plugin's layer offscreen to a PNG."""
    from .api import Workbench
    from .datasets import resolve_model
    from .plugin import load_plugin

    wh = _size(size)
    p = load_plugin(plugin)
    given = _plugin_params(param or [])
    by_name = {q.name: q for q in p.parameters}
    params = {k: (by_name[k].parse(v) if k in by_name else v) for k, v in given.items()}
    models = [resolve_model(model, points)] + ([resolve_model(other)] if other else [])
    wb = Workbench(*models, faps=_fap_values(fap or []) or None)
    layer = wb.layer(plugin, **params)
    from .render import layer_image, write_png

    write_png(layer_image(layer, wb.session.models, wh, view.value), output)
    for note in layer.notes:
        out.print(note)
    if layer.table:
        t = Table(*layer.table[0].keys(), title=layer.title)
        for row in layer.table:
            t.add_row(*(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row.values()))
        out.print(t)
    out.print(f"wrote {output}")


@app.command()
def compare(
    model_a: Annotated[str, typer.Argument(help="First model (file or dataset name).")],
    model_b: Annotated[str, typer.Argument(help="Second model.")],
    fap: FapOpt = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="PNG file.")] = Path("cmp.png"),
    size: SizeOpt = "1200x600",
    view: ViewOpt = View.front,
) -> None:
    """Two models side by side under the same FAPs, with per-feature-point differences."""
    show(
        model_a,
        plugin="compare-models",
        param=None,
        fap=fap or ["open_jaw=512"],
        other=model_b,
        output=output,
        points=None,
        size=size,
        view=view,
    )


@app.command()
def serve(
    model: ModelArg = None,
    port: Annotated[int, typer.Option("--port", help="TCP port.")] = 8080,
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
) -> None:
    """Start the web workbench (trame, server-side rendering) at http://HOST:PORT/."""
    from .app import serve as serve_app

    serve_app(model, port, host)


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


if __name__ == "__main__":  # pragma: no cover
    main()
