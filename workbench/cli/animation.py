"""``facewb pose|animate|standard|fap-info``: FAP frames on a model, and the standard's tables."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from workbench.cli.core import (
    Antialias,
    AntialiasOpt,
    FapOpt,
    JsonOpt,
    MethodOpt,
    ModelArg,
    PointsOpt,
    SizeOpt,
    Table_,
    View,
    ViewOpt,
    app,
    fap_values,
    out,
    print_json,
    size_of,
)
from workbench.cli.options import NoUntangleOpt, RigidOpt
from workbench.errors import WorkbenchError


def _frame_from_options(fap: list[str], viseme: str | None, expression: str | None):
    """One FapFrame from --fap NAME=VALUE, --viseme A[:B[:BLEND]], --expression E[:INTENSITY]."""
    from workbench import mpeg4
    from workbench.animation.fap import ExpressionParam, VisemeParam, frame_from_values

    values: dict[Any, Any] = dict(fap_values(fap))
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
    report: Annotated[
        Path | None,
        typer.Option("--report", help="Write per-part flipped triangles, moved vertices, "
                     "largest displacement (model units) and triangles the fold guard "
                     "repaired as JSON."),
    ] = None,
    method: MethodOpt = "workbench",
    rigid: RigidOpt = None,
    no_untangle: NoUntangleOpt = False,
) -> None:
    """Pose a model with FAP values and render it (e.g. --fap open_jaw=512)."""
    from workbench import mpeg4
    from workbench.datasets import resolve_model
    from workbench.methods import build as build_method_rig
    from workbench.prepare.parts import mark_rigid
    from workbench.view.render import render_model

    wh = size_of(size)
    m = mark_rigid(resolve_model(model, points), rigid or [])
    frame = _frame_from_options(fap or [], viseme, expression)
    rig = build_method_rig(m, method)
    mot = rig.motion(frame)
    posed = rig.pose(mot, untangle=not no_untangle)
    render_model(m, output, size=wh, view=view.value, vertices=posed)
    for n in getattr(mot, "ignored", ()) or ():
        out.print(f"[yellow]FAP {n} ({mpeg4.fap(n).name}) has no effect on {m.name}: "
                  f"{_why_unsupported(rig.kinematics.unsupported[n])}[/yellow]")
    if report is not None:
        raw = posed if no_untangle else rig.pose(mot, untangle=False)
        _write_pose_report(report, m, posed, raw, mot)
        out.print(f"wrote {report}")
    out.print(f"wrote {output}")


def _why_unsupported(reason: str) -> str:
    """The kinematics' reason a FAP does nothing, said as what the model is missing."""
    unit, sep, problem = reason.partition(" unmeasured: ")
    if sep:  # the FAPU, not the feature point, is what is missing
        return (f"its unit {unit} cannot be measured on the feature points ({problem}) and "
                "the model declares no such FAPU")
    return reason


def _write_pose_report(path: Path, model, posed, raw, mot) -> None:
    """``{"parts": {NAME: {flipped_triangles, moved_vertices, max_displacement,
    repaired_triangles}}}``: the picture's pose, and how many of the rig's own flipped
    triangles (``raw``) the fold guard repaired in it; each part against its neutral
    turned as the motion ``mot`` turned it."""
    import json

    from workbench.animation.quality import motion_turns, pose_changes, repaired_triangles
    from workbench.atomic import atomic_write

    turns = motion_turns(model, mot)
    changes = pose_changes(model, posed, turns)
    repaired = repaired_triangles(model, raw, posed, turns)
    with atomic_write(path) as fh:
        json.dump({"model": model.name, "units": model.units,
                   "parts": {k: {**v.as_dict(), "repaired_triangles": repaired[k]}
                             for k, v in changes.items()}}, fh, indent=2)
        fh.write("\n")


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
    method: MethodOpt = "workbench",
    rigid: RigidOpt = None,
    antialias: AntialiasOpt = Antialias.none,
    no_untangle: NoUntangleOpt = False,
) -> None:
    """Play a .fap file on a model into an MP4 video or PNG frames (with a progress bar)."""
    from workbench.animation.fap import check_fps, iter_held, iter_timed
    from workbench.animation.fapfile import fap_info, open_fap
    from workbench.datasets import resolve_model
    from workbench.interrupts import checked
    from workbench.methods import build as build_method_rig
    from workbench.view.render import animate as run_animate

    wh = size_of(size)
    if fps is not None and check_fps(fps):
        raise WorkbenchError(f"--fps {fps:g}: give {check_fps(fps)}")
    from workbench.prepare.parts import mark_rigid

    m = mark_rigid(resolve_model(model, points), rigid or [])
    rig = build_method_rig(m, method)
    if no_untangle:  # the renderer poses with the rig's default
        import dataclasses

        rig = dataclasses.replace(rig, untangle=False)
    shown = 0

    def counted(frames):
        nonlocal shown
        for f in frames:
            shown += 1
            yield f

    # the progress bar counts the pictures played (gaps held in time), not the header's
    # frame count: one streaming pass over the file first, cheap next to rendering
    played = fap_info(fap_file)["played_frames"]
    with open_fap(fap_file) as reader:
        header = reader.header
        rate = fps or header.fps
        if not rate:
            rate = 25.0
            warnings.warn(f"{fap_file}: no frame rate in the file; playing at 25 fps "
                          "(--fps sets another)", stacklevel=1)
        run_animate(
            rig,
            # checked: a Ctrl-C that VTK swallowed in a callback stops the next frame
            checked(counted(iter_timed(iter_held(reader)))),
            output,
            fps=rate,
            size=wh,
            view=view.value,
            n_frames=played,
            antialias=antialias.value,
        )
    out.print(f"wrote {output} ({shown} frames at {rate:g} fps)")


@app.command()
def standard(
    table: Annotated[Table_, typer.Argument(help="Which table.")], as_json: JsonOpt = False
) -> None:
    """The MPEG-4 standard's tables: faps, points, fapu, visemes, expressions."""
    from workbench import mpeg4

    rows = {
        "faps": mpeg4.faps,
        "points": mpeg4.feature_points,
        "fapu": mpeg4.fapu_defs,
        "visemes": mpeg4.visemes,
        "expressions": mpeg4.expressions,
    }[table.value]()
    dicts = [r.as_dict() for r in rows]
    if as_json:
        print_json(dicts)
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
    file: Annotated[Path, typer.Argument(help=".fap file or .fba stream")],
    as_json: JsonOpt = False,
) -> None:
    """Header, frame count, masked FAPs and value ranges of a .fap file or .fba stream."""
    if file.suffix.lower() == ".fba":
        from workbench.coding.report import fba_info as run_info
    else:
        from workbench.animation.fapfile import fap_info as run_info

    d = run_info(file)
    if as_json:
        print_json(d)
        return
    version = d["version"] or "unknown (no header)"
    fps = "unknown fps" if d["fps"] is None else f"{d['fps']:g} fps"
    out.print(
        f"{file}: version {version}, name {d['name']!r}, {fps}, {d['n_frames']} frames",
        markup=False,
    )
    out.print(f"masked FAPs: {_ranges(d['masked'])}")
    if d.get("ranges"):
        from workbench import mpeg4

        t = Table("FAP", "name", "min", "max", title="value ranges (FAPU)")
        for num, (lo, hi) in d["ranges"].items():
            t.add_row(str(num), mpeg4.fap(int(num)).name, f"{lo:g}", f"{hi:g}")
        out.print(t)
    for w in d.get("warnings", []):
        out.print(f"warning: {w}", style="yellow", markup=False, highlight=False)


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


