"""What the web page shows and edits, without the web: models, FAPs, timeline, plugin, picture.

The trame server (:mod:`workbench.app.server`) is a thin adapter over one
:class:`Workspace`: every widget calls a method here, and every picture comes
from :meth:`Workspace.draw`, which asks :mod:`workbench.view.render` to draw either
the posed model (:func:`~workbench.view.render.add_model`) or a plugin's layer
(:func:`~workbench.view.render.layer_plotter`). No analysis is done here.

A method that fails (a bad upload, a malformed ``.fap``, a bad plugin
parameter) raises :class:`~workbench.errors.WorkbenchError` and leaves the
workspace as it was, so the page can show the message and carry on.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from workbench import mpeg4
from workbench.animation.fap import (
    FIRST_LOW_LEVEL,
    ExpressionParam,
    FapFrame,
    VisemeParam,
    frame_from_values,
    iter_held,
)
from workbench.app.fpedit import move_feature_point, violation_messages
from workbench.app.modelimport import CleanupSummary, cleanup_summary, read_upload
from workbench.datasets import DEFAULT_MODEL, list_datasets, resolve_model
from workbench.errors import WorkbenchError
from workbench.view.lod import CoarseView, add_coarse_twins, part_coarse_triangles
from workbench.view.plugin import Layer, load_plugin, resolve_params, run_plugin
from workbench.view.render import (
    add_feature_point_labels,
    add_model,
    layer_plotter,
    make_plotter,
    redraw_layer,
    set_view,
    snapshot,
    write_png,
)
from workbench.view.session import Session
from workbench.view.textures import part_points, set_part_points

#: Largest ``.fap`` upload accepted (bytes); the page holds the whole file.
MAX_UPLOAD_BYTES = 50_000_000

#: Edits (point moves, clean-ups) that :meth:`Workspace.undo` can take back.
MAX_UNDO = 50


class RigNotReady(WorkbenchError):
    """The primary model's rig is being built: FAP edits wait until it is ready."""


@dataclass(frozen=True)
class Cleanup:
    """What :func:`workbench.prepare.cleanup.clean` would do to an imported model.

    Attributes
    ----------
    cleaned
        The cleaned model (the model itself when nothing changes).
    summary
        The import card's text (:func:`~workbench.app.modelimport.cleanup_summary`).
    warnings
        What the readers warned about while importing.
    """

    cleaned: Any
    summary: CleanupSummary
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class _Edit:
    """An undo step: the session before an edit, whether its rig was built, what the edit was."""

    session: Session
    rig_ready: bool
    what: str


@dataclass(frozen=True)
class Timeline:
    """A loaded ``.fap`` file: its name, frame rate, the held frames (hold rule applied) and
    what the reader warned about (naming the upload)."""

    name: str
    fps: float
    frames: tuple[FapFrame, ...]
    warnings: tuple[str, ...] = ()


class _PosedPoints:
    """Feature-point positions as :func:`~workbench.view.render.add_feature_point_labels`
    reads them from a model (``position(id)``), here those of the posed face."""

    def __init__(self, positions: Mapping[str, np.ndarray]) -> None:
        self._positions = positions

    def position(self, fp_id: str) -> np.ndarray:
        return self._positions[fp_id]


def _move_mark(pl, names: list[str], position: np.ndarray) -> bool:
    """Put the points of the mark's actors ``names`` (a sphere, a label: one point each) at
    ``position``; ``False`` when an actor is not the kind
    :func:`~workbench.view.render.add_feature_point_labels` makes (then draw it anew)."""
    from vtkmodules.vtkRenderingLabel import vtkPointSetToLabelHierarchy

    sets = []
    actors = pl.renderer.actors  # a new dict at each call (1 ms with generic-b's parts)
    for name in names:
        actor = actors.get(name)
        mapper = actor.GetMapper() if actor is not None else None
        if mapper is None or mapper.GetNumberOfInputConnections(0) != 1:
            return False
        source = mapper.GetInputConnection(0, 0).GetProducer()
        data = (source.GetInputDataObject(0, 0) if isinstance(source, vtkPointSetToLabelHierarchy)
                else mapper.GetInputDataObject(0, 0))
        if data is None or not hasattr(data, "GetPoints") or data.GetPoints() is None:
            return False
        sets.append(data)
    if not sets:
        return False
    for data in sets:
        points = data.GetPoints()
        for k in range(points.GetNumberOfPoints()):
            points.SetPoint(k, *map(float, position))
        points.Modified()
        data.Modified()
    return True


class Workspace:
    """The state behind the web workbench.

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name (default :data:`DEFAULT_MODEL`).
    size
        (width, height) of the picture in pixels (the view resizes it later).
    workdir
        The folder files named by the page are saved in (default: the current
        directory); see :func:`workbench.app.access.confine`.
    """

    def __init__(self, model_spec: str | None = None, size: tuple[int, int] = (800, 600),
                 workdir: str | Path | None = None) -> None:
        self.size = size
        self.workdir = Path(workdir or Path.cwd()).resolve()
        self.model_spec = model_spec or DEFAULT_MODEL
        self.second_spec: str | None = None
        # every model read, imported or edited, by spec: switching back finds the edits
        self._models: dict[str, Any] = {self.model_spec: resolve_model(self.model_spec)}
        self._given_spec = self.model_spec
        self.cleanups: dict[str, Cleanup] = {}
        self._history: list[_Edit] = []
        self._rig_ready = False
        self._rig_job: Session | None = None
        self.rig_error: str | None = None
        self.session = Session((self._models[self.model_spec],), None, "2.2")
        self.session = self.session.replace(selected_fp=self._valid_fp(self.model))
        self.faps: dict[int, float] = {}
        self.viseme: VisemeParam | None = None
        self.expression: ExpressionParam | None = None
        self.timeline: Timeline | None = None
        self.frame_index = 0
        self.use_timeline = False
        self.plugin: str | None = None
        self.params: dict[str, Any] = {}
        self.layer: Layer | None = None
        self.plotter = None
        self._meshes: dict | None = None
        self._coarse = CoarseView([])  # the posed model's coarse twins (interactive pictures)
        self._view_key: tuple | None = None
        self._view_spec: str | None = None
        self._label_actors: list[str] = []  # the selection mark of the current plotter
        self._label_fp: str | None = None  # the point it marks
        self.textures = True  # draw the texture images of textured parts
        self._uploads: Path | None = None
        #: where temporary folders go (``None``: the system's temporary directory)
        self.temp_dir: Path | None = None

    # -- models ------------------------------------------------------------
    @property
    def model(self):
        """The primary model."""
        return self.session.model

    def model_choices(self) -> list[str]:
        """Embedded dataset names, the model given at start when it is a file, the imports."""
        names = [d.name for d in list_datasets()]
        extra = [s for s in self._models if s not in names]
        return [*extra, *names]

    def _resolve(self, spec: str):
        model = self._models.get(spec)
        if model is None:
            model = resolve_model(spec)
            self._models[spec] = model
        return model

    def load_model(self, spec: str) -> None:
        """Make ``spec`` (a dataset, a path or an imported model's name) the primary model.

        Its rig is built by :meth:`build_rig` or by the job of :meth:`rig_job`;
        until then the model shows at rest. Edits of the previous model stay
        with it (choosing it again finds them) but cannot be undone any more.
        """
        model = self._resolve(spec)
        self.model_spec = spec
        self._history.clear()
        self._set_primary(model, self._valid_fp(model))

    def _set_primary(self, model, selected: str | None) -> None:
        """A fresh session on ``model`` (no rig yet), keeping the frame and second model."""
        others = self.session.models[1:]
        self.session = Session((model, *others), self.session.frame, selected,
                               self.session.rig_options)
        self._models[self.model_spec] = model
        self._rig_ready = False
        self.rig_error = None
        self._meshes = None

    def set_second_model(self, spec: str | None) -> None:
        """The model comparison plugins compare with (``None``: only the primary one)."""
        models = (self.model,) if not spec else (self.model, self._resolve(spec))
        self.session = self.session.replace(models=models)
        self.second_spec = spec or None

    def _valid_fp(self, model) -> str | None:
        fp = self.session.selected_fp
        if fp in model.feature_points:
            return fp
        return next(iter(model.feature_points), None)

    # -- import and clean-up ---------------------------------------------------
    def import_model(self, files: Mapping[str, bytes],
                     points: tuple[str, bytes] | None = None) -> str:
        """Read an uploaded model and make it the primary one; the previous stays when it fails.

        Parameters
        ----------
        files, points
            As :func:`workbench.app.modelimport.read_upload`: the mesh file
            (and files it refers to) by name, and optionally a feature-point file.

        Returns
        -------
        str
            The name the model goes by in the model lists (the mesh file's name,
            numbered when an earlier import had it). :attr:`cleanups` holds
            what the clean-up would change.

        Raises
        ------
        ParseError, WorkbenchError
            See :func:`~workbench.app.modelimport.read_upload`.
        """
        from workbench.prepare.cleanup import clean

        if self._uploads is None:  # the texture images of imported models stay here
            import tempfile

            self._uploads = Path(tempfile.mkdtemp(prefix="facewb-uploads-", dir=self.temp_dir))
        upload = read_upload(files, points, keep=self._uploads)
        cleaned, report = clean(upload.model)
        spec = self.add_model(upload.mesh_name, upload.model)
        self.cleanups[spec] = Cleanup(
            cleaned, cleanup_summary(upload.model.name, report, upload.model.units),
            upload.warnings)
        self.load_model(spec)
        return spec

    @property
    def cleanup(self) -> Cleanup | None:
        """The clean-up of the primary model when it was imported (``None`` otherwise)."""
        return self.cleanups.get(self.model_spec)

    def clean(self) -> CleanupSummary:
        """Replace the primary model by its cleaned version (undoable); returns the new summary.

        The feature points follow their vertices (:func:`workbench.prepare.cleanup.clean`);
        the rig has to be built again.
        """
        from workbench.prepare.cleanup import clean

        if self.cleanup is None:
            cleaned, _ = clean(self.model)
        else:
            cleaned = self.cleanup.cleaned
        after, report = clean(cleaned)  # what is left to fix: normally nothing
        self._push_edit("clean-up")
        self.cleanups[self.model_spec] = Cleanup(
            after, cleanup_summary(cleaned.name, report, cleaned.units))
        self._set_primary(cleaned, self._valid_fp(cleaned))
        return self.cleanups[self.model_spec].summary

    # -- feature-point editing ---------------------------------------------------
    def _push_edit(self, what: str) -> None:
        self._history.append(_Edit(self.session, self._rig_ready, what))
        del self._history[:-MAX_UNDO]

    @property
    def undo_label(self) -> str | None:
        """What :meth:`undo` would take back (``None``: nothing)."""
        return self._history[-1].what if self._history else None

    def undo(self) -> str:
        """Take back the last edit (point move or clean-up); returns what it was.

        The earlier model comes back with its rig when that was built.
        """
        if not self._history:
            raise WorkbenchError("nothing to undo")
        edit = self._history.pop()
        cur = self.session
        selected = cur.selected_fp if cur.selected_fp in edit.session.model.feature_points \
            else self._valid_fp(edit.session.model)
        self.session = edit.session.replace(models=(edit.session.model, *cur.models[1:]),
                                            frame=cur.frame, selected_fp=selected)
        self._models[self.model_spec] = self.model
        if edit.what == "clean-up":
            self.cleanups.pop(self.model_spec, None)
        self._rig_ready = edit.rig_ready
        self.rig_error = None
        self._meshes = None
        return edit.what

    def move_point(self, fp_id: str, point: np.ndarray) -> str:
        """Move (or add) ``fp_id`` to the vertex nearest to ``point`` on the shown mesh.

        ``point`` is a surface point of the picture (model units, the posed face
        when FAPs are set); see :func:`workbench.app.fpedit.move_feature_point`.
        The new model replaces the primary one (undoable), ``fp_id`` becomes
        the selection, and the rig has to be built again. Returns ``fp_id``.
        """
        model, _ = move_feature_point(self.model, fp_id, self._pose(), point)
        self._push_edit(f"move {fp_id}")
        self._set_primary(model, fp_id)
        return fp_id

    def pick_point(self, x: float, y: float) -> np.ndarray | None:
        """The surface point of the primary model under pixel (x, y), or ``None``.

        ``x``, ``y`` are pixels from the lower left of the render window;
        only the first viewport (the primary model) is picked.
        """
        import vtk

        if self.plotter is None:
            self.draw()
        renderer = self.plotter.renderers[0]
        picker = vtk.vtkCellPicker()
        picker.SetTolerance(0.0005)
        if not (renderer.IsInViewport(int(x), int(y)) and picker.Pick(x, y, 0, renderer)):
            return None
        return np.array(picker.GetPickPosition())

    def move_point_to_pixel(self, fp_id: str, x: float, y: float) -> str | None:
        """:meth:`move_point` to the surface under pixel (x, y); ``None`` when none is there."""
        point = self.pick_point(x, y)
        return None if point is None else self.move_point(fp_id, point)

    def constraint_report(self):
        """:func:`workbench.mpeg4.check_constraints` on the primary model's points."""
        return mpeg4.check_constraints(self.model.positions(), self.model.size)

    def constraint_messages(self) -> list[str]:
        """The violated constraints of the primary model, one line each (with the residual)."""
        return violation_messages(self.constraint_report(), self.model.units)

    def default_points_path(self) -> Path:
        """Where Save points writes by default: ``NAME.fp.json`` next to the mesh file the
        server was started with (the file it reads back) when that is in the work folder,
        else in the work folder."""
        spec = Path(self.model_spec)
        if self.model_spec == self._given_spec and spec.is_file():
            # the name load_model looks for next to the mesh (io.points_file_for)
            beside = spec.with_name(spec.with_suffix("").name + ".fp.json").resolve()
            if self.workdir in beside.parents:
                return beside
        stem = Path(self.model_spec.split(" (")[0]).with_suffix("").name or "model"
        return self.workdir / f"{stem}.fp.json"

    def save_points(self, path: str | Path | None = None, copy_to: Path | None = None) -> Path:
        """Write the primary model's feature points as ``.fp.json``, atomically.

        Parameters
        ----------
        path
            Destination inside :attr:`workdir` (relative: to it); ``None``:
            :meth:`default_points_path`. Must end in ``.fp.json``, in an
            existing directory.
        copy_to
            A folder of the server's own (e.g. the one it serves downloads
            from) that gets the same file too.

        Raises
        ------
        WorkbenchError
            Not ``.fp.json``, outside the work folder, or in a missing directory.
        """
        from workbench.app.access import confine
        from workbench.io.points import write_points

        path = confine(path or self.default_points_path(), self.workdir,
                       "feature-point file")
        if not path.name.lower().endswith(".fp.json"):
            raise WorkbenchError(f"{path}: feature points are saved as .fp.json; "
                                 "give a file name ending in .fp.json")
        if not path.parent.is_dir():
            raise WorkbenchError(f"{path}: the directory {path.parent} does not exist")
        source = f"web workbench edit of {self.model_spec}"
        write_points(self.model, path, source=source)
        if copy_to is not None:
            write_points(self.model, copy_to / path.name, source=source)
        return path

    # -- rig ---------------------------------------------------------------
    @property
    def rig_ready(self) -> bool:
        """Whether the primary model's rig is built."""
        return self._rig_ready

    @property
    def rig_building(self) -> bool:
        """Whether a :meth:`rig_job` for the primary model is out and not done yet."""
        return (not self._rig_ready and self._rig_job is not None
                and self._rig_job.model is self.model)

    def rig_job(self) -> Callable[[], Session] | None:
        """A function that builds the primary model's rig, for a worker thread.

        Until :meth:`rig_done` gets its result, the model shows at rest, no
        plugin runs and FAP edits raise :class:`RigNotReady`. The job returns
        the session it built the rig in; it builds nothing when a later model
        replaced this one before it started (the later request wins). ``None``
        instead of a job when the rig is built or cannot be.
        """
        if self._rig_ready or self.rig_error is not None:
            return None
        session = self._rig_job = self.session

        def job() -> Session:
            if self.session.model is session.model:
                session.rig(0)
            return session

        return job

    def rig_done(self, session: Session, error: BaseException | None = None) -> bool:
        """Install the rig a :meth:`rig_job` built, or its error; ``False`` when it is stale.

        A model that cannot have a rig (e.g. without feature points) keeps the
        reason in :attr:`rig_error`: it shows at rest and FAP edits say why.
        """
        if session is self._rig_job:
            self._rig_job = None
        if session.model is not self.model or self._rig_ready:
            return False
        if error is not None:
            self.rig_error = str(error) if isinstance(error, WorkbenchError) else (
                f"{type(error).__name__}: {error}")
            return True
        cur = self.session
        # the job's session holds the rig; carry the current frame and selection over
        self.session = session.replace(models=cur.models, frame=cur.frame,
                                       selected_fp=cur.selected_fp)
        self._rig_ready = True
        self.rig_error = None
        return True

    def build_rig(self) -> None:
        """Build the primary model's rig now, on this thread (seconds).

        A model that cannot have a rig keeps the reason in :attr:`rig_error`
        instead of raising.
        """
        if self._rig_ready or self.rig_error is not None:
            return
        session = self.session
        try:
            session.rig(0)
        except Exception as exc:
            self.rig_done(session, exc)
        else:
            self.rig_done(session)

    def _check_rig(self) -> None:
        """Make sure the rig is there for a posed frame (built here unless a job is out)."""
        if not self._rig_ready and not self.rig_building:
            self.build_rig()
        if self._rig_ready:
            return
        if self.rig_error is not None:
            raise WorkbenchError(f"model {self.model.name!r} cannot be animated: "
                                 f"{self.rig_error}")
        raise RigNotReady(f"the rig of {self.model_spec} is being built")

    def _pose(self) -> dict[str, np.ndarray]:
        """Vertices by part as shown: posed with the rig, at rest while it is not there."""
        if self.session.frame is not None and not self.rig_building:
            try:
                self._check_rig()
            except WorkbenchError:
                pass
        if self._rig_ready or self.session.frame is None:
            return self.session.pose(0)
        return {name: p.vertices for name, p in self.model.parts.items()}

    # -- FAPs --------------------------------------------------------------
    def set_faps(
        self,
        values: Mapping[int, float],
        viseme: VisemeParam | None = None,
        expression: ExpressionParam | None = None,
    ) -> None:
        """Set the slider FAPs (FAPU, AU for rotations); zeros are dropped. Leaves the timeline.

        Raises :class:`RigNotReady` while the rig is being built (the caller
        applies the values again once it is ready) and :class:`WorkbenchError`
        for a model that cannot have a rig; neutral values are always accepted.
        """
        faps = {int(k): float(v) for k, v in values.items() if float(v) != 0.0}
        for k in faps:
            if k < FIRST_LOW_LEVEL:
                raise WorkbenchError(f"FAP {k} is high-level: give a viseme or expression record")
        frame = self._slider_frame(faps, viseme, expression)  # validates before changing
        if frame is not None:
            self._check_rig()
        self.faps, self.viseme, self.expression = faps, viseme, expression
        self.use_timeline = False
        self.session = self.session.replace(frame=frame)

    def reset_faps(self) -> None:
        """Back to the neutral face (the timeline, if any, stays loaded)."""
        self.set_faps({})

    def shown_faps(self) -> tuple[dict[int, float], VisemeParam | None, ExpressionParam | None]:
        """The FAP values the page's sliders show: the current frame's.

        While the timeline is shown, its current held frame (every FAP the file
        sent so far, at its last value); otherwise the sliders' own values.

        Returns
        -------
        (faps, viseme, expression)
            Low-level values by FAP number (FAPU, AU for rotations; zeros
            dropped) and the FAP 1 / FAP 2 records (``None`` when not set).
        """
        if not self.use_timeline or self.timeline is None:
            return dict(self.faps), self.viseme, self.expression
        frame = self.timeline.frames[self.frame_index]
        faps = {int(k): float(frame.values[k]) for k in np.flatnonzero(frame.mask)
                if k >= FIRST_LOW_LEVEL and frame.values[k] != 0.0}
        return faps, frame.viseme, frame.expression

    @staticmethod
    def _slider_frame(faps, viseme, expression) -> FapFrame | None:
        if not faps and viseme is None and expression is None:
            return None
        return frame_from_values(faps, viseme=viseme, expression=expression)

    # -- timeline ----------------------------------------------------------
    def load_fap(self, name: str, data: bytes) -> Timeline:
        """Read an uploaded ``.fap`` file; the previous timeline stays when it fails.

        Raises
        ------
        ParseError
            The file is malformed (names the uploaded file and the line).
        WorkbenchError
            Empty, too large, or without frames.
        """
        from workbench.animation.fapfile import read_fap
        from workbench.app.modelimport import read_uploaded_file

        name = Path(name or "upload.fap").name
        warned: list[str] = []
        seq = read_uploaded_file(name, data, read_fap, MAX_UPLOAD_BYTES, "upload.fap", warned)
        if not len(seq):
            raise WorkbenchError(f"{name}: the file has no frames")
        fps = seq.header.fps or 25.0
        self.timeline = Timeline(name, float(fps), tuple(iter_held(seq.frames)),
                                 tuple(dict.fromkeys(warned)))
        self.set_frame(0)
        return self.timeline

    def set_frame(self, index: int) -> None:
        """Show frame ``index`` (0-based, clamped) of the timeline."""
        if self.timeline is None:
            raise WorkbenchError("no .fap file loaded")
        self._check_rig()
        n = len(self.timeline.frames)
        self.frame_index = int(min(max(int(index), 0), n - 1))
        self.use_timeline = True
        self.session = self.session.replace(frame=self.timeline.frames[self.frame_index])

    def step(self, delta: int = 1, wrap: bool = False) -> int:
        """Move ``delta`` frames (wrapping at the end when ``wrap``); returns the new index."""
        if self.timeline is None:
            raise WorkbenchError("no .fap file loaded")
        n = len(self.timeline.frames)
        i = self.frame_index + delta
        self.set_frame(i % n if wrap else i)
        return self.frame_index

    # -- plugins -----------------------------------------------------------
    def set_plugin(self, name: str | None, params: Mapping[str, Any] | None = None) -> None:
        """Show plugin ``name`` with ``params`` (``None``: the posed model).

        Parameters are validated at once (PluginParamError names the bad one);
        ``None`` values mean "the plugin's default".
        """
        params = {k: v for k, v in (params or {}).items() if v is not None and v != ""}
        if name:
            plugin = load_plugin(name)
            resolve_params(plugin, params, self.session)
        self.plugin, self.params = name or None, params

    def select(self, fp_id: str) -> None:
        """Select a feature point (the default of the plugins' ``fp`` parameters)."""
        if fp_id not in self.model.feature_points:
            raise WorkbenchError(f"model {self.model.name!r} has no feature point {fp_id}")
        self.session = self.session.replace(selected_fp=fp_id)

    def feature_point_positions(
        self, posed: dict[str, np.ndarray] | None = None
    ) -> tuple[list[str], np.ndarray]:
        """Ids and current (posed) positions of the primary model's feature points
        (``posed``: the vertices by part, when the caller has posed the model already)."""
        model = self.model
        posed = self._pose() if posed is None else posed
        ids = sorted(model.feature_points)
        P = np.empty((len(ids), 3))
        for k, i in enumerate(ids):
            fp = model.feature_points[i]
            P[k] = posed[fp.part][fp.vertex] if fp.part is not None else fp.position
        return ids, P

    def nearest_feature_point(self, point: np.ndarray) -> str:
        """Id of the feature point nearest to ``point`` (model units) on the posed model."""
        ids, P = self.feature_point_positions()
        return ids[int(np.argmin(np.linalg.norm(P - np.asarray(point), axis=1)))]

    def fp_info(self, fp_id: str) -> dict[str, Any]:
        """What the page says about a feature point: group, description, the FAPs moving it."""
        info = mpeg4.feature_point(fp_id)
        moving = [f"{f} {mpeg4.fap(f).name}" for f in info.faps]
        return {"id": fp_id, "group": info.group, "description": info.description,
                "faps": ", ".join(moving) or "none"}

    # -- picture -----------------------------------------------------------
    @property
    def has_textures(self) -> bool:
        """Whether a part of the primary model has a texture image."""
        return any(p.textured for p in self.model.parts.values())

    @property
    def textures_shown(self) -> bool:
        """Whether the posed model is drawn with its texture images (:attr:`textures`, for a
        model that has some)."""
        return self.textures and self.has_textures

    def set_textures(self, on: bool) -> None:
        """Draw the texture images of textured parts (on by default) or the parts' colours."""
        self.textures = bool(on)

    def _draws_in_place(self, plugin: str | None) -> bool:
        key = (id(self.model), plugin is None, self.layer.n_viewports if self.layer else 1,
               self.textures_shown)
        return plugin is None and self._meshes is not None and key == self._view_key

    @property
    def draws_in_place(self) -> bool:
        """Whether :meth:`draw` would only move the points of the current plotter (the posed
        model without a plugin, model and layout unchanged), not build a new one."""
        return self._draws_in_place(None if self.rig_building else self.plugin)

    def draw(self):
        """Bring :attr:`plotter` up to date; returns ``True`` when it is a new plotter.

        The posed model without a plugin only moves the mesh points of the
        existing plotter (cheap, for live sliders and playback); anything else
        builds a new plotter, keeping the camera when model and layout did not
        change.
        """
        # without its rig the model shows at rest and no plugin runs (it would build the rig
        # here, on the page's thread): the page draws again when the rig is ready
        plugin = None if self.rig_building else self.plugin
        textures = self.textures_shown
        if self._draws_in_place(plugin):
            posed = self._pose()
            for name, mesh in self._meshes.items():
                set_part_points(mesh, posed[name])  # a textured part is split at its seams
            self._label_selection(self.plotter, posed)  # it may be another point, or moved
            self.plotter.render()
            return False
        old = self.plotter
        # the page sets the size of the window it shows only when its view element resizes
        # (trame-vtk's client sends a size on change, not for a new render window): a new
        # plotter made at the start-up size would be stretched into the view until then
        size = tuple(old.window_size) if old is not None else self.size
        if plugin is None:
            pl = make_plotter(size)
            self._meshes = add_model(pl, self.model, vertices=self._pose(), textures=textures)
            self._coarse = self._coarse_twins(pl)
            set_view(pl, self.model, "front")
            self.layer = None
        else:
            if self.session.textures != textures:  # plugins draw plain parts textured too
                self.session = self.session.replace(textures=textures)
            layer = run_plugin(load_plugin(plugin), self.session, **self.params)
            if (old is not None and self.layer is not None and self.model_spec == self._view_spec
                    and self._view_key == (id(self.model), False, layer.n_viewports, textures)):
                redraw_layer(old, layer)  # the same model and layout: the window is kept
                self.layer = layer
                return False
            pl = layer_plotter(layer, self.session.models, size, "front")
            self._meshes = None
            self._coarse = CoarseView([])
            self.layer = layer
        # no multisampling: most of an offscreen frame's cost on Mesa (docs/web.md)
        pl.render_window.SetMultiSamples(0)
        key = (id(self.model), self.layer is None, self.layer.n_viewports if self.layer else 1,
               textures)
        # the same model, or an edit of it (a moved point, a clean-up): keep the camera
        if old is not None and self.model_spec == self._view_spec:
            pl.camera_position = old.camera_position  # keep what the user turned to
            pl.camera.view_angle = old.camera.view_angle
            pl.reset_camera_clipping_range()
        if self.layer is None:
            self._label_actors, self._label_fp = [], None  # those were the old plotter's
            self._label_selection(pl)
        self._view_key = key
        self._view_spec = self.model_spec
        self.plotter = pl
        if old is not None:
            old.close()
        return True

    def _coarse_twins(self, pl) -> CoarseView:
        """The coarse twins of the model's big meshes in ``pl`` (:mod:`workbench.view.lod`)."""
        parts = self.model.parts
        return add_coarse_twins(pl, self._meshes, {
            name: part_coarse_triangles(parts[name], mesh, part_points(mesh, parts[name].vertices))
            for name, mesh in self._meshes.items()})

    def drawn_coarse(self, on: bool = True):
        """A context within which the posed model's big meshes are drawn by their coarse
        twins (``on``; the interactive pictures, :meth:`SceneView.make_picture`); a plugin's
        layer is drawn as it is."""
        return self._coarse.drawn_coarse(on and self.layer is None and self._meshes is not None)

    def _label_selection(self, pl, posed: dict[str, np.ndarray] | None = None) -> None:
        """Mark the selected feature point where the posed face has it.

        The same point as before is moved in place (the mark's datasets get the new
        position): making the mark's actors again took longer than posing the face, on
        every slider step. Another point replaces the mark. ``posed``: the pose, when the
        caller has it (posing is most of a playback frame's time outside the render).
        """
        fp = self.session.selected_fp
        if fp and fp == self._label_fp and fp in self.model.feature_points:
            ids, P = self.feature_point_positions(posed)
            if _move_mark(pl, self._label_actors, P[ids.index(fp)]):
                return
        before = set(pl.renderer.actors)
        for name in self._label_actors:
            pl.remove_actor(name, render=False)
        self._label_actors, self._label_fp = [], None
        if not fp or fp not in self.model.feature_points:
            return
        ids, P = self.feature_point_positions(posed)
        add_feature_point_labels(pl, _PosedPoints(dict(zip(ids, P, strict=True))), [fp])
        self._label_actors = [a for a in pl.renderer.actors if a not in before]
        self._label_fp = fp

    def pick(self, x: float, y: float) -> str | None:
        """Select the feature point nearest to the surface under pixel (x, y).

        ``x``, ``y`` are pixels from the lower left of the render window. In
        a layer with several viewports (``compare-models``) a click in
        viewport ``k`` selects the point of ``session.models[k]`` nearest to
        the surface there (:meth:`_nearest_in_viewport`). Returns the selected
        id, or ``None`` when no surface is under the pixel.
        """
        point = self.pick_point(x, y)
        if point is None:
            return self._nearest_in_viewport(x, y)
        if not self.model.feature_points:
            return None
        fp = self.nearest_feature_point(point)
        self.select(fp)
        return fp

    def _nearest_in_viewport(self, x: float, y: float) -> str | None:
        """Select the feature point of viewport k's model (k >= 1) nearest to the surface
        under pixel (x, y), as that viewport shows it; ``None`` off any surface.

        A plugin may draw model k posed, moved and scaled (compare-models aligns the
        second model with the first): the shown skin is the layer mesh of viewport k
        with as many points as model k's skin, so skin-bound points are at their
        vertex there and the others follow the similarity from the neutral skin to it.
        """
        import vtk

        from workbench.geometry.cage import fit_similarity

        if self.layer is None or self.plotter is None:
            return None
        for k, renderer in enumerate(self.plotter.renderers):
            if not (0 < k < len(self.session.models) and renderer.IsInViewport(int(x), int(y))):
                continue
            picker = vtk.vtkCellPicker()
            picker.SetTolerance(0.0005)
            if not picker.Pick(x, y, 0, renderer):
                return None
            model = self.session.models[k]
            ids = sorted(model.feature_points)
            P = np.array([model.position(i) for i in ids]).reshape(-1, 3)
            skin = model.skin
            shown = next((np.asarray(lm.dataset.points) for lm in self.layer.meshes
                          if lm.viewport == k and lm.dataset.n_points == len(skin.vertices)),
                         None)
            if shown is not None:
                P = fit_similarity(skin.vertices, shown).apply(P)
                for n, i in enumerate(ids):
                    fp = model.feature_points[i]
                    if fp.part == skin.name:
                        P[n] = shown[fp.vertex]
            dist = np.linalg.norm(P - np.array(picker.GetPickPosition()), axis=1)
            fp_id = ids[int(np.argmin(dist))]
            if fp_id not in self.model.feature_points:
                raise WorkbenchError(f"feature point {fp_id} of {model.name!r} (clicked) is not "
                                     f"on the primary model {self.model.name!r}")
            self.select(fp_id)
            return fp_id
        return None

    def set_camera(self, view: str = "front") -> None:
        """Put the camera at a named view (:data:`workbench.view.render.VIEWS`) of the primary
        model, every viewport of a layer alike; ``front`` is the reset."""
        if self.plotter is None:
            self.draw()
        for k in range(len(self.plotter.renderers)):
            self.plotter.subplot(*self.plotter.renderers.index_to_loc(k))
            set_view(self.plotter, self.model, view)
        self.plotter.subplot(0, 0)

    def screenshot(self, path: str | Path) -> Path:
        """Save the current picture as PNG (atomically)."""
        if self.plotter is None:
            self.draw()
        self.plotter.render()
        return write_png(snapshot(self.plotter), path)

    def add_model(self, name: str, model) -> str:
        """Offer an in-memory model (e.g. one calibrated from photos) in the model lists.

        Returns the name it goes by (``name``, numbered when taken); choosing it
        with :meth:`load_model` makes it the primary model.
        """
        spec, k = name, 1
        while spec in self._models or spec in {d.name for d in list_datasets()}:
            k += 1
            spec = f"{name} ({k})"
        self._models[spec] = model
        return spec

    def close(self) -> None:
        if self.plotter is not None:
            self.plotter.close()
            self.plotter = None
        if self._uploads is not None:
            import shutil

            shutil.rmtree(self._uploads, ignore_errors=True)
            self._uploads = None
