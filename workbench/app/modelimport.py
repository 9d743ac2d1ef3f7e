"""Models uploaded to the web page: reading the uploaded bytes, and the clean-up report in words.

:func:`read_upload` puts the uploaded files, under their own names, in a
temporary directory and reads them with :func:`workbench.io.load_model`, so
that extension dispatch, a feature-point file next to the mesh and relative
references between the files work as for files on disk. Errors name the
uploaded file (and line), never the temporary copy.

:func:`cleanup_summary` says what :func:`workbench.prepare.cleanup.clean` would
change, in the rows and notes the page's import card shows.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from workbench.errors import ParseError, WorkbenchError
from workbench.io import MESH_READERS, POINT_READERS, load_model
from workbench.model import FaceModel, Provenance
from workbench.prepare.cleanup import CleanupReport

T = TypeVar("T")

#: Largest upload accepted, all files together (bytes).
MAX_MODEL_UPLOAD_BYTES = 200_000_000


@dataclass(frozen=True)
class Upload:
    """A model read from uploaded files.

    Attributes
    ----------
    model
        The model as the readers give it (not cleaned).
    mesh_name
        The uploaded mesh file's name.
    points_name
        The feature-point file read with it, or ``None``.
    warnings
        What the readers warned about (e.g. a point snapped to its vertex).
    """

    model: FaceModel
    mesh_name: str
    points_name: str | None
    warnings: tuple[str, ...]


def _safe_name(name: str) -> str:
    base = Path(str(name or "").replace("\\", "/")).name
    if base in ("", ".", ".."):
        raise WorkbenchError(f"an uploaded file has no usable name ({name!r})")
    return base


def _has_suffix(name: str, table: Mapping[str, str]) -> bool:
    low = name.lower()
    return any(low.endswith(s) for s in table)


def _renamed(exc: WorkbenchError, tmp: Path) -> WorkbenchError:
    """The same error, naming the uploaded files instead of their temporary copies."""
    prefix = str(tmp) + os.sep
    if isinstance(exc, ParseError):
        return ParseError(exc.file.removeprefix(prefix), exc.line, exc.expected, exc.found)
    message = str(exc).replace(prefix, "")
    try:
        return type(exc)(message)
    except TypeError:  # a subclass with another signature: keep the family
        return WorkbenchError(message)


def read_uploaded_file(name: str, data: bytes, reader: Callable[[Path], T],
                       limit: int, fallback: str, warned: list[str] | None = None) -> T:
    """Read one uploaded file with ``reader`` (a function of a path), as if it were on disk.

    The bytes go under their own name (``fallback`` when the upload has none)
    into a temporary directory; errors name the upload, never the temporary copy.
    When ``warned`` is given, the reader's warnings are appended to it (naming
    the upload) instead of reaching only the server's stderr.

    Raises
    ------
    WorkbenchError
        Empty or larger than ``limit`` bytes, or whatever ``reader`` raises
        (a :class:`~workbench.errors.ParseError` keeps its line).
    """
    name = _safe_name(name or fallback)
    if not data:
        raise WorkbenchError(f"{name}: the uploaded file is empty")
    if len(data) > limit:
        raise WorkbenchError(f"{name}: larger than {limit} bytes")
    with tempfile.TemporaryDirectory(prefix="facewb-upload-") as tmp:
        path = Path(tmp) / name
        path.write_bytes(data)
        prefix = str(Path(tmp)) + os.sep
        with warnings.catch_warnings(record=warned is not None) as caught:
            try:
                result = reader(path)
            except WorkbenchError as exc:
                raise _renamed(exc, Path(tmp)) from None
        if warned is not None:
            warned.extend(str(w.message).replace(prefix, "") for w in caught or ())
        return result


def read_upload(
    files: Mapping[str, bytes], points: tuple[str, bytes] | None = None,
    keep: Path | None = None,
) -> Upload:
    """Read a model from uploaded files.

    Parameters
    ----------
    files
        File name -> bytes: exactly one mesh file (an extension of
        :data:`workbench.io.MESH_READERS`) plus, optionally, files it refers
        to or its feature-point file under the same stem (``NAME.fp.json``,
        ``NAME.fdp``).
    points
        Optional ``(name, bytes)`` of a feature-point file (``.fp.json``,
        Xface ``.fdp``); it wins over one among ``files``.
    keep
        A folder that outlives the call: a model with texture images is read in a
        new folder inside it, which stays (its parts' ``texture`` paths point there;
        the images are read when drawn). Without it, or for a model without textures,
        the files are removed once read.

    Returns
    -------
    Upload
        The model (its provenance names the upload, not a temporary path).

    Raises
    ------
    ParseError
        A malformed file (names the uploaded file and the line).
    WorkbenchError
        No mesh or several, an empty or too large upload, an unknown
        feature-point format, or any reader error (naming the uploaded file).
    """
    named = {_safe_name(n): bytes(b or b"") for n, b in files.items()}
    meshes = [n for n in named if _has_suffix(n, MESH_READERS)]
    if len(meshes) != 1:
        what = "no mesh file" if not meshes else f"{len(meshes)} mesh files ({', '.join(meshes)})"
        raise WorkbenchError(
            f"upload one mesh file ({', '.join(MESH_READERS)}), got {what}")
    mesh = meshes[0]
    pts_name = None
    if points is not None:
        pts_name = _safe_name(points[0])
        if not _has_suffix(pts_name, POINT_READERS):
            raise WorkbenchError(f"{pts_name}: not a feature-point file "
                                 f"(known: {', '.join(POINT_READERS)})")
        named[pts_name] = bytes(points[1] or b"")
    total = sum(len(b) for b in named.values())
    if total > MAX_MODEL_UPLOAD_BYTES:
        raise WorkbenchError(f"{mesh}: the upload is larger than {MAX_MODEL_UPLOAD_BYTES} bytes")
    for n, b in named.items():
        if not b:
            raise WorkbenchError(f"{n}: the uploaded file is empty")
    tmp = Path(tempfile.mkdtemp(prefix="facewb-model-", dir=keep))
    kept = False
    try:
        for n, b in named.items():
            (tmp / n).write_bytes(b)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                model = load_model(tmp / mesh, points=tmp / pts_name if pts_name else None)
            except WorkbenchError as exc:
                raise _renamed(exc, tmp) from None
            except Exception as exc:  # a reader's own failure must still name the upload
                raise WorkbenchError(
                    f"{mesh}: could not be read ({type(exc).__name__}: "
                    f"{str(exc).replace(str(tmp) + os.sep, '')})") from None
        if pts_name is None:
            from workbench.io import points_file_for

            found = points_file_for(tmp / mesh)
            pts_name = found.name if found is not None else None
        notes = tuple(str(w.message).replace(str(tmp) + os.sep, "") for w in caught)
        kept = keep is not None and any(p.textured for p in model.parts.values())
    finally:
        if not kept:
            shutil.rmtree(tmp, ignore_errors=True)
    prov = model.provenance
    source = mesh if pts_name is None else f"{mesh} + {pts_name}"
    model = model.replace(provenance=Provenance(f"upload: {source}", prov.format, prov.notes))
    return Upload(model, mesh, pts_name, notes)


# -- clean-up report in words ---------------------------------------------------

#: (row label, step, StepReport attribute) of the import card's table, in pipeline order.
CLEANUP_ROWS: tuple[tuple[str, str, str], ...] = (
    ("duplicate vertices merged", "merge_vertices", "vertices_removed"),
    ("duplicate faces removed", "duplicate_faces", "faces_removed"),
    ("degenerate faces removed", "null_faces", "faces_removed"),
    ("faces removed at non-manifold edges", "non_manifold_edges", "faces_removed"),
    ("vertices split at non-manifold vertices", "non_manifold_vertices", "vertices_added"),
    ("unreferenced vertices removed", "unreferenced_vertices", "vertices_removed"),
)


@dataclass(frozen=True)
class CleanupSummary:
    """What the import card says about a clean-up.

    Attributes
    ----------
    title
        One line: the model and "nothing to fix" or the number of changes.
    changed
        Whether :func:`~workbench.prepare.cleanup.clean` changes the model.
    rows
        ``(label, count)`` of each kind of change with a non-zero count
        (:data:`CLEANUP_ROWS`, then the re-bound feature points).
    notes
        Non-manifold parts, part sizes before and after, the re-bound points.
    """

    title: str
    changed: bool
    rows: tuple[tuple[str, int], ...]
    notes: tuple[str, ...]

    def as_dict(self) -> dict:
        return {"title": self.title, "changed": self.changed,
                "rows": [{"label": a, "count": n} for a, n in self.rows],
                "notes": list(self.notes)}


def cleanup_summary(model_name: str, report: CleanupReport, units: str = "unknown"
                    ) -> CleanupSummary:
    """Summarise a :class:`~workbench.prepare.cleanup.CleanupReport` for the page.

    Parameters
    ----------
    model_name
        Named in the title.
    report
        From :func:`workbench.prepare.cleanup.clean` on the model.
    units
        The model's units, for the re-bound distances.
    """
    rows = []
    for label, step, attr in CLEANUP_ROWS:
        n = sum(getattr(p.step(step), attr) for p in report.parts)
        if n:
            rows.append((label, int(n)))
    if report.rebound:
        rows.append(("feature points re-bound", len(report.rebound)))
    notes = []
    for p in report.parts:
        b = p.before
        if not b.is_manifold:
            notes.append(f"{p.part} is non-manifold: {b.n_non_manifold_edges} edges, "
                         f"{b.n_non_manifold_vertices} vertices")
    for p in report.parts:
        if p.changed:
            notes.append(f"{p.part}: {p.before.n_vertices} -> {p.after.n_vertices} vertices, "
                         f"{p.before.n_faces} -> {p.after.n_faces} faces")
    unit = "model units" if units == "unknown" else units
    for r in report.rebound:
        notes.append(f"feature point {r.id} re-bound from vertex {r.old_vertex} to "
                     f"{r.new_vertex} of {r.part} ({r.distance:.3g} {unit} away)")
    if report.changed:
        n = sum(c for _, c in rows)
        title = f"Clean-up of {model_name}: {n} change{'s' if n != 1 else ''} to make"
    else:
        title = f"Clean-up of {model_name}: nothing to fix"
    return CleanupSummary(title, report.changed, tuple(rows), tuple(notes))
