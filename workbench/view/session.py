"""The session plugins read: models, their rigs, the current FAP frame, the selection.

A :class:`Session` is immutable: front ends make a new one when the user
loads a model, moves a slider or picks a feature point
(:meth:`Session.replace`). Rigs are expensive to build (a Sibson pass over
the skin), so each session builds a model's rig on first use and hands the
same object to every plugin; :meth:`replace` keeps the built rigs of models
that did not change.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from workbench.animation.fap import FapFrame, frame_from_values
from workbench.errors import WorkbenchError
from workbench.model import FaceModel

if TYPE_CHECKING:  # pragma: no cover
    from workbench.animation.rig import Rig


@dataclass(frozen=True, eq=False)
class Session:
    """What a plugin sees.

    Parameters
    ----------
    models
        One or more face models; ``models[0]`` is the primary one
        (:attr:`model`), a second is what comparison plugins compare with.
    frame
        The current FAP frame (``None``: neutral face).
    selected_fp
        The selected feature point id, the default of plugins' ``fp`` parameters.
    rig_options
        Keyword arguments for :func:`workbench.animation.rig.build_rig` (depth, margin...);
        ``method`` names a deformation method instead (:func:`workbench.methods.build`,
        default ``"workbench"``: today's rig), the other options then being its parameters.
    textures
        Whether pictures show the parts' texture images (song's ``.tga`` eyes, an OBJ's
        ``map_Kd``) where a plugin draws a part plainly (:func:`toolkit.accessory_meshes`);
        fields drawn as scalars are never textured.
    """

    models: tuple[FaceModel, ...]
    frame: FapFrame | None = None
    selected_fp: str | None = "2.2"
    rig_options: Mapping[str, Any] = field(default_factory=dict)
    textures: bool = False
    _rigs: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        models = tuple(self.models) if not isinstance(self.models, FaceModel) else (self.models,)
        if not models:
            raise WorkbenchError("a session needs at least one model")
        object.__setattr__(self, "models", models)

    @classmethod
    def of(cls, *models: FaceModel, faps: Mapping[int | str, float] | None = None,
           fp: str | None = "2.2", **rig_options: Any) -> Session:
        """Convenience constructor: ``Session.of(model, faps={"open_jaw": 512})``."""
        frame = frame_from_values(faps) if faps else None
        return cls(models, frame, fp, rig_options)

    @property
    def model(self) -> FaceModel:
        """The primary model."""
        return self.models[0]

    def rig(self, index: int = 0) -> Rig:
        """The rig of ``models[index]``, built once per session (the deformation method
        ``rig_options["method"]`` names, the workbench's own by default)."""
        model = self.models[index]
        key = (id(model), tuple(sorted(self.rig_options.items())))
        # The entry holds its model: an id is only unique while its object lives, and a
        # collected model's id may be reused by a new one that must not get its rig.
        entry = self._rigs.get(key)
        if entry is None or entry[0] is not model:
            entry = (model, _build_rig(model, dict(self.rig_options)))
            self._rigs[key] = entry
        return entry[1]

    def pose(self, index: int = 0, frame: FapFrame | None = None) -> dict[str, np.ndarray]:
        """Vertex positions by part name of ``models[index]`` under ``frame``
        (default: the session's frame; the neutral face when there is none)."""
        frame = self.frame if frame is None else frame
        model = self.models[index]
        if frame is None:
            return {name: p.vertices for name, p in model.parts.items()}
        return self.rig(index).pose(frame)

    def replace(self, **changes: Any) -> Session:
        """A new session; rigs already built for unchanged models are kept."""
        new = dataclasses.replace(self, **changes)
        object.__setattr__(new, "_rigs", dict(self._rigs))
        return new


def _build_rig(model: FaceModel, options: dict[str, Any]):
    """Today's rig with ``build_rig`` options, or the rig of a named deformation method;
    ``untangle=False`` gives a rig whose poses keep their folds (``Rig.untangle``)."""
    method = options.pop("method", "workbench")
    untangle = bool(options.pop("untangle", True))
    if method == "workbench":
        from workbench.animation.rig import build_rig

        rig = build_rig(model, **options)
    else:
        from workbench.methods import build

        rig = build(model, method, **options)
    return rig if untangle else dataclasses.replace(rig, untangle=False)
