"""``facewb plugins|show|compare|serve``: analysis plugins and the web workbench."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from workbench.cli.core import (
    FapOpt,
    JsonOpt,
    MethodOpt,
    ModelArg,
    PointsOpt,
    SizeOpt,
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


@app.command()
def plugins(as_json: JsonOpt = False) -> None:
    """List the workbench plugins (entry-point group facewb.plugins) and their parameters."""
    from workbench.view.plugin import catalogue

    items = catalogue()  # from the plugins' manifests: imports no plugin that has one
    if as_json:
        print_json(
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
    method: MethodOpt = "workbench",
    rigid: RigidOpt = None,
    textures: Annotated[bool, typer.Option(
        "--textures", help="Draw the parts' texture images where the plugin draws parts "
        "plainly (eyes, teeth); fields stay colour maps.")] = False,
    no_untangle: NoUntangleOpt = False,
) -> None:
    """Render any plugin's layer offscreen to a PNG."""
    from workbench.api import Workbench
    from workbench.datasets import resolve_model
    from workbench.prepare.parts import mark_rigid
    from workbench.view.plugin import load_plugin

    wh = size_of(size)
    p = load_plugin(plugin)
    given = _plugin_params(param or [])
    by_name = {q.name: q for q in p.parameters}
    params = {k: (by_name[k].parse(v) if k in by_name else v) for k, v in given.items()}
    models = [mark_rigid(resolve_model(model, points), rigid or [])] + (
        [resolve_model(other)] if other else [])
    wb = Workbench(*models, faps=fap_values(fap or []) or None, textures=textures,
                   **({} if method == "workbench" else {"method": method}),
                   **({"untangle": False} if no_untangle else {}))
    layer = wb.layer(plugin, **params)
    from workbench.view.render import layer_image, write_png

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
        method="workbench",
    )


@app.command()
def serve(
    model: ModelArg = None,
    port: Annotated[int, typer.Option("--port", help="TCP port.")] = 8080,
    host: Annotated[str, typer.Option("--host", help="Address to listen on.")] = "127.0.0.1",
    fap: Annotated[Path | None, typer.Option(
        "--fap", help="A .fap file shown on the timeline (frame 0).")] = None,
    workdir: Annotated[Path | None, typer.Option(
        "--workdir", help="Work folder: the page saves only inside it (default: current).")]
        = None,
    token: Annotated[str | None, typer.Option(
        "--token", help="Token every request must carry (default: a random one).")] = None,
    no_token: Annotated[bool, typer.Option(
        "--no-token", help="Serve without a token (loopback --host only).")] = False,
    log: Annotated[Path | None, typer.Option(
        "--log", help="Log file (default: facewb-serve.log in the work folder).")] = None,
) -> None:
    """Start the web workbench (trame) and print its URL (with ?token=...)."""
    from workbench.app import serve as serve_app

    serve_app(model, port, host, fap=fap, workdir=workdir, token=token, no_token=no_token,
              log=log)


