"""The study's report: ``index.html`` with plots (matplotlib) and renders (PyVista), and
``results.parquet``.

Pictures
--------
- ``index-by-fap.png``: per FAP, the cross-model dependence (mean over models) of each method;
- ``heatmap-<metric>.png``: method x model, the mean over FAPs of a metric;
- ``fap-<n>-<method>.png``: the same FAP on every model under one method, the skin coloured
  by its displacement as a fraction of the feature-point motion (0 white-blue .. 1 yellow);
- ``worst-<k>.png``: the worst (method, model, FAP) cases by dependence, flips and leakage.

Renders are study units too (:func:`render_unit`), so they run on the Dask workers.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from workbench.atomic import atomic_path, atomic_write
from workbench.study import job
from workbench.study.run import (
    StudyResult,
    method_call,
    method_order,
    summary,
    write_results,
)

#: FAPs rendered on every model per method (when the study poses them).
RENDER_FAPS = (4, 12, 19, 31)
#: Worst cases shown with a picture, per criterion.
WORST = 3
#: Size of one model's viewport in the renders, pixels.
TILE = (260, 300)
#: Camera zoom on each model (whole heads leave the face small at 1).
ZOOM = 1.3
#: Colour map of displacement fractions (perceptually uniform, dark = still).
CMAP = "viridis"


# -- renders --------------------------------------------------------------------------


def render_unit(method: str, params: Mapping[str, Any], models: Sequence[tuple[str, str]],
                fap: int, value: float = job.DEFAULT_VALUE) -> np.ndarray | str:
    """One row of renders: ``fap`` at ``value`` FAPU on each model under ``method``.

    Parameters
    ----------
    models
        ``(label, spec)`` of each model, one viewport each (front view, framed on it).

    Returns
    -------
    numpy.ndarray or str
        (h, w, 3) uint8 image; the error's text if the unit failed (reported, not dropped).
    """
    job._prepare_process()
    try:
        from workbench.view import render

        pl = render.make_plotter((TILE[0] * len(models), TILE[1]), shape=(1, len(models)))
        try:
            for i, (label, spec) in enumerate(models):
                pl.subplot(0, i)
                _add_posed(pl, method, params, label, spec, fap, value)
            return render.snapshot(pl)
        finally:
            pl.close()
    except Exception as exc:  # reported in the report
        return job._describe(exc)


def _add_posed(pl, method, params, label, spec, fap, value) -> None:
    from workbench import mpeg4
    from workbench.study import metrics
    from workbench.view import render

    title = label
    try:
        rig = job.rig_for(spec, method, params)
        model = rig.model
        if fap not in rig.kinematics.supported:
            render.add_model(pl, model)
            render.set_view(pl, model, "front", zoom=ZOOM)
            pl.add_text(f"{label}: no FAP {fap}", position="upper_left", font_size=9,
                        color="black")
            return
        posed = rig.pose({fap: value}, head=False, untangle=False)  # the raw method
        unit = float(rig.kinematics.unit[fap])
        motion = metrics.fap_motion(mpeg4.fap(fap).translation, value) * unit
        mag = np.linalg.norm(posed[model.skin.name] - model.skin.vertices, axis=1) / motion
        render.add_model(pl, model, vertices=posed, skin_scalars=mag, cmap=CMAP,
                         clim=(0.0, 1.0), show_scalar_bar=False)
        render.set_view(pl, model, "front", zoom=ZOOM)
    except Exception as exc:
        title = f"{label}: {type(exc).__name__}"
    pl.add_text(title, position="upper_left", font_size=9, color="black")


# -- plots ----------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    _plt().close(fig)
    return path


def _ok(result: StudyResult) -> list[dict[str, Any]]:
    return [r for r in result.rows if r["status"] == "ok" and r["fap"]]


def per_fap_dependence(result: StudyResult) -> dict[str, dict[int, float]]:
    """Method -> FAP -> mean dependence over the models (finite values only)."""
    acc: dict[str, dict[int, list[float]]] = {}
    for r in _ok(result):
        if np.isfinite(r["dependence"]):
            acc.setdefault(r["method"], {}).setdefault(r["fap"], []).append(r["dependence"])
    return {m: {f: float(np.mean(v)) for f, v in d.items()} for m, d in acc.items()}


def plot_index_by_fap(result: StudyResult, path: Path) -> Path:
    """Per FAP (one group of horizontal bars each), the dependence of each method."""
    from workbench import mpeg4

    plt = _plt()
    per = per_fap_dependence(result)
    meths = method_order([m for m in result.plan.methods if m in per])
    faps = sorted({f for d in per.values() for f in d})
    fig, ax = plt.subplots(figsize=(7.5, 1.2 + (0.06 * len(meths) + 0.05) * len(faps)))
    y = np.arange(len(faps))
    h = 0.8 / max(1, len(meths))
    for i, m in enumerate(meths):
        ax.barh(y + (i - (len(meths) - 1) / 2) * h, [per[m].get(f, np.nan) for f in faps], h,
                label=f"{m} (index {result.index.get(m, math.nan):.3f})")
    ax.set_yticks(y, [f"{f} {mpeg4.fap(f).name}" for f in faps], fontsize=7)
    ax.set_ylim(len(faps) - 0.5, -0.5)
    ax.set_xlabel("cross-model dependence (RMS difference / FP motion), mean over models")
    ax.legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2,
              title="model dependence per FAP (index = mean over FAPs)", title_fontsize=8)
    ax.grid(axis="x", alpha=0.3)
    return _save(fig, path)


def metric_matrix(result: StudyResult, metric: str) -> tuple[list[str], list[str], np.ndarray]:
    """(methods, models, mean over FAPs of ``metric``) for a heat map."""
    rows = _ok(result)
    meths = method_order(list(dict.fromkeys(r["method"] for r in rows)))
    models = [k for k in result.plan.models if any(r["model"] == k for r in rows)]
    M = np.full((len(meths), len(models)), np.nan)
    for i, m in enumerate(meths):
        for j, k in enumerate(models):
            v = [r[metric] for r in rows if r["method"] == m and r["model"] == k
                 and np.isfinite(r[metric])]
            if v:
                M[i, j] = float(np.mean(v))
    return meths, models, M


def plot_heatmap(result: StudyResult, metric: str, title: str, path: Path) -> Path:
    """Method x model heat map of a metric's mean over FAPs, values written in the cells."""
    plt = _plt()
    meths, models, M = metric_matrix(result, metric)
    fig, ax = plt.subplots(figsize=(1.2 + 1.1 * len(models), 0.8 + 0.5 * len(meths)))
    im = ax.imshow(M, cmap="magma_r", aspect="auto")
    ax.set_xticks(range(len(models)), [_short(k) for k in models], rotation=30, ha="right")
    ax.set_yticks(range(len(meths)), meths)
    finite = M[np.isfinite(M)]
    mid = float(np.nanmean(finite)) if finite.size else 0.0
    for i in range(len(meths)):
        for j in range(len(models)):
            if np.isfinite(M[i, j]):
                ax.text(j, i, f"{M[i, j]:.3g}", ha="center", va="center", fontsize=8,
                        color="white" if M[i, j] > mid else "black")
    ax.set_title(title, fontsize=10)
    fig.colorbar(im, ax=ax, fraction=0.04)
    return _save(fig, path)


def _short(label: str) -> str:
    return Path(label).stem if "/" in label else label


# -- the page -------------------------------------------------------------------------


HEATMAPS = (("dependence", "cross-model dependence (mean over FAPs)"),
            ("region_fraction", "region: fraction of the skin area"),
            ("leakage", "leakage across mouth / eye openings (fraction of FP motion)"),
            ("flipped_triangles", "flipped triangles (mean per FAP)"),
            ("max_dihedral_change", "largest dihedral-angle change, radians"),
            ("max_edge_strain", "largest edge strain |l/l0 - 1|"))


def worst_cases(result: StudyResult, n: int = WORST) -> list[tuple[str, dict[str, Any]]]:
    """The worst rows by dependence, flipped triangles and leakage: ``[(criterion, row)]``."""
    rows = _ok(result)
    out = []
    for crit in ("dependence", "flipped_triangles", "leakage"):
        ranked = sorted((r for r in rows if np.isfinite(r[crit]) and r[crit] > 0),
                        key=lambda r: -r[crit])
        out += [(crit, r) for r in ranked[:n]]
    return out


def write_report(result: StudyResult, out: str | Path, scheduler: str = "local",
                 progress: bool = True, client: Any = None,
                 render_faps: Sequence[int] = RENDER_FAPS) -> Path:
    """Write ``index.html``, its pictures and ``results.parquet`` into ``out``.

    Returns the path of ``index.html``.
    """
    from workbench.view import render

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_results(result, out / "results.parquet")
    pics: dict[str, str] = {}
    plot_index_by_fap(result, out / "index-by-fap.png")
    for metric, title in HEATMAPS:
        plot_heatmap(result, metric, title, out / f"heatmap-{metric}.png")
    posed = {f for r in _ok(result) for f in [r["fap"]]}
    faps = [f for f in render_faps if f in posed]
    specs = [(k, result.models[k].spec) for k in result.plan.models
             if result.models[k].status == "ok"]
    calls = []
    for m in method_order(list(result.plan.methods)):  # method-major: a worker reuses rigs
        for f in faps:
            name, params = method_call(result.plan, m)
            calls.append(job.Call(f"render-fap-{f}-{_safe(m)}", render_unit,
                                  (name, params, specs, f, result.plan.value),
                                  f"fap-{f}-{_safe(m)}.png"))
    worst = worst_cases(result)
    for k, (_, r) in enumerate(worst):
        name, params = method_call(result.plan, r["method"])
        calls.append(job.Call(f"render-worst-{k}", render_unit,
                              (name, params, [(r["model"], result.models[r["model"]].spec)],
                               r["fap"], result.plan.value), f"worst-{k}.png"))
    images = job.run_units(calls, scheduler, None, progress, "renders", client)
    render_errors = {}
    for c in calls:
        img = images[c.key]
        if isinstance(img, np.ndarray):
            render.write_png(img, out / c.label)
            pics[c.label] = c.label
        else:
            render_errors[c.label] = str(img)
    page = _page(result, faps, worst, pics, render_errors)
    with atomic_write(out / "index.html") as fh:
        fh.write(page)
    return out / "index.html"


def _safe(name: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in name)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    th = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "–" if not np.isfinite(v) else f"{v:.4g}"
    return html.escape(str(v))


def _page(result: StudyResult, faps, worst, pics, render_errors) -> str:
    from workbench import mpeg4

    s = summary(result)
    meths = method_order(list(result.plan.methods))
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>Model-dependence study</title>",
        "<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;"
        "font-size:13px}th{background:#f3f3f3}img{max-width:100%}.err{color:#a00}</style>"
        "</head><body>",
        "<h1>How much does a FAP implementation depend on the face model?</h1>",
        "<p>Every model is calibrated onto the reference face "
        f"<b>{html.escape(_short(result.plan.reference))}</b> (Sibson DFFD); each method's "
        "displacement field of a FAP is carried over and compared with the other models' "
        "(RMS of the difference in FAPU, over the vertices where either moves, divided by the "
        "feature-point motion). The model-dependence index of a method is the mean over FAPs "
        "of that number (mean over models). Lower is less model-dependent. FAP value "
        f"{result.plan.value:g} FAPU. See docs/study.md.</p>",
        "<h2>Index per method</h2>",
        _table(["method", "model-dependence index", "max feature-point error (FAPU)",
                "parameters"],
               [[m, result.index.get(m, math.nan), s["max_fp_error_fapu"].get(m, math.nan),
                 str(method_call(result.plan, m)[1] or "defaults")]
                for m in meths]),
        "<h2>Models</h2>",
        _table(["model", "status", "skin vertices", "single-point FAPs", "calibration"],
               [[_short(k), f.status, f.n_vertices, len(f.faps),
                 ", ".join(f"{a}={_cell(b)}" for a, b in f.calibration.items()) or f.error]
                for k, f in result.models.items()]),
    ]
    fails = result.failures()
    parts.append(f"<h2>Units that did not run ({len(fails)})</h2>")
    parts.append(_table(["unit", "status", "error"],
                        [[f["unit"], f["status"], f["error"]] for f in fails])
                 if fails else "<p>None: every unit ran.</p>")
    parts += ["<h2>Dependence per FAP</h2>", "<img src='index-by-fap.png'>",
              "<h2>Method × model</h2>"]
    parts += [f"<img src='heatmap-{m}.png'>" for m, _ in HEATMAPS]
    parts.append("<h2>The same FAP on every model</h2><p>Skin coloured by displacement / "
                 "feature-point motion (viridis, 0 dark to 1 yellow).</p>")
    for f in faps:
        parts.append(f"<h3>FAP {f} {html.escape(mpeg4.fap(f).name)}</h3>")
        for m in meths:
            name = f"fap-{f}-{_safe(m)}.png"
            parts.append(f"<p><b>{html.escape(m)}</b><br>" + (
                f"<img src='{name}'>" if name in pics else
                f"<span class='err'>render failed: {html.escape(render_errors.get(name, ''))}"
                "</span>") + "</p>")
    parts.append("<h2>Worst cases</h2>")
    for k, (crit, r) in enumerate(worst):
        name = f"worst-{k}.png"
        parts.append(f"<p>{html.escape(crit)} = {_cell(float(r[crit]))}: "
                     f"<b>{html.escape(r['method'])}</b> on {html.escape(_short(r['model']))}, "
                     f"FAP {r['fap']} "
                     f"{html.escape(r['fap_name'])}<br>"
                     + (f"<img src='{name}'>" if name in pics else
                        f"<span class='err'>{html.escape(render_errors.get(name, ''))}</span>")
                     + "</p>")
    parts.append("<h2>Raw results</h2><p><a href='results.parquet'>results.parquet</a>: one row "
                 "per (method, model, FAP or frame), columns " + ", ".join(
                     f"<code>{c}</code>" for c in _columns()) + f". {s['rows']} rows; the study "
                 f"took {result.seconds:.0f} s.</p></body></html>")
    return "\n".join(parts)


def _columns() -> tuple[str, ...]:
    from workbench.study.run import COLUMNS

    return COLUMNS
