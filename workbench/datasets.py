"""The embedded face models the project makes (``datasets/`` in the repository).

Each dataset is a folder ``<name>/`` inside the installed package
``facewb_datasets`` holding ``<name>.wrl`` (VRML97 mesh parts), ``<name>.fp.json``
(feature points) and a model card ``README.md`` whose first heading line is
the dataset's one-line description.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from workbench.errors import WorkbenchError
from workbench.model import FaceModel

#: The model the README's main command and the CLI use when none is named.
DEFAULT_MODEL = "generic-a"


@dataclass(frozen=True)
class DatasetInfo:
    """An embedded dataset: its name, mesh path and one-line description."""

    name: str
    path: Path
    description: str


def _root() -> Path:
    return Path(str(resources.files("facewb_datasets")))


def list_datasets() -> list[DatasetInfo]:
    """The embedded datasets, sorted by name."""
    out = []
    for folder in sorted(p for p in _root().iterdir() if p.is_dir()):
        mesh = folder / f"{folder.name}.wrl"
        if not mesh.exists():
            continue
        card = folder / "README.md"
        desc = ""
        if card.exists():
            for line in card.read_text(encoding="utf-8").splitlines():
                if line.strip() and not line.startswith("#"):
                    desc = line.strip()
                    break
        out.append(DatasetInfo(folder.name, mesh, desc))
    return out


def dataset_path(name: str) -> Path:
    """Mesh path of an embedded dataset; raises naming the known ones."""
    for d in list_datasets():
        if d.name == name:
            return d.path
    known = ", ".join(d.name for d in list_datasets()) or "none"
    raise WorkbenchError(f"{name!r} is neither a file nor an embedded dataset (datasets: {known})")


def resolve_model(spec: str | Path | None = None, points: str | Path | None = None) -> FaceModel:
    """Load ``spec``: a mesh path, or the name of an embedded dataset (default model if None)."""
    from workbench.io import load_model

    spec = DEFAULT_MODEL if spec is None else spec
    path = Path(spec)
    if not path.exists():
        path = dataset_path(str(spec))
    return load_model(path, points=points)
