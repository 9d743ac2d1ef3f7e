"""``facewb methods|study``: the deformation methods and the model-dependence study."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from workbench.cli.core import JsonOpt, app, out, print_json
from workbench.errors import WorkbenchError


@app.command()
def methods(as_json: JsonOpt = False) -> None:
    """List the deformation methods (entry-point group facewb.methods) and their parameters."""
    from workbench.methods import describe

    items = describe()
    if as_json:
        print_json(items)
        return
    t = Table("name", "description", "parameters", title=f"methods ({len(items)})")
    for m in items:
        if m["error"]:
            t.add_row(m["name"], f"[red]failed to load[/red]: {m['error']}", "")
        else:
            params = ", ".join(f"{p['name']}={p['default']}" for p in m["parameters"])
            t.add_row(m["name"], m["description"], params)
    out.print(t)


def _split(values: list[str] | None) -> list[str]:
    """Repeated options and comma lists alike (``--models a,b --models c``); a method's own
    ``NAME:KEY=V,KEY=V`` parameters stay with it."""
    items: list[str] = []
    for v in values or []:
        for part in v.split(","):
            part = part.strip()
            if not part:
                continue
            if "=" in part and ":" not in part and items and ":" in items[-1]:
                items[-1] += "," + part  # another KEY=VALUE of the previous method
            else:
                items.append(part)
    return items


@app.command()
def study(
    models: Annotated[list[str] | None, typer.Option(
        "--models", help="Models: study labels (generic-a, song, greta, candide3, mediapipe, "
        "surrey...), dataset names or files; default: every one present.")] = None,
    method_names: Annotated[list[str] | None, typer.Option(
        "--methods", help="Methods (see facewb methods), NAME or NAME:KEY=VALUE; default: "
        "paper, workbench, raised-cosine, rbf, geodesic.")] = None,
    faps: Annotated[list[str] | None, typer.Option(
        "--faps", help="FAP numbers or names; default: every single-point FAP a model "
        "can show.")] = None,
    fap_files: Annotated[list[Path] | None, typer.Option(
        "--fap-files", help=".fap files whose frames are posed too (instead of single FAPs "
        "unless --faps is given).")] = None,
    value: Annotated[float, typer.Option("--value", help="FAP value, FAPU.")] = 200.0,
    reference: Annotated[str, typer.Option(
        "--reference", help="The common face every model is calibrated onto.")] = "generic-a",
    scheduler: Annotated[str, typer.Option(
        "--scheduler", help="'local' (a LocalCluster of 2 workers), 'inprocess', or a Dask "
        "scheduler tcp://HOST:PORT.")] = "local",
    output: Annotated[Path, typer.Option("-o", "--output", help="Report folder.")] = Path(
        "report"),
    no_cache: Annotated[bool, typer.Option(
        "--no-cache", help="Recompute every unit (the cache is OUTPUT/cache).")] = False,
    as_json: JsonOpt = False,
) -> None:
    """The model-dependence study: methods x models x FAPs, as index.html + results.parquet."""
    from workbench.study import job
    from workbench.study.report import write_report
    from workbench.study.run import StudyPlan, run_study, summary

    chosen = _split(models) or job.available_models()
    if not chosen:
        raise WorkbenchError("option --models: no model given and none of the study's models "
                             "is present")
    files = tuple(str(p) for p in fap_files or [])
    for p in files:
        if not Path(p).exists():
            raise WorkbenchError(f"option --fap-files: {p}: no such file")
    if faps:
        from workbench import mpeg4

        fap_list: tuple[int, ...] | None = tuple(mpeg4.fap(_number(f)).number
                                                 for f in _split(faps))
    else:
        fap_list = () if files else None
    plan = StudyPlan(models=tuple(chosen),
                     methods=tuple(_split(method_names) or job.STUDY_METHODS),
                     faps=fap_list, fap_files=files, value=value, reference=reference)
    cache = None if no_cache else output / "cache"
    with job.dask_client(scheduler) as client:  # one cluster for the units and the renders
        result = run_study(plan, scheduler=scheduler, cache_dir=cache, progress=not as_json,
                           client=client)
        index = write_report(result, output, scheduler=scheduler, progress=not as_json,
                             client=client)
    s = summary(result)
    if as_json:
        print_json({**s, "report": str(index), "results": str(output / "results.parquet")})
        return
    t = Table("method", "model-dependence index", "max FP error (FAPU)",
              title="model-dependence study")
    for m in plan.methods:
        t.add_row(m, f"{s['index'].get(m, float('nan')):.4f}",
                  f"{s['max_fp_error_fapu'].get(m, float('nan')):.2g}")
    out.print(t)
    for f in s["failures"]:
        out.print(f"[yellow]{f['status']}[/yellow]: {f['unit']}: {f['error']}")
    out.print(f"wrote {index} and {output / 'results.parquet'} ({s['rows']} rows, "
              f"{s['seconds']:.0f} s)")


def _number(text: str) -> int | str:
    return int(text) if text.isdigit() else text
