"""Calibration targets from two photos: a front view and a side view.

Each photo comes with a JSON sidecar of 2D feature-point positions in pixels
(picked by hand in the web workbench, or written with the test photos by
``render_photo`` in ``tests/photoshoot.py``)::

    {
      "format": "facewb-photo-points", "version": 1,
      "view": "front",                      # or "side"
      "image": "front.png",                 # optional, relative to the JSON file
      "size": [800, 800],                   # image width, height in pixels
      "camera": {"scale": 3.2, "u0": 400.0, "v0": 380.0},   # optional
      "points": {"2.1": [401.5, 702.25], "9.3": [400.0, 455.0], ...}
    }

Camera model: orthographic with a scale, one per image (a "scaled
orthographic" camera; the photos are assumed taken from far away, straight on).
Pixel ``u`` grows to the right, ``v`` downwards; ``scale`` is pixels per
model unit.

- front (camera on +z looking at the face): ``u = u0 + s x``, ``v = v0 - s y``
- side (camera on +x, the face's left, looking along -x):
  ``u = u0 - s z``, ``v = v0 - s y``

So the front view gives x and y, the side view z and y. When a sidecar has no
``camera``, it is fitted (least squares) to the prior model's feature points;
the side camera's vertical scale and offset are fitted so that its y values
agree with the front view's, and the remaining disagreement between the two y
values of each point is reported. A point only the front view sees gets its z
from its mirror partner in the side view (faces are nearly symmetric), else
from the prior model; points neither view gives are derived from the
standard's location constraints, then taken from the prior.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from workbench.atomic import atomic_write
from workbench.errors import ParseError, WorkbenchError
from workbench.io.text import read_bytes
from workbench.model import FaceModel, fp_sort_key

FORMAT = "facewb-photo-points"
VERSION = 1
VIEWS = ("front", "side")


@dataclass(frozen=True)
class OrthoCamera:
    """A scaled orthographic camera of one photo (see the module docstring)."""

    view: str
    scale: float
    u0: float
    v0: float

    def project(self, X: np.ndarray) -> np.ndarray:
        """(n, 3) model units -> (n, 2) pixels."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        h = X[:, 0] if self.view == "front" else -X[:, 2]
        return np.column_stack([self.u0 + self.scale * h, self.v0 - self.scale * X[:, 1]])

    def horizontal(self, uv: np.ndarray) -> np.ndarray:
        """The model coordinate the image's u axis measures: x (front) or z (side)."""
        h = (np.asarray(uv)[:, 0] - self.u0) / self.scale
        return h if self.view == "front" else -h

    def vertical(self, uv: np.ndarray) -> np.ndarray:
        """Model y from pixel v."""
        return (self.v0 - np.asarray(uv)[:, 1]) / self.scale

    def as_dict(self) -> dict[str, float]:
        return {"scale": self.scale, "u0": self.u0, "v0": self.v0}


@dataclass(frozen=True)
class PhotoPoints:
    """One photo's 2D feature points (pixels), view, size and optional camera."""

    view: str
    size: tuple[int, int]
    points: Mapping[str, tuple[float, float]]
    camera: OrthoCamera | None = None
    image: str | None = None

    def uv(self, ids: list[str]) -> np.ndarray:
        return np.array([self.points[i] for i in ids], dtype=np.float64).reshape(-1, 2)


def read_photo_points(path: str | Path) -> PhotoPoints:
    """Read a photo sidecar; errors name the file and what is wrong."""
    from workbench.mpeg4 import is_feature_point_id

    path = Path(path)
    try:
        doc = json.loads(read_bytes(path).decode("utf-8"))
    except json.JSONDecodeError as exc:
        raise ParseError(path, exc.lineno, "valid JSON", exc.msg) from None
    except UnicodeDecodeError as exc:
        raise ParseError(path, None, "UTF-8 JSON", f"byte 0x{exc.object[exc.start]:02x}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ParseError(path, None, f'a JSON object with "format": "{FORMAT}"')
    if doc.get("version") != VERSION:
        raise ParseError(path, None, f"version {VERSION}", str(doc.get("version")))
    view = doc.get("view")
    if view not in VIEWS:
        raise ParseError(path, None, '"view": "front" or "side"', str(view))
    size = doc.get("size")
    if not (isinstance(size, list) and len(size) == 2 and all(isinstance(v, int) for v in size)):
        raise ParseError(path, None, '"size": [width, height] in pixels', str(size))
    pts = doc.get("points")
    if not isinstance(pts, dict) or not pts:
        raise ParseError(path, None, '"points": {id: [u, v], ...} with at least one point')
    points = {}
    for k, v in pts.items():
        if not is_feature_point_id(k):
            raise ParseError(path, None, "MPEG-4 feature-point ids as keys of points", k)
        ok = isinstance(v, list) and len(v) == 2 and all(isinstance(c, int | float) for c in v)
        if not ok or not np.isfinite(v).all():
            raise ParseError(path, None, f"two finite pixel coordinates for point {k}", str(v))
        points[k] = (float(v[0]), float(v[1]))
    cam = None
    if doc.get("camera") is not None:
        c = doc["camera"]
        try:
            cam = OrthoCamera(view, float(c["scale"]), float(c["u0"]), float(c["v0"]))
        except (KeyError, TypeError, ValueError):
            raise ParseError(path, None, '"camera": {"scale", "u0", "v0"} numbers') from None
        if not cam.scale > 0:
            raise ParseError(path, None, "a positive camera scale", str(cam.scale))
    return PhotoPoints(view, (size[0], size[1]), points, cam, doc.get("image"))


def write_photo_points(photo: PhotoPoints, path: str | Path) -> Path:
    """Write a photo sidecar atomically (points in standard order)."""
    doc: dict[str, Any] = {"format": FORMAT, "version": VERSION, "view": photo.view}
    if photo.image is not None:
        doc["image"] = photo.image
    doc["size"] = list(photo.size)
    if photo.camera is not None:
        doc["camera"] = photo.camera.as_dict()
    doc["points"] = {k: list(photo.points[k]) for k in sorted(photo.points, key=fp_sort_key)}
    with atomic_write(path) as fh:
        json.dump(doc, fh, indent=1)
        fh.write("\n")
    return Path(path)


def fit_camera(view: str, uv: np.ndarray, X: np.ndarray) -> OrthoCamera:
    """Least-squares scaled orthographic camera mapping model points ``X`` to pixels ``uv``."""
    X = np.asarray(X, dtype=np.float64)
    uv = np.asarray(uv, dtype=np.float64)
    if len(X) < 2:
        raise WorkbenchError(f"{view} photo: need at least 2 feature points shared with the model")
    h = X[:, 0] if view == "front" else -X[:, 2]
    n = len(X)
    # Unknowns (s, u0, v0): u = u0 + s h, v = v0 - s y.
    A = np.zeros((2 * n, 3))
    A[:n, 0], A[:n, 1] = h, 1.0
    A[n:, 0], A[n:, 2] = -X[:, 1], 1.0
    sol, *_ = np.linalg.lstsq(A, np.concatenate([uv[:, 0], uv[:, 1]]), rcond=None)
    if not sol[0] > 0:
        raise WorkbenchError(
            f"{view} photo: the fitted camera scale is not positive; "
            "are the points mirrored or from the other view?"
        )
    return OrthoCamera(view, float(sol[0]), float(sol[1]), float(sol[2]))


def _mirror(fp_id: str) -> str | None:
    from workbench.mpeg4 import feature_point

    info = feature_point(fp_id)
    return getattr(info, "mirror", None)


@dataclass(frozen=True)
class PhotoReport:
    """How each target was obtained and how much the two views disagree in y."""

    cameras: Mapping[str, OrthoCamera]
    source: Mapping[str, str]
    y_disagreement: Mapping[str, float]
    extra: Mapping[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "cameras": {k: c.as_dict() for k, c in self.cameras.items()},
            "source": dict(self.source),
            "y_disagreement": dict(self.y_disagreement),
            "max_y_disagreement": max(self.y_disagreement.values(), default=0.0),
        }


def targets_from_photos(
    front: PhotoPoints, side: PhotoPoints, prior: FaceModel
) -> tuple[dict[str, np.ndarray], PhotoReport]:
    """3D feature-point targets from a front and a side photo.

    Parameters
    ----------
    front, side
        The two photos' points (``view`` must be ``"front"`` and ``"side"``).
    prior
        The generic model: fits cameras the sidecars do not give, and
        supplies depth (or width) where neither view nor symmetry does.

    Returns
    -------
    (targets by id in model units, PhotoReport)
    """
    from workbench.mpeg4 import derive_missing

    if front.view != "front" or side.view != "side":
        raise WorkbenchError(f"expected a front and a side photo, got {front.view} and {side.view}")
    prior_pos = prior.positions()
    fids = (
        [i for i in front.points if i in prior_pos] if front.camera is None else list(front.points)
    )
    fcam = front.camera or fit_camera(
        "front", front.uv(fids), np.array([prior_pos[i] for i in fids])
    )
    f_ids = list(front.points)
    f_uv = front.uv(f_ids)
    fx = dict(zip(f_ids, fcam.horizontal(f_uv), strict=True))
    fy = dict(zip(f_ids, fcam.vertical(f_uv), strict=True))

    s_ids = list(side.points)
    s_uv = side.uv(s_ids)
    if side.camera is not None:
        scam = side.camera
    else:
        # y scale and offset from the points both views see (front y is metric), then the
        # depth offset from the prior, since no view fixes absolute z.
        both = [i for i in s_ids if i in fy]
        if len(both) < 2:
            raise WorkbenchError("side photo: need at least 2 points also marked on the front")
        v = side.uv(both)[:, 1]
        A = np.column_stack([-np.array([fy[i] for i in both]), np.ones(len(both))])
        (s, v0), *_ = np.linalg.lstsq(A, v, rcond=None)
        if not s > 0:
            raise WorkbenchError("side photo: the fitted camera scale is not positive")
        zp = [i for i in s_ids if i in prior_pos]
        u = side.uv(zp)[:, 0]
        u0 = float(np.mean(u + s * np.array([prior_pos[i][2] for i in zp])))
        scam = OrthoCamera("side", float(s), u0, float(v0))
    sz = dict(zip(s_ids, scam.horizontal(s_uv), strict=True))
    sy = dict(zip(s_ids, scam.vertical(s_uv), strict=True))

    targets: dict[str, np.ndarray] = {}
    source: dict[str, str] = {}
    ydis: dict[str, float] = {}
    # depth offset of prior points against the recovered ones (for prior fall-back)
    shared_z = [i for i in sz if i in prior_pos]
    dz = float(np.mean([sz[i] - prior_pos[i][2] for i in shared_z])) if shared_z else 0.0
    for i in f_ids:
        y = fy[i]
        if i in sz:
            z = sz[i]
            y = 0.5 * (fy[i] + sy[i])
            ydis[i] = abs(fy[i] - sy[i])
            source[i] = "front+side"
        elif (m := _mirror(i)) is not None and m in sz:
            z = sz[m]
            source[i] = f"front+mirror {m}"
        elif i in prior_pos:
            z = prior_pos[i][2] + dz
            source[i] = "front+prior depth"
        else:
            continue
        targets[i] = np.array([fx[i], y, z])
    for i in s_ids:
        if i in targets:
            continue
        m = _mirror(i)
        if m is not None and m in fx:
            x = -fx[m]
            source[i] = f"side+mirror {m}"
        elif i in prior_pos:
            x = prior_pos[i][0]
            source[i] = "side+prior width"
        else:
            continue
        targets[i] = np.array([x, sy[i], sz[i]])
    for i, p in derive_missing(targets).items():
        if i in prior.feature_points:
            targets[i] = np.asarray(p, dtype=np.float64)
            source[i] = "derived (constraint)"
    report = PhotoReport({"front": fcam, "side": scam}, source, ydis)
    return targets, report
