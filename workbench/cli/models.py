"""``facewb datasets|info|clean|render|calibrate``: models, their facts, clean-up, calibration."""

from __future__ import annotations

import json
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from workbench.cli.core import (
    JsonOpt,
    ModelArg,
    PointsOpt,
    SizeOpt,
    View,
    ViewOpt,
    app,
    fmt,
    keep_names_whole,
    out,
    print_json,
    size_of,
)
from workbench.cli.options import RigidOpt
from workbench.errors import WorkbenchError


@app.command()
def datasets(as_json: JsonOpt = False) -> None:
    """List the embedded face models."""
    from workbench.datasets import DEFAULT_MODEL, list_datasets

    items = list_datasets()
    if as_json:
        print_json(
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
    from workbench.datasets import resolve_model
    from workbench.view.summary import summarize

    s = summarize(resolve_model(model, points))
    if as_json:
        print_json(s)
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
        "texture",
        "follows",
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
            p["texture"] or "—",
            p["follows"],
        )
    out.print(keep_names_whole(t, [p["name"] for p in s["parts"]]))
    fp = s["feature_points"]
    t = Table("group", "defined", "missing", title=f"feature points: {len(fp['defined'])} of 84")
    for g, slot in fp["by_group"].items():
        t.add_row(g, str(len(slot["defined"])), " ".join(slot["missing"]) or "—")
    out.print(t)
    t = Table("FAPU", "base distance", "unit (/1024)", title=f"FAPU ({s['units']})")
    for name, v in s["fapu"].items():
        t.add_row(name, fmt(v), fmt(s["fapu_units"].get(name.removesuffix("0"))))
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
                v["point"], v["constraint"], v["axis"], fmt(v["residual"]), f"{v['relative']:.2%}"
            )
        out.print(t)
    else:
        out.print(f"constraints: none violated ({len(s['constraints_unchecked'])} not checkable)")
    t = Table("rule", "status", "detail", title="neutral face")
    colour = {"holds": "green", "off": "yellow", "not checkable": "dim"}
    for c in s["neutral"]:
        t.add_row(c["rule"], f"[{colour[c['status']]}]{c['status']}[/]", c["detail"])
    out.print(t)


@app.command()
def clean(
    model: Annotated[str, typer.Argument(help="Mesh file or dataset name.")],
    output: Annotated[Path, typer.Option("-o", "--output", help="Cleaned model (.wrl/.obj).")],
    points: PointsOpt = None,
    report: Annotated[Path | None, typer.Option("--report", help="Write the JSON report.")] = None,
    close_holes: Annotated[
        int, typer.Option("--close-holes", help="Close holes up to this many edges (0 = off).")
    ] = 0,
    rigid: RigidOpt = None,
) -> None:
    """Clean an imported model (pymeshlab) and write it with its feature points."""
    from workbench.datasets import resolve_model
    from workbench.io import save_model
    from workbench.prepare.cleanup import clean as run_clean
    from workbench.prepare.parts import mark_rigid

    m = mark_rigid(resolve_model(model, points), rigid or [])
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
    from workbench.datasets import resolve_model
    from workbench.view.render import render_model

    wh = size_of(size)
    m = resolve_model(model, points)
    render_model(m, output, size=wh, view=view.value, labels=labels)
    out.print(f"wrote {output}")


class PhotoView(str, Enum):
    front = "front"
    side = "side"


@app.command("photo-template")
def photo_template(
    model: ModelArg = None,
    view: Annotated[PhotoView, typer.Option("--view", help="Photo view: front or side.")] = (
        PhotoView.front),
    output: Annotated[Path, typer.Option("-o", "--output", help="Photo-points JSON to write.")
                      ] = Path("front.json"),
    points: PointsOpt = None,
    size: SizeOpt = "800x800",
) -> None:
    """Write a photo-points template for calibrate --front/--side, with a labelled picture.

    The picture (the output's name with .png) shows the model as the view's photo would,
    each feature point marked and named; the JSON lists those points at their places in
    it. Move them onto your photo and set "image" and "size" to it (docs/calibration.md).
    """
    from workbench.datasets import resolve_model
    from workbench.view.photoshoot import write_photo_template

    wh = size_of(size)
    m = resolve_model(model, points)
    for p in write_photo_template(m, view.value, output, wh):
        out.print(f"wrote {p}", markup=False, highlight=False)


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
    from workbench.atomic import atomic_write
    from workbench.datasets import resolve_model
    from workbench.io import save_model
    from workbench.io.targets import read_targets, targets_of_model
    from workbench.prepare import calibrate as cal
    from workbench.prepare.photos import read_photo_points, targets_from_photos

    m = resolve_model(model, points)
    if targets is not None and (front or side):
        raise WorkbenchError("give either --targets or --front/--side, not both")
    photos = None
    if targets is not None:
        source = (read_targets(targets) if Path(targets).exists()
                  else targets_of_model(resolve_model(targets), targets))
        tgt, desc, surface, units = source.points, source.description, source.surface, source.units
    elif front is not None and side is not None:
        tgt, photos = targets_from_photos(read_photo_points(front), read_photo_points(side), m)
        # the photos' cameras measure in the prior model's units
        desc, surface, units = f"photos {front.name} + {side.name}", None, m.units
    else:
        raise WorkbenchError("calibrate needs --targets FILE|MODEL, or both --front and --side")
    out_model, rep = cal.calibrate(
        m, tgt, method=method.value, target_surface=surface,
        target_policy="keep" if keep_targets else "repair", untangle=not no_untangle,
        name=output.name.split(".")[0], units=units,
    )
    written = save_model(out_model, output)
    if report is not None:
        d = {"model": m.name, "targets": desc, **rep.as_dict()}
        if photos is not None:
            d["photos"] = photos.as_dict()
        with atomic_write(report) as fh:
            json.dump(d, fh, indent=2)
        written.append(report)
    out.print(f"calibrated {m.name} to {desc} ({method.value}): {rep.summary()}")
    for text, warning in rep.messages():
        out.print(f"[yellow]{text}[/yellow]" if warning else text)
    for p in written:
        out.print(f"wrote {p}")


