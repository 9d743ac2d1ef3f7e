"""Render docs/img/calibration-*.png: generic-a before, after calibration, and the target.

Run from the repository: ``.venv/bin/python docs/make_calibration_figure.py``. The song.WRL
panel needs ``../shared`` (skipped with a message otherwise).
"""

from __future__ import annotations

from pathlib import Path

from workbench.datasets import resolve_model
from workbench.io import load_model
from workbench.prepare.calibrate import calibrate, targets_from_model
from workbench.view import render

HERE = Path(__file__).resolve().parent
SONG = HERE.parents[1] / "shared" / "data" / "third_party" / "crystal_ttvs" / "song.WRL"


def _flipped(generic, calibrated):
    """Centres of the calibrated skin's flipped triangles (or None): drawn as rings, since
    the triangles themselves are small and face into the head."""
    import pyvista as pv

    from workbench.geometry.topology import flipped_faces_against

    V, F = calibrated.skin.vertices, calibrated.skin.faces
    bad = flipped_faces_against(generic.skin.vertices, V, F)
    if len(bad) == 0:
        return None
    return pv.PolyData(V[F[bad]].mean(axis=1) + [0.0, 0.0, 2.0])


def figure(generic, target, path: Path, view: str = "three-quarter",
           show_as_given: bool = False) -> None:
    """Before | (targets as given, folds in red) | calibrated with the repair policy | target."""
    targets = targets_from_model(target)
    calibrated, report = calibrate(generic, targets)
    panels = [(generic, f"{generic.name} (before)")]
    if show_as_given:
        as_given, rep0 = calibrate(generic, targets, target_policy="keep", untangle=False)
        panels.append((as_given, f"targets as given: {rep0.flipped_faces} flipped (yellow)"))
    fixes = report.target_repairs
    changed = len(fixes.separated) * 2 + len(fixes.dropped)
    panels += [
        (calibrated, f"calibrated: {len(report.residuals)} points ({changed} repaired), "
                     f"{report.flipped_faces} flipped"),
        (target, f"target: {target.name}"),
    ]
    pl = render.make_plotter((500 * len(panels), 520), shape=(1, len(panels)))
    try:
        for k, (model, title) in enumerate(panels):
            pl.subplot(0, k)
            render.add_model(pl, model)
            if model is not generic and model is not target:
                folds = _flipped(generic, model)
                if folds is not None:
                    pl.add_mesh(folds, color="yellow", point_size=16, render_points_as_spheres=True)
            render.set_view(pl, model, view)
            render.add_feature_point_labels(pl, model, texts=False)
            pl.add_text(title, position="upper_left", font_size=10, color="black")
        render.write_png(render.snapshot(pl), path)
    finally:
        pl.close()
    print(f"wrote {path}: max residual {report.max_relative_residual_honoured:.1e} of "
          f"the face size on the targets used as given; repairs {fixes.as_dict()}")


def main() -> None:
    generic = resolve_model("generic-a")
    figure(generic, resolve_model("generic-b"), HERE / "img" / "calibration-generic-b.png")
    if SONG.exists():
        figure(generic, load_model(SONG), HERE / "img" / "calibration-song.png", view="front",
               show_as_given=True)
    else:
        print(f"skipped the song.WRL figure: {SONG} is absent")


if __name__ == "__main__":
    main()
