"""The Python / Jupyter front end.

>>> from workbench.api import Workbench
>>> wb = Workbench("generic-a")                       # doctest: +SKIP
>>> pl = wb.show("sibson-weights", fp="2.2")          # doctest: +SKIP
>>> pl.show()                                          # doctest: +SKIP

:meth:`Workbench.show` returns a PyVista plotter, so PyVista's notebook
backends (``pv.set_jupyter_backend("trame")`` or ``"static"``) display it.
Pass ``off_screen=True`` (default off-screen when there is no display) for
scripts; :meth:`Workbench.image` and :meth:`Workbench.save` render directly.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from workbench.animation.fap import FapFrame, frame_from_values
from workbench.datasets import resolve_model
from workbench.model import FaceModel
from workbench.view.plugin import Layer, catalogue, load_plugin, run_plugin
from workbench.view.session import Session


def _as_model(m: FaceModel | str | Path) -> FaceModel:
    return m if isinstance(m, FaceModel) else resolve_model(m)


class Workbench:
    """Models, a FAP frame and a selected feature point, and the plugins to look at them.

    Parameters
    ----------
    model, *others
        Models or dataset names / mesh paths; the first is the primary model,
        a second one is what the comparison plugin compares with.
    fp
        Selected feature point (default of every plugin's ``fp`` parameter).
    faps
        Current FAP values ``{name_or_number: value}`` in FAPU.
    **rig_options
        Passed to :func:`workbench.animation.rig.build_rig` (``depth``, ``margin``...), or
        ``method="paper"`` (a deformation method, :mod:`workbench.methods`) with its parameters.
    textures
        Show the parts' texture images where plugins draw parts plainly
        (:attr:`workbench.view.session.Session.textures`).
    """

    def __init__(
        self,
        model: FaceModel | str | Path,
        *others: FaceModel | str | Path,
        fp: str = "2.2",
        faps: Mapping[int | str, float] | None = None,
        textures: bool = False,
        **rig_options: Any,
    ) -> None:
        models = tuple(_as_model(m) for m in (model, *others))
        frame = frame_from_values(faps) if faps else None
        self.session = Session(models, frame, fp, rig_options, textures=textures)

    # -- state -------------------------------------------------------------
    def select(self, fp: str) -> Workbench:
        """Select a feature point (the default ``fp`` of the plugins)."""
        self.session = self.session.replace(selected_fp=fp)
        return self

    def set_faps(self, faps: Mapping[int | str, float] | FapFrame | None) -> Workbench:
        """Set the current FAP frame (``None``: neutral)."""
        frame = faps if isinstance(faps, FapFrame) or faps is None else frame_from_values(faps)
        self.session = self.session.replace(frame=frame)
        return self

    @staticmethod
    def plugins() -> list[str]:
        """Names of the declared plugins, read from their manifests (nothing imported).

        A plugin no manifest describes is imported to read it, and left out if it fails.
        """
        return [e.name for e, info, _ in catalogue() if info is not None]

    # -- plugins -----------------------------------------------------------
    def layer(self, plugin: str, **params: Any) -> Layer:
        """Run a plugin on the current session and return its layer."""
        return run_plugin(load_plugin(plugin), self.session, **params)

    def show(
        self,
        plugin: str,
        size: tuple[int, int] = (800, 600),
        view: str = "front",
        off_screen: bool | None = None,
        **params: Any,
    ):
        """A PyVista plotter showing a plugin's layer (call ``.show()`` on it)."""
        import pyvista as pv

        from workbench.view.render import layer_plotter

        if off_screen is None:
            off_screen = pv.OFF_SCREEN
        return layer_plotter(
            self.layer(plugin, **params), self.session.models, size, view, off_screen=off_screen
        )

    def image(
        self, plugin: str, size: tuple[int, int] = (800, 600), view: str = "front", **params: Any
    ) -> np.ndarray:
        """A plugin's layer rendered offscreen, deterministically, as an (h, w, 3) image."""
        from workbench.view.render import layer_image

        return layer_image(self.layer(plugin, **params), self.session.models, size, view)

    def save(
        self,
        plugin: str,
        path: str | Path,
        size: tuple[int, int] = (800, 600),
        view: str = "front",
        **params: Any,
    ) -> Path:
        """Render a plugin's layer to a PNG file (atomically)."""
        from workbench.view.render import write_png

        return write_png(self.image(plugin, size, view, **params), path)
