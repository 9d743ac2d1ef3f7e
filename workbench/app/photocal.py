"""Calibration from two photos in the web page: the state and logic, without the web.

The page's *Calibrate from photos* panel (:mod:`workbench.app.photo_panel`) is
a thin adapter over one :class:`PhotoCalibration`: a front and a side photo
(PNG or JPEG uploads), each with its 2D feature points in pixels
(:class:`workbench.prepare.photos.PhotoPoints`), which come from an uploaded sidecar
or, without one, from the current model projected with a default camera
(:func:`default_camera`). The user drags the points; :meth:`~PhotoCalibration.targets`
and :func:`run_calibration` call :func:`workbench.prepare.photos.targets_from_photos`
and :func:`workbench.prepare.calibrate.calibrate` exactly as ``facewb calibrate
--front --side`` does; :meth:`~PhotoCalibration.save` writes the calibrated
model (:func:`workbench.io.save_model`), the two photos, their sidecars and
the report.

Pixel coordinates follow :mod:`workbench.prepare.photos`: ``u`` to the right, ``v``
downwards, from the image's top left corner; model units are the model's.

A method that fails (an image that is not a PNG or JPEG, a malformed sidecar,
a point that is not on the photo) raises
:class:`~workbench.errors.WorkbenchError` naming the upload and leaves the
state as it was.
"""

from __future__ import annotations

import io
import json
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import WorkbenchError
from workbench.model import FaceModel, fp_sort_key
from workbench.prepare.photos import (
    VIEWS,
    OrthoCamera,
    PhotoPoints,
    PhotoReport,
    fit_camera,
    read_photo_points,
    targets_from_photos,
    write_photo_points,
)

#: Largest photo or sidecar upload accepted (bytes).
MAX_UPLOAD_BYTES = 30_000_000
#: Image formats accepted (Pillow's names) and the file extension each is saved with.
IMAGE_FORMATS = {"PNG": "png", "JPEG": "jpg"}
#: Fraction of the image the model's projected bounding box fills with the default camera.
DEFAULT_FILL = 0.8
#: Unit vector from the face towards the camera of each view (see workbench.prepare.photos).
VIEW_DIRECTIONS = {"front": np.array([0.0, 0.0, 1.0]), "side": np.array([1.0, 0.0, 0.0])}
#: Part roles whose outline is drawn over the photos (the interior ones are hidden).
OUTLINE_ROLES = ("skin", "eyeball_l", "eyeball_r")
#: Points easy to click on a photo, from which :meth:`PhotoCalibration.fit_to_landmarks`
#: places the others: front, the eye corners, nose tip, mouth corners and chin; side (the
#: face's left), the eye corner, nostril, mouth corner and ear (the points facing that way).
LANDMARKS = {"front": ("3.7", "3.12", "9.3", "8.3", "8.4", "2.10"),
             "side": ("3.7", "9.1", "8.3", "10.9")}

Progress = Callable[[float, str], None]


def _check_view(view: str) -> None:
    if view not in VIEWS:
        raise WorkbenchError(f"a photo is a front or a side view, not {view!r}")


def read_image(name: str, data: bytes) -> tuple[str, tuple[int, int]]:
    """Check an uploaded photo and return its format and size.

    Parameters
    ----------
    name
        The uploaded file's name (for messages).
    data
        The file's bytes.

    Returns
    -------
    (format, (width, height))
        ``"PNG"`` or ``"JPEG"``; size in pixels.

    Raises
    ------
    WorkbenchError
        Empty, too large, not decodable, or another image format.
    """
    from PIL import Image, UnidentifiedImageError

    if not data:
        raise WorkbenchError(f"{name}: the uploaded photo is empty")
    if len(data) > MAX_UPLOAD_BYTES:
        raise WorkbenchError(f"{name}: larger than {MAX_UPLOAD_BYTES} bytes")
    try:
        with Image.open(io.BytesIO(data)) as img:
            fmt, size = img.format, img.size
            img.load()  # decodes the whole image: a truncated file fails here
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise WorkbenchError(f"{name}: not a readable PNG or JPEG image ({exc})") from None
    if fmt not in IMAGE_FORMATS:
        raise WorkbenchError(f"{name}: a {fmt} image; photos must be PNG or JPEG")
    if min(size) < 2:
        raise WorkbenchError(f"{name}: the image is {size[0]}x{size[1]} pixels")
    return fmt, (int(size[0]), int(size[1]))


def default_camera(
    model: FaceModel, view: str, size: tuple[int, int], fill: float = DEFAULT_FILL
) -> OrthoCamera:
    """The camera that fits the model's bounding box to an image, centred.

    Orthographic as :mod:`workbench.prepare.photos` assumes: the front view sees x
    (right) and y (up), the side view -z (right) and y. The projected box
    fills ``fill`` of the image in its limiting direction.

    Parameters
    ----------
    model
        The model (its bounding box, model units).
    view
        ``"front"`` or ``"side"``.
    size
        (width, height) of the image in pixels.
    fill
        Fraction of the image the box fills (0 < fill <= 1).

    Returns
    -------
    OrthoCamera
        Scale in pixels per model unit.
    """
    _check_view(view)
    lo, hi = model.bounds
    h_axis = 0 if view == "front" else 2
    extent_h = max(float(hi[h_axis] - lo[h_axis]), 1e-12)
    extent_v = max(float(hi[1] - lo[1]), 1e-12)
    w, h = size
    s = fill * min(w / extent_h, h / extent_v)
    centre = (lo + hi) / 2
    hc = centre[0] if view == "front" else -centre[2]
    return OrthoCamera(view, float(s), w / 2 - s * float(hc), h / 2 + s * float(centre[1]))


def facing_points(model: FaceModel, view: str) -> list[str]:
    """The model's feature points a camera of ``view`` sees, in the standard's order."""
    from workbench.view.render import facing_feature_points

    _check_view(view)
    lo, hi = model.bounds
    eye = (lo + hi) / 2 + VIEW_DIRECTIONS[view] * 10.0 * model.size
    return sorted(facing_feature_points(model, eye), key=fp_sort_key)


def default_points(model: FaceModel, view: str, size: tuple[int, int]) -> dict[str, tuple]:
    """Starting 2D points of a photo without a sidecar: the model's facing points
    projected with :func:`default_camera` (pixels)."""
    cam = default_camera(model, view, size)
    ids = facing_points(model, view)
    uv = cam.project(np.array([model.position(i) for i in ids]).reshape(-1, 3))
    return {i: (float(u), float(v)) for i, (u, v) in zip(ids, uv, strict=True)}


def silhouette_edges(vertices: np.ndarray, faces: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Edges of a triangle mesh that outline it seen from ``direction``.

    An edge is on the outline when it borders a face turned towards the
    viewer and one turned away (the silhouette of an orthographic view along
    ``-direction``), or when it has a single face (the mesh's boundary: neck,
    eye and mouth openings).

    Parameters
    ----------
    vertices
        (n, 3) positions, model units.
    faces
        (m, 3) int triangles.
    direction
        (3,) vector from the mesh towards the viewer.

    Returns
    -------
    numpy.ndarray
        (k, 2) int64 vertex pairs ``(i, j)``, ``i < j``.
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if not len(F):
        return np.zeros((0, 2), np.int64)
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    front = (n @ np.asarray(direction, dtype=np.float64)) > 0
    half = np.sort(F[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    face_of = np.repeat(np.arange(len(F)), 3)
    E, inv = np.unique(half, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    count = np.bincount(inv, minlength=len(E))
    n_front = np.bincount(inv, weights=front[face_of].astype(np.float64), minlength=len(E))
    keep = (count == 1) | ((n_front > 0) & (n_front < count))
    return E[keep]


def outline_path(model: FaceModel, camera: OrthoCamera,
                 vertices: Mapping[str, np.ndarray] | None = None) -> str:
    """SVG path data (``"M u v L u v ..."``, pixels) of the model's outline in a photo.

    The silhouette and boundary edges (:func:`silhouette_edges`) of the skin
    and the eyeballs, projected with ``camera``; ``vertices`` optionally
    replaces the parts' positions (model units).
    """
    segs = []
    for part in model.parts.values():
        if part.role not in OUTLINE_ROLES:
            continue
        V = part.vertices if vertices is None else np.asarray(vertices[part.name])
        E = silhouette_edges(V, part.faces, VIEW_DIRECTIONS[camera.view])
        if len(E):
            segs.append(camera.project(V[E.reshape(-1)]).reshape(-1, 4))
    if not segs:
        return ""
    S = np.vstack(segs)
    return " ".join(f"M{a:.1f} {b:.1f}L{c:.1f} {d:.1f}" for a, b, c, d in S)


def check_output_dir(path: str | Path) -> Path:
    """The directory files are saved into, checked before anything is written.

    Parameters
    ----------
    path
        A directory on the server; ``~`` is expanded, a relative path is
        taken from the working directory.

    Returns
    -------
    Path
        The absolute directory.

    Raises
    ------
    WorkbenchError
        Empty, missing, not a directory, or not writable (tried by creating
        and removing a temporary file there, which also tells for root and
        for read-only file systems).
    """
    text = str(path).strip()
    if not text:
        raise WorkbenchError("give the directory to save into")
    d = Path(text).expanduser().absolute()
    if not d.exists():
        raise WorkbenchError(f"{d}: no such directory (create it first)")
    if not d.is_dir():
        raise WorkbenchError(f"{d}: not a directory")
    try:
        with tempfile.TemporaryFile(dir=d):
            pass
    except OSError as exc:
        raise WorkbenchError(f"{d}: cannot write there ({exc.strerror or exc})") from None
    return d


@dataclass
class Photo:
    """One loaded photo: the image as uploaded and its 2D feature points (pixels).

    ``camera`` is the sidecar's camera when it gave one (else the camera is
    fitted to the prior model when calibrating); ``sidecar`` the sidecar's
    file name, ``None`` when the points started from the model.
    """

    view: str
    name: str
    data: bytes
    format: str
    size: tuple[int, int]
    points: dict[str, tuple[float, float]]
    camera: OrthoCamera | None = None
    sidecar: str | None = None
    #: ids the user placed (dragged or added) since the points were loaded or reset
    placed: set[str] = field(default_factory=set)

    @property
    def extension(self) -> str:
        return IMAGE_FORMATS[self.format]

    def photo_points(self, image: str | None = None) -> PhotoPoints:
        """The points as :func:`workbench.prepare.photos.targets_from_photos` takes them."""
        return PhotoPoints(self.view, self.size, dict(self.points), self.camera,
                           image if image is not None else self.name)


@dataclass(frozen=True)
class CalibrationResult:
    """A calibration from two photos: the prior, the calibrated model and both reports."""

    prior: FaceModel
    model: FaceModel
    report: Any  # workbench.prepare.calibrate.CalibrationReport
    photo_report: PhotoReport
    targets: Mapping[str, np.ndarray]
    photos: Mapping[str, PhotoPoints] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The report's key figures for the page (model units, and relative to the face size)."""
        rep, prep = self.report, self.photo_report
        size = rep.face_size
        worst = max(rep.residuals, key=rep.residuals.get) if rep.residuals else None
        ydis = dict(prep.y_disagreement)
        y_worst = max(ydis, key=ydis.get) if ydis else None
        sources: dict[str, int] = {}
        for s in prep.source.values():
            kind = s.split(" ")[0] if "mirror" in s else s  # "front+mirror 3.7": "front+mirror"
            sources[kind] = sources.get(kind, 0) + 1
        return {
            "units": self.prior.units,
            "targets": len(self.targets),
            "points": len(rep.residuals),
            "max_residual": float(rep.residuals[worst]) if worst else 0.0,
            "max_relative_residual": float(rep.max_relative_residual),
            "worst_point": worst,
            "flipped_faces": int(rep.flipped_faces),
            "degenerate_faces": int(rep.degenerate_faces),
            "self_intersections": int(rep.self_intersections),
            "flipped_near": ", ".join(f"{k} ({v})" for k, v in rep.flipped_near.items()),
            "order_inversions": [str(x) for x in rep.order_inversions],
            "max_y_disagreement": float(ydis[y_worst]) if y_worst else 0.0,
            "max_relative_y_disagreement": float(ydis[y_worst]) / size if y_worst else 0.0,
            "y_worst_point": y_worst,
            "sources": sources,
            "similarity_scale": float(rep.similarity.scale),
            "face_size": float(size),
        }


def run_calibration(
    front: PhotoPoints,
    side: PhotoPoints,
    model: FaceModel,
    progress: Progress | None = None,
    **options: Any,
) -> CalibrationResult:
    """Targets from the two photos, then the model calibrated onto them.

    The same two calls as ``facewb calibrate MODEL --front --side``; meant to
    run in a worker thread (it touches no page state). ``progress(fraction,
    text)`` is called before each step; ``options`` go to
    :func:`workbench.prepare.calibrate.calibrate`.
    """
    from workbench.prepare.calibrate import calibrate

    def tell(fraction: float, text: str) -> None:
        if progress is not None:
            progress(fraction, text)

    tell(0.05, "3D targets from the two photos")
    targets, prep = targets_from_photos(front, side, model)
    tell(0.2, f"calibrating {model.name} onto {len(targets)} targets (Sibson DFFD)")
    out, report = calibrate(model, targets, **options)
    tell(1.0, "done")
    return CalibrationResult(model, out, report, prep, targets, {"front": front, "side": side})


class PhotoCalibration:
    """The photo panel's state: the two photos with their points, and the last calibration."""

    def __init__(self) -> None:
        self.photos: dict[str, Photo] = {}
        self.result: CalibrationResult | None = None
        #: True when the points changed after :attr:`result` was computed.
        self.stale = False

    # -- loading -------------------------------------------------------------
    def load_photo(self, view: str, name: str, data: bytes, model: FaceModel,
                   sidecar: tuple[str, bytes] | None = None) -> Photo:
        """Load a photo (PNG or JPEG) for ``view``, with an optional sidecar ``(name, bytes)``.

        Without a sidecar the points start as the model's facing feature
        points projected with :func:`default_camera`.
        """
        _check_view(view)
        name = Path(name or f"{view}.png").name
        fmt, size = read_image(name, data)
        photo = Photo(view, name, bytes(data), fmt, size, default_points(model, view, size))
        if sidecar is not None:
            photo = self._with_sidecar(photo, *sidecar)
        self.photos[view] = photo
        self._changed()
        return photo

    def load_sidecar(self, view: str, name: str, data: bytes) -> Photo:
        """Replace the points of the loaded ``view`` photo by a sidecar's (JSON bytes)."""
        _check_view(view)
        photo = self.photos.get(view)
        if photo is None:
            raise WorkbenchError(f"{Path(name).name}: load the {view} photo before its points")
        self.photos[view] = self._with_sidecar(photo, name, data)
        self._changed()
        return self.photos[view]

    @staticmethod
    def _with_sidecar(photo: Photo, name: str, data: bytes) -> Photo:
        from workbench.app.modelimport import read_uploaded_file

        name = Path(name or f"{photo.view}.json").name
        pp = read_uploaded_file(name, data, read_photo_points, MAX_UPLOAD_BYTES,
                                f"{photo.view}.json")
        if pp.view != photo.view:
            raise WorkbenchError(
                f"{name}: the points of a {pp.view} photo, loaded for the {photo.view} photo")
        if tuple(pp.size) != tuple(photo.size):
            raise WorkbenchError(
                f"{name}: points for a {pp.size[0]}x{pp.size[1]} image, but {photo.name} is "
                f"{photo.size[0]}x{photo.size[1]} pixels")
        return Photo(photo.view, photo.name, photo.data, photo.format, photo.size,
                     dict(pp.points), pp.camera, name)

    def reset_points(self, view: str, model: FaceModel) -> Photo:
        """Back to the model's projected points (the sidecar, if any, is dropped)."""
        photo = self._photo(view)
        self.photos[view] = Photo(view, photo.name, photo.data, photo.format, photo.size,
                                  default_points(model, view, photo.size))
        self._changed()
        return self.photos[view]

    def _photo(self, view: str) -> Photo:
        _check_view(view)
        if view not in self.photos:
            raise WorkbenchError(f"no {view} photo loaded")
        return self.photos[view]

    def _changed(self) -> None:
        if self.result is not None:
            self.stale = True

    # -- editing -------------------------------------------------------------
    def move_point(self, view: str, fp_id: str, u: float, v: float) -> tuple[float, float]:
        """Move a point of a photo to pixel ``(u, v)``, kept inside the image; returns it."""
        photo = self._photo(view)
        if fp_id not in photo.points:
            raise WorkbenchError(f"the {view} photo has no point {fp_id}")
        new = self._pixel(photo, fp_id, u, v)
        photo.points[fp_id] = new
        photo.placed.add(fp_id)
        self._changed()
        return new

    def add_point(self, view: str, fp_id: str, u: float, v: float,
                  model: FaceModel) -> tuple[float, float]:
        """Add feature point ``fp_id`` of ``model`` to a photo at pixel ``(u, v)`` (kept inside
        the image); returns it. The photo must not have the point yet (drag it instead)."""
        photo = self._photo(view)
        if fp_id not in model.feature_points:
            raise WorkbenchError(f"{model.name} has no feature point {fp_id!r} to add")
        if fp_id in photo.points:
            raise WorkbenchError(f"the {view} photo has point {fp_id} already: drag it")
        uv = self._pixel(photo, fp_id, u, v)
        photo.points[fp_id] = uv
        photo.placed.add(fp_id)
        self._changed()
        return uv

    def fit_to_landmarks(self, view: str, model: FaceModel) -> list[str]:
        """Move the points the user did not place to where the placed ones put them.

        A scaled orthographic camera is fitted to the placed points
        (:func:`workbench.prepare.photos.fit_camera`: the model's 3D points onto
        the clicked pixels), and every other point of the photo the model has is
        set to its projection, clamped to the image. So a photo without a point
        file starts from a few landmarks (:data:`LANDMARKS`: eye corners, nose
        tip, mouth corners, chin) and the user refines the rest. Returns the ids
        moved.

        Raises
        ------
        WorkbenchError
            Fewer than two placed points the model has, or a fit that mirrors.
        """
        photo = self._photo(view)
        ids = sorted(i for i in photo.placed if i in photo.points and i in model.feature_points)
        if len(ids) < 2:
            raise WorkbenchError(f"{view} photo: drag at least two points onto the photo "
                                 f"first (e.g. {', '.join(LANDMARKS[view])})")
        cam = fit_camera(view, np.array([photo.points[i] for i in ids]),
                         np.array([model.position(i) for i in ids]))
        others = [i for i in photo.points if i not in photo.placed and i in model.feature_points]
        if others:
            uv = cam.project(np.array([model.position(i) for i in others]))
            for i, (u, v) in zip(others, uv, strict=True):
                photo.points[i] = self._pixel(photo, i, u, v)
        self._changed()
        return others

    def delete_point(self, view: str, fp_id: str) -> None:
        """Remove point ``fp_id`` from a photo (its target then comes from the other view,
        a mirror partner or the prior, or it has none)."""
        photo = self._photo(view)
        if fp_id not in photo.points:
            raise WorkbenchError(f"the {view} photo has no point {fp_id}")
        del photo.points[fp_id]
        photo.placed.discard(fp_id)
        self._changed()

    @staticmethod
    def _pixel(photo: Photo, fp_id: str, u: float, v: float) -> tuple[float, float]:
        """``(u, v)`` as finite floats clamped to the image (pixels)."""
        try:
            uv = np.array([float(u), float(v)])
        except (TypeError, ValueError):
            raise WorkbenchError(f"point {fp_id}: pixel coordinates must be numbers") from None
        if not np.isfinite(uv).all():
            raise WorkbenchError(f"point {fp_id}: pixel coordinates must be finite")
        w, h = photo.size
        return float(np.clip(uv[0], 0.0, w)), float(np.clip(uv[1], 0.0, h))

    # -- calibration ---------------------------------------------------------
    def snapshot(self) -> tuple[PhotoPoints, PhotoPoints]:
        """The two photos' points as they are now (front, side); both must be loaded."""
        missing = [v for v in VIEWS if v not in self.photos]
        if missing:
            raise WorkbenchError(f"load the {' and the '.join(missing)} photo first")
        return self.photos["front"].photo_points(), self.photos["side"].photo_points()

    def targets(self, model: FaceModel) -> tuple[dict[str, np.ndarray], PhotoReport]:
        """3D targets (model units) the current points give for ``model`` as the prior."""
        return targets_from_photos(*self.snapshot(), model)

    def set_result(self, result: CalibrationResult) -> None:
        """Keep a calibration computed from :meth:`snapshot` (by :func:`run_calibration`)."""
        self.result = result
        self.stale = any(self.photos[v].photo_points() != result.photos.get(v)
                         for v in VIEWS if v in self.photos)

    def calibrate(self, model: FaceModel, progress: Progress | None = None) -> CalibrationResult:
        """Calibrate ``model`` from the current points (in the calling thread)."""
        result = run_calibration(*self.snapshot(), model, progress)
        self.set_result(result)
        return result

    # -- the page's picture of a photo ----------------------------------------
    def overlay_camera(self, view: str, model: FaceModel) -> tuple[OrthoCamera, str]:
        """The camera the model's outline is drawn with, and where it comes from.

        The sidecar's camera when it has one; else the least-squares camera of
        the points against the model's feature points
        (:func:`workbench.prepare.photos.fit_camera`), so the drawing shows the misfit
        that remains after the best scale and offset; the default camera when
        fewer than two points are on the model.
        """
        photo = self._photo(view)
        if photo.camera is not None:
            return photo.camera, "sidecar"
        ids = [i for i in photo.points if i in model.feature_points]
        if len(ids) >= 2:
            try:
                X = np.array([model.position(i) for i in ids])
                return fit_camera(view, photo.photo_points().uv(ids), X), "fitted"
            except WorkbenchError:
                pass  # e.g. points dragged into a mirror image: fall back to the default
        return default_camera(model, view, photo.size), "default"

    def overlay(self, view: str, model: FaceModel) -> dict[str, Any]:
        """What the page draws over a photo (JSON-able; pixels).

        ``points``: the 2D points ``{id, u, v}``; ``model``: the model's
        feature points projected with :meth:`overlay_camera`; ``misfit``: SVG
        path from each projected model point to its 2D point; ``outline``:
        the model's outline (:func:`outline_path`); ``calibrated``: the
        calibrated model's outline with the camera the calibration used
        (empty before a calibration); ``max_misfit``: the longest misfit in
        pixels; ``addable``: the model's feature points the photo lacks.
        """
        photo = self._photo(view)
        cam, how = self.overlay_camera(view, model)
        ids = sorted(photo.points, key=fp_sort_key)
        pts = [{"id": i, "u": round(photo.points[i][0], 2), "v": round(photo.points[i][1], 2)}
               for i in ids]
        on_model = [i for i in ids if i in model.feature_points]
        proj = cam.project(np.array([model.position(i) for i in on_model]).reshape(-1, 3))
        uv = photo.photo_points().uv(on_model)
        misfit = " ".join(f"M{a:.1f} {b:.1f}L{c:.1f} {d:.1f}"
                          for (a, b), (c, d) in zip(proj, uv, strict=True))
        dist = np.linalg.norm(proj - uv, axis=1) if len(on_model) else np.zeros(0)
        calibrated = ""
        if self.result is not None and view in self.result.photo_report.cameras:
            calibrated = outline_path(self.result.model, self.result.photo_report.cameras[view])
        w, h = photo.size
        return {
            "view": view, "name": photo.name, "sidecar": photo.sidecar or "",
            "w": w, "h": h, "r": round(max(w, h) / 110, 2),
            "points": pts,
            "model": [{"id": i, "u": round(float(a), 2), "v": round(float(b), 2)}
                      for i, (a, b) in zip(on_model, proj, strict=True)],
            "misfit": misfit,
            "max_misfit": round(float(dist.max()), 2) if len(dist) else 0.0,
            "outline": outline_path(model, cam),
            "calibrated": calibrated,
            "camera": how,
            "addable": sorted((i for i in model.feature_points if i not in photo.points),
                              key=fp_sort_key),
        }

    # -- output --------------------------------------------------------------
    def check_saveable(self) -> None:
        """Raise :class:`WorkbenchError` unless there is a calibration of the current points."""
        if self.result is None:
            raise WorkbenchError("nothing to save: calibrate first")
        if self.stale:
            raise WorkbenchError("the points changed since the last calibration: calibrate again")

    def save(self, directory: str | Path, stem: str | None = None) -> list[Path]:
        """Write the calibrated model, the photos, their sidecars and the report.

        Files (each atomically): ``STEM.wrl`` and ``STEM.fp.json``
        (:func:`workbench.io.save_model`), ``STEM-front.EXT`` /
        ``STEM-side.EXT`` (the photos as uploaded), ``STEM-front.json`` /
        ``STEM-side.json`` (their sidecars, naming the photo) and
        ``STEM-report.json`` (the calibration and photo reports, as
        ``facewb calibrate --report`` writes them). ``STEM`` defaults to
        ``<prior name>-photocal``.

        Raises
        ------
        WorkbenchError
            No calibration yet, the points changed since it, or ``directory``
            is not a writable directory (:func:`check_output_dir`; nothing is
            written then).
        """
        from workbench.io import save_model

        self.check_saveable()
        res = self.result
        stem = stem or f"{res.prior.name}-photocal"
        directory = check_output_dir(directory)
        written = save_model(res.model, directory / f"{stem}.wrl")
        for view in VIEWS:
            photo = self.photos[view]
            image = directory / f"{stem}-{view}.{photo.extension}"
            with atomic_write(image, "wb", encoding=None) as fh:
                fh.write(photo.data)
            sidecar = write_photo_points(photo.photo_points(image.name),
                                         directory / f"{stem}-{view}.json")
            written += [image, sidecar]
        report = directory / f"{stem}-report.json"
        doc = {"model": res.prior.name, "targets": f"photos {self.photos['front'].name} + "
               f"{self.photos['side'].name}", **res.report.as_dict(),
               "photos": res.photo_report.as_dict()}
        with atomic_write(report) as fh:
            json.dump(doc, fh, indent=2)
        written.append(report)
        return written
