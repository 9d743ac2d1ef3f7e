"""The plugin API: parameters, layers, the plugin contract, and lazy discovery.

A plugin turns a read-only :class:`~workbench.view.session.Session` into a
:class:`Layer` — PyVista datasets with scalars plus render hints. Plugins
never render and never import each other; :mod:`workbench.view.render` draws
every layer the same way for the CLI, the Python API and the web app.

Writing one (see ``docs/plugins.md`` for a complete, tested example)::

    from workbench.view.meshes import skin_mesh
    from workbench.view.plugin import Layer, LayerMesh, Param

    class Curvature:
        name = "curvature"
        title = "Mean curvature"
        description = "Mean curvature of the skin, for spotting creases."
        parameters = (Param("cmap", "cmap", "coolwarm", "colour map"),)

        def compute(self, session, cmap="coolwarm"):
            mesh = skin_mesh(session.model)
            mesh.point_data["curvature"] = mesh.curvature("mean")
            return Layer(self.title, [LayerMesh(mesh, scalars="curvature", cmap=cmap)])

and declare it in the package's ``pyproject.toml``::

    [project.entry-points."facewb.plugins"]
    curvature = "my_package.curvature:Curvature"

Discovery
---------
:func:`discover` reads the entry-point metadata only (nothing is imported);
:func:`load_plugin` imports one plugin when it is first used and returns an
instance. A plugin that fails to import, or does not satisfy the contract,
is reported by name with its error (:class:`PluginLoadError`) and never
breaks the others; :func:`available` imports and lists every plugin with its
load status.

Manifests
---------
What a list of plugins shows (name, title, description, parameters) can be
read without importing any plugin, npe2-style: a package declares a JSON
manifest in the entry-point group :data:`MANIFEST_GROUP`
(``facewb_plugins = "facewb_plugins:manifest.json"``: the package, then the
resource inside it), listing a :class:`PluginInfo` per plugin
(:func:`manifest_entry` writes one). :func:`catalogue` lists every declared
plugin from the manifests, importing only the plugins no manifest describes;
``facewb plugins`` and the web app's plugin list use it, and a plugin module is
imported when the plugin is first run.
"""

from __future__ import annotations

import importlib.util
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from workbench.entrypoints import Entry, declared, load_entry
from workbench.errors import WorkbenchError

if TYPE_CHECKING:  # pragma: no cover
    import pyvista as pv

    from workbench.view.session import Session

#: The entry-point group every workbench plugin registers in.
PLUGIN_GROUP = "facewb.plugins"
#: The entry-point group naming plugin manifests (``"package:resource.json"``).
MANIFEST_GROUP = "facewb.manifests"

#: Parameter kinds and what values they take.
PARAM_KINDS = ("fp", "fap", "float", "int", "bool", "str", "choice", "cmap", "file")


class PluginLoadError(WorkbenchError):
    """A plugin could not be imported; the message names it and says why."""


class PluginParamError(WorkbenchError):
    """A plugin parameter is unknown or has a bad value; the message says which."""


@dataclass(frozen=True)
class Param:
    """A typed plugin parameter.

    Parameters
    ----------
    name
        Keyword passed to ``compute``.
    kind
        One of :data:`PARAM_KINDS`: ``fp`` (a feature-point id such as
        ``"2.2"``), ``fap`` (a FAP number or name), ``float``, ``int``,
        ``bool``, ``str``, ``choice`` (one of ``choices``), ``cmap`` (a
        matplotlib colour-map name), ``file`` (a path).
    default
        Value used when the caller gives none. ``None`` for ``fp`` means
        "the session's selected feature point".
    description
        One line, with units (FAPU, model units, hops...).
    minimum, maximum
        Range for numeric kinds (inclusive), optional.
    choices
        Allowed values for ``choice``.
    """

    name: str
    kind: str
    default: Any
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[Any, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in PARAM_KINDS:
            raise WorkbenchError(f"parameter {self.name!r}: unknown kind {self.kind!r}")
        if self.kind == "choice" and not self.choices:
            raise WorkbenchError(f"parameter {self.name!r}: a choice needs choices")

    def parse(self, text: str) -> Any:
        """Convert command-line text (``--param depth=4``) to a value, then validate it."""
        try:
            if self.kind == "int":
                value: Any = int(text)
            elif self.kind == "float":
                value = float(text)
            elif self.kind == "bool":
                low = text.strip().lower()
                if low not in ("1", "0", "true", "false", "yes", "no", "on", "off"):
                    raise ValueError(text)
                value = low in ("1", "true", "yes", "on")
            elif self.kind == "fap":
                value = int(text) if text.strip().isdigit() else text.strip()
            else:
                value = text
        except ValueError:
            raise PluginParamError(
                f"parameter {self.name}: {text!r} is not a valid {self.kind}"
            ) from None
        return self.validate(value)

    def validate(self, value: Any) -> Any:
        """Check a value against kind, range and choices; returns the (normalised) value."""
        from workbench import mpeg4

        if value is None and self.kind == "fp":
            return None
        if self.kind == "fp":
            if not mpeg4.is_feature_point_id(str(value)):
                raise PluginParamError(f"parameter {self.name}: {value!r} is not a feature point")
            return str(value)
        if self.kind == "fap":
            try:
                return mpeg4.fap(value).number
            except WorkbenchError as exc:
                raise PluginParamError(f"parameter {self.name}: {exc}") from None
        if self.kind == "bool":
            if not isinstance(value, bool | np.bool_):
                raise PluginParamError(f"parameter {self.name}: {value!r} is not true or false")
            return bool(value)
        if self.kind in ("int", "float"):
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise PluginParamError(f"parameter {self.name}: {value!r} is not a number")
            if self.kind == "int" and int(value) != value:
                raise PluginParamError(f"parameter {self.name}: {value!r} is not an integer")
            lo, hi = self.minimum, self.maximum
            if (lo is not None and value < lo) or (hi is not None and value > hi):
                raise PluginParamError(
                    f"parameter {self.name}: {value} is outside [{lo}, {hi}]"
                )
            return int(value) if self.kind == "int" else float(value)
        if self.kind == "choice" and value not in self.choices:
            allowed = ", ".join(map(str, self.choices))
            raise PluginParamError(f"parameter {self.name}: {value!r} is not one of {allowed}")
        if self.kind == "cmap":
            import matplotlib

            if str(value) not in matplotlib.colormaps:
                raise PluginParamError(f"parameter {self.name}: unknown colour map {value!r}")
        return value

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Param:
        """The parameter :meth:`as_dict` wrote (a manifest entry)."""
        choices = d.get("choices")
        return cls(d["name"], d["kind"], d.get("default"), d.get("description", ""),
                   d.get("minimum"), d.get("maximum"),
                   None if choices is None else tuple(choices))

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "default": self.default,
            "description": self.description,
            "minimum": self.minimum,
            "maximum": self.maximum,
            "choices": None if self.choices is None else list(self.choices),
        }


@dataclass
class LayerMesh:
    """One dataset of a layer and how to draw it.

    ``scalars`` names a point or cell array of ``dataset`` (or is ``None`` for
    a plain ``color``); ``vectors`` names a point array drawn as arrows scaled
    by ``arrow_scale`` (model units per unit of the vector). ``texture`` (a
    :class:`pyvista.Texture`) is drawn on a dataset with texture coordinates, in white
    light, in place of ``color``.
    """

    dataset: pv.DataSet
    scalars: str | None = None
    cmap: str | None = None
    clim: tuple[float, float] | None = None
    color: tuple[float, float, float] | str | None = None
    opacity: float = 1.0
    style: str = "surface"  # surface | wireframe | points
    point_size: float = 8.0
    line_width: float = 2.0
    show_scalar_bar: bool = True
    scalar_bar_title: str | None = None
    categories: Mapping[int, str] | None = None  # integer scalars -> legend labels
    vectors: str | None = None
    arrow_scale: float = 1.0
    viewport: int = 0
    smooth_shading: bool = True
    texture: Any = None


@dataclass
class Label:
    """Text at 3D points (feature-point ids, values)."""

    points: Any  # (k, 3)
    texts: Sequence[str]
    color: str = "black"
    viewport: int = 0


@dataclass
class Layer:
    """What a plugin computes: meshes and labels to draw, plus a table and notes.

    ``n_viewports`` > 1 asks for side-by-side views with linked cameras
    (``LayerMesh.viewport`` says where each mesh goes); ``titles`` names them.
    ``table`` is a list of rows (dicts with the same keys) for numbers that
    belong in a table rather than a picture.
    """

    title: str
    meshes: list[LayerMesh]
    labels: list[Label] = field(default_factory=list)
    n_viewports: int = 1
    titles: list[str] = field(default_factory=list)
    table: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


@runtime_checkable
class Plugin(Protocol):
    """The contract every plugin satisfies (checked by :func:`load_plugin`)."""

    name: str
    title: str
    description: str
    parameters: tuple[Param, ...]

    def compute(self, session: Session, **params: Any) -> Layer: ...


#: A ``bool`` parameter of this name means "animate the session's FAP frame instead of
#: the plugin's own FAP"; left unset, it is on exactly when the session has a frame, so
#: ``facewb show --fap ...`` and ``Workbench(faps=...)`` show the FAPs they were given.
SESSION_FRAME_PARAM = "use_session_frame"


def resolve_params(plugin: Plugin, given: Mapping[str, Any], session: Session) -> dict[str, Any]:
    """Defaults filled in, values validated; ``fp=None`` becomes the selected feature point,
    and an unset :data:`SESSION_FRAME_PARAM` follows whether the session has a frame."""
    known = {p.name: p for p in plugin.parameters}
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise PluginParamError(
            f"plugin {plugin.name}: unknown parameter(s) {', '.join(unknown)} "
            f"(parameters: {', '.join(known) or 'none'})"
        )
    out = {}
    for name, p in known.items():
        value = p.validate(given[name]) if name in given else p.default
        if name == SESSION_FRAME_PARAM and p.kind == "bool" and name not in given:
            value = session.frame is not None
        if p.kind == "fp" and value is None:
            value = session.selected_fp
        out[name] = value
    return out


def run_plugin(plugin: Plugin, session: Session, **params: Any) -> Layer:
    """Run ``plugin.compute`` with validated parameters and defaults (:func:`resolve_params`)."""
    return plugin.compute(session, **resolve_params(plugin, params, session))


# -- discovery --------------------------------------------------------------


#: A declared plugin: its name, ``module:attr`` target and the distribution providing it.
PluginEntry = Entry

_LOADED: dict[str, Plugin] = {}


def discover() -> dict[str, PluginEntry]:
    """Declared plugins by name, without importing any of them."""
    return declared(PLUGIN_GROUP)


def load_plugin(name: str) -> Plugin:
    """Import a plugin by entry-point name and return an instance (cached).

    Raises
    ------
    PluginLoadError
        Unknown name, the import raised (its error is in the message), or the
        object does not satisfy :class:`Plugin`.
    """
    return load_entry(PLUGIN_GROUP, name, kind="plugin", error=PluginLoadError, contract=Plugin,
                      required=("name", "title", "description", "parameters", "compute"),
                      cache=_LOADED)


def available() -> list[tuple[PluginEntry, Plugin | None, str | None]]:
    """Every declared plugin with its instance, or ``None`` and the load error."""
    out = []
    for entry in discover().values():
        try:
            out.append((entry, load_plugin(entry.name), None))
        except PluginLoadError as exc:
            out.append((entry, None, str(exc)))
    return out


# -- manifests ------------------------------------------------------------------


@dataclass(frozen=True)
class PluginInfo:
    """What a plugin list shows of a plugin: its metadata without its code.

    Read from a manifest (:func:`read_manifests`) or, for a plugin no manifest
    describes, from the imported plugin (:meth:`of`).
    """

    name: str
    title: str
    description: str
    parameters: tuple[Param, ...]

    @classmethod
    def of(cls, plugin: Plugin) -> PluginInfo:
        return cls(plugin.name, plugin.title, plugin.description, tuple(plugin.parameters))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> PluginInfo:
        return cls(d["name"], d["title"], d["description"],
                   tuple(Param.from_dict(p) for p in d.get("parameters", ())))

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "description": self.description,
                "parameters": [p.as_dict() for p in self.parameters]}


def manifest_entry(plugin: Plugin) -> dict[str, Any]:
    """The manifest entry of a plugin (JSON-ready), as :func:`read_manifests` reads it."""
    return PluginInfo.of(plugin).as_dict()


def manifest_json(plugins: Iterable[Plugin]) -> str:
    """A whole manifest for ``plugins``, as the text of its JSON file."""
    return json.dumps({"plugins": [manifest_entry(p) for p in plugins]}, indent=2) + "\n"


def _resource_path(value: str) -> Path:
    """``"package:resource"`` -> the file, found without importing the package."""
    package, sep, resource = value.partition(":")
    if not sep or not package or not resource:
        raise PluginLoadError(f"manifest {value!r}: expected 'package:resource.json'")
    # find_spec imports nothing for a top-level package (for a subpackage, only its
    # parent packages: a plugin module is never imported to read its manifest)
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError) as exc:
        raise PluginLoadError(f"manifest {value!r}: {exc}") from None
    if spec is None:
        raise PluginLoadError(f"manifest {value!r}: no package {package!r}")
    if spec.submodule_search_locations:
        folder = Path(next(iter(spec.submodule_search_locations)))
    elif spec.origin:
        folder = Path(spec.origin).parent
    else:
        raise PluginLoadError(f"manifest {value!r}: package {package!r} has no folder")
    return folder / resource


def read_manifests() -> tuple[dict[str, PluginInfo], list[str]]:
    """Plugin metadata from every declared manifest, importing no plugin.

    Returns
    -------
    (infos, errors)
        :class:`PluginInfo` by plugin name, and one message per manifest that
        could not be read (missing, not JSON, malformed entry), naming it.
    """
    infos: dict[str, PluginInfo] = {}
    errors: list[str] = []
    for ep in metadata.entry_points(group=MANIFEST_GROUP):
        try:
            path = _resource_path(ep.value)
            data = json.loads(path.read_text(encoding="utf-8"))
            for d in data["plugins"]:
                info = PluginInfo.from_dict(d)
                infos[info.name] = info
        except PluginLoadError as exc:
            errors.append(str(exc))
        except (OSError, ValueError, KeyError, TypeError, WorkbenchError) as exc:
            errors.append(f"manifest {ep.name!r} ({ep.value}) could not be read: "
                          f"{type(exc).__name__}: {exc}")
    return infos, errors


def catalogue() -> list[tuple[PluginEntry, PluginInfo | None, str | None]]:
    """Every declared plugin with its metadata, or ``None`` and the load error.

    Plugins a manifest describes are not imported; the others (a third-party
    package without a manifest) are imported to read their metadata, as
    :func:`available` does.
    """
    infos, _ = read_manifests()
    out: list[tuple[PluginEntry, PluginInfo | None, str | None]] = []
    for entry in discover().values():
        if entry.name in infos:
            out.append((entry, infos[entry.name], None))
            continue
        try:
            out.append((entry, PluginInfo.of(load_plugin(entry.name)), None))
        except PluginLoadError as exc:
            out.append((entry, None, str(exc)))
    return out


def fap_request(
    session: Session,
    fap: int | str,
    value: float,
    use_session_frame: bool,
    models: Sequence[int] = (0,),
) -> tuple[Any, Any, str]:
    """What a FAP-driven plugin animates: the session's frame, or one low-level FAP.

    Parameters
    ----------
    session
        The session (its frame, and the rigs of ``models``).
    fap, value
        A low-level FAP (number or name) and its value in FAPU (AU for rotations).
    use_session_frame
        Animate ``session.frame`` instead.
    models
        Indices of the session's models the FAP must be supported on.

    Returns
    -------
    (x, fap, what)
        ``x`` for :meth:`workbench.animation.rig.Rig.motion`, the :class:`workbench.mpeg4.Fap`
        record (``None`` for a frame) and a one-line description.

    Raises
    ------
    PluginParamError
        Naming the parameter: no frame, a non-finite or (unidirectional) negative
        value, a high-level FAP, or a FAP a model cannot show.
    """
    from workbench import mpeg4
    from workbench.animation.fap import FIRST_LOW_LEVEL

    if use_session_frame:
        if session.frame is None:
            raise PluginParamError(
                "parameter use_session_frame: the session has no FAP frame (neutral face)")
        return session.frame, None, f"frame {session.frame.number}"
    f = mpeg4.fap(fap)
    value = float(value)
    if not np.isfinite(value):
        raise PluginParamError(f"parameter value: {value} is not a finite FAP value")
    if f.number < FIRST_LOW_LEVEL:
        raise PluginParamError(
            f"parameter fap: FAP {f.number} {f.name} is high-level; give a frame "
            f"with its record and use_session_frame=true")
    for i in models:
        unsupported = session.rig(i).kinematics.unsupported
        if f.number in unsupported:
            raise PluginParamError(
                f"parameter fap: FAP {f.number} {f.name} cannot be shown on model "
                f"{session.models[i].name!r}: {unsupported[f.number]}")
    if f.direction == "U" and value < 0:
        raise PluginParamError(
            f"parameter value: FAP {f.number} {f.name} is unidirectional, its value "
            f"must be >= 0 (got {value:g})")
    unit = "AU" if f.is_rotation else "FAPU"
    return {f.number: value}, f, f"FAP {f.number} {f.name} = {value:g} {unit}"
