"""Facial animation parameter units (FAPU) of a face, measured on its feature points.

A FAP value is a multiple of a FAPU: five are a distance of the neutral face
divided by 1024 (so that FAP values are model-independent), one is an angle.
Definitions (D12 of the reference's SOURCES.md: the visage overview and
vAcademia definitions, not visage FDP.cpp or Elckerlyc/ASAP), with +x the
face's left and +y up:

========  ==========================  ================
FAPU      base distance               unit
========  ==========================  ================
IRISD     IRISD0 = 3.1.y - 3.3.y      IRISD0 / 1024
ES        ES0 = 3.5.x - 3.6.x         ES0 / 1024
ENS       ENS0 = 3.5.y - 9.15.y       ENS0 / 1024
MNS       MNS0 = 9.15.y - 2.2.y       MNS0 / 1024
MW        MW0 = 8.3.x - 8.4.x         MW0 / 1024
AU        --                          1e-5 rad
========  ==========================  ================

IRISD0 uses both eyes when it can: it is the mean of the left gap 3.1.y - 3.3.y
and the right gap 3.2.y - 3.4.y when both are measurable, else the one that is
(the standard defines it on the left eye; a symmetric neutral face gives the
same value, and averaging halves the effect of a badly placed eyelid point).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from workbench.errors import FeaturePointError, WorkbenchError
from workbench.mpeg4 import tables
from workbench.mpeg4.tables import AU_RADIANS, FAPU_DIVISOR, Fap, fapu_def

#: Distance FAPUs in the order of the record's fields.
DISTANCE_FAPUS: tuple[str, ...] = ("ES", "IRISD", "ENS", "MNS", "MW")

_AXIS = {"x": 0, "y": 1, "z": 2}

# (point a, point b, axis): base distance = a.axis - b.axis.
_SPANS: dict[str, tuple[str, str, str]] = {
    "ES": ("3.5", "3.6", "x"),
    "ENS": ("3.5", "9.15", "y"),
    "MNS": ("9.15", "2.2", "y"),
    "MW": ("8.3", "8.4", "x"),
}
_EYES = (("left", "3.1", "3.3"), ("right", "3.2", "3.4"))


@dataclass(frozen=True)
class Fapu:
    """The FAPUs of one face.

    Attributes
    ----------
    ES0, IRISD0, ENS0, MNS0, MW0
        Base distances in model units, or ``None`` when not measurable.
    AU
        Angle unit, radians (always 1e-5).
    missing
        FAPU name -> feature points that were needed but absent (only for
        FAPUs left unmeasured).
    problems
        FAPU name -> why it is unmeasured (missing points, a distance that is
        not positive); empty for the measured ones.
    notes
        Remarks on values that were measured (e.g. IRISD0 taken from one eye
        because the other gap was not positive).
    """

    ES0: float | None = None
    IRISD0: float | None = None
    ENS0: float | None = None
    MNS0: float | None = None
    MW0: float | None = None
    AU: float = AU_RADIANS
    missing: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    problems: Mapping[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "missing", MappingProxyType(dict(self.missing)))
        object.__setattr__(self, "problems", MappingProxyType(dict(self.problems)))

    @classmethod
    def from_base_distances(cls, **base: float) -> Fapu:
        """FAPUs from known base distances, e.g. those a face file stores.

        Parameters
        ----------
        **base
            ``ES0=69.0, IRISD0=16.0, ...`` in model units; names not given are
            left unmeasured.

        Raises
        ------
        WorkbenchError
            An unknown name, or a distance that is not a positive finite number.
        """
        values: dict[str, float] = {}
        problems: dict[str, str] = {}
        for key, value in base.items():
            name = key[:-1] if key.endswith("0") else key
            if name not in DISTANCE_FAPUS:
                raise WorkbenchError(
                    f"unknown FAPU base distance {key!r} (valid: ES0, IRISD0, ENS0, MNS0, MW0)"
                )
            v = float(value)
            if not np.isfinite(v) or v <= 0:
                raise WorkbenchError(f"{name}0 must be a positive distance, got {value!r}")
            values[name + "0"] = v
        for name in DISTANCE_FAPUS:
            if name + "0" not in values:
                problems[name] = f"{name}0 not given"
        return cls(**values, problems=problems)

    def base(self, name: str) -> float:
        """Base distance of a distance FAPU (``"MNS"`` -> MNS0), model units.

        Raises
        ------
        WorkbenchError
            ``name`` is not a distance FAPU.
        FeaturePointError
            The distance was not measured (the message says why).
        """
        d = fapu_def(name)
        if d.is_angle:
            raise WorkbenchError(f"{d.name} is an angle unit and has no base distance")
        value = getattr(self, d.base)
        if value is None:
            raise FeaturePointError(f"{d.name} unmeasured: {self.problems.get(d.name, '?')}")
        return value

    def unit(self, name: str) -> float:
        """Size of one unit of a FAPU: model units per FAPU (radians for ``"AU"``).

        Parameters
        ----------
        name
            ``"ES"``, ``"IRISD"``, ``"ENS"``, ``"MNS"``, ``"MW"`` or ``"AU"``.

        Raises
        ------
        WorkbenchError
            Unknown FAPU name.
        FeaturePointError
            The base distance was not measured.
        """
        d = fapu_def(name)
        if d.is_angle:
            return self.AU
        return self.base(d.name) / FAPU_DIVISOR

    @property
    def measured(self) -> tuple[str, ...]:
        """Names of the distance FAPUs that have a value."""
        return tuple(n for n in DISTANCE_FAPUS if getattr(self, n + "0") is not None)

    def base_distances(self) -> dict[str, float | None]:
        """``{"ES0": ..., "IRISD0": ..., ...}`` in model units, ``None`` when unmeasured."""
        return {n + "0": getattr(self, n + "0") for n in DISTANCE_FAPUS}

    def unit_values(self) -> dict[str, float | None]:
        """FAPU name -> unit size (model units; radians for AU), ``None`` when unmeasured."""
        out: dict[str, float | None] = {
            n: None if getattr(self, n + "0") is None else getattr(self, n + "0") / FAPU_DIVISOR
            for n in DISTANCE_FAPUS
        }
        out["AU"] = self.AU
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready dict: base distances, unit sizes, missing points, problems, notes."""
        return {
            **self.base_distances(),
            "AU": self.AU,
            "units": self.unit_values(),
            "missing": {k: list(v) for k, v in self.missing.items()},
            "problems": dict(self.problems),
            "notes": list(self.notes),
        }


def _coordinate(positions: Mapping[str, Any], fp_id: str) -> np.ndarray | None:
    """(3,) float position of ``fp_id``, ``None`` when absent."""
    if fp_id not in positions:
        return None
    try:
        p = np.asarray(positions[fp_id], dtype=np.float64)
    except (TypeError, ValueError):
        p = np.empty(0)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise FeaturePointError(
            f"feature point {fp_id}: position must be 3 finite numbers, "
            f"got {positions[fp_id]!r}"
        )
    return p


def measure_fapu(positions: Mapping[str, np.ndarray]) -> Fapu:
    """Measure the FAPUs of a neutral face from its feature points.

    Parameters
    ----------
    positions
        Feature-point id -> (3,) position in model units (+x the face's left,
        +y up), e.g. ``FaceModel.positions()``.

    Returns
    -------
    Fapu
        Base distances in model units. A FAPU whose points are absent is left
        ``None`` with the absent points in ``missing``; one whose distance is
        zero or negative (points swapped or collapsed) is left ``None`` with the
        signed value in ``problems``. Nothing is raised for an incomplete face.

    Raises
    ------
    FeaturePointError
        A position that is not three finite numbers.
    """
    pts = {i: _coordinate(positions, i) for i in ("3.1", "3.2", "3.3", "3.4", "3.5", "3.6",
                                                  "9.15", "2.2", "8.3", "8.4")}
    values: dict[str, float] = {}
    missing: dict[str, tuple[str, ...]] = {}
    problems: dict[str, str] = {}
    notes: list[str] = []

    for name, (a, b, axis) in _SPANS.items():
        absent = tuple(i for i in (a, b) if pts[i] is None)
        if absent:
            missing[name] = absent
            problems[name] = "missing feature point(s) " + ", ".join(absent)
            continue
        d = float(pts[a][_AXIS[axis]] - pts[b][_AXIS[axis]])
        if d > 0:
            values[name + "0"] = d
        else:
            problems[name] = (f"{name}0 = {a}.{axis} - {b}.{axis} = {d:.6g} is not positive "
                              f"({a} must lie {'left of' if axis == 'x' else 'above'} {b})")

    # IRISD0: mean of the eyes whose gap is measurable and positive.
    gaps: dict[str, float] = {}
    eye_trouble: list[str] = []
    eye_missing: list[str] = []
    for side, top, bottom in _EYES:
        absent = [i for i in (top, bottom) if pts[i] is None]
        if absent:
            eye_missing += absent
            eye_trouble.append(f"{side} eye: missing feature point(s) {', '.join(absent)}")
            continue
        g = float(pts[top][1] - pts[bottom][1])
        if g > 0:
            gaps[side] = g
        else:
            eye_trouble.append(f"{side} eye: {top}.y - {bottom}.y = {g:.6g} is not positive")
    if gaps:
        values["IRISD0"] = float(np.mean(list(gaps.values())))
        if len(gaps) == 1:
            notes.append(f"IRISD0 from the {next(iter(gaps))} eye only ({'; '.join(eye_trouble)})")
    else:
        problems["IRISD"] = "; ".join(eye_trouble)
        if eye_missing:
            missing["IRISD"] = tuple(eye_missing)
    return Fapu(**values, missing=missing, problems=problems, notes=tuple(notes))


def fap_unit_size(fap: Fap | int | str, fapu: Fapu) -> float:
    """Size of one unit of a FAP's value on a face.

    Parameters
    ----------
    fap
        A :class:`Fap`, its number or its name.
    fapu
        The face's FAPUs.

    Returns
    -------
    float
        Model units per unit of the FAP value for distance FAPs (e.g. FAP 3,
        MNS: MNS0/1024), radians per unit for the angle FAPs (AU: 1e-5).

    Raises
    ------
    WorkbenchError
        Unknown FAP, or a high-level FAP (1, 2) that has no unit.
    FeaturePointError
        The FAPU the FAP uses was not measured on this face.
    """
    f = fap if isinstance(fap, Fap) else tables.fap(fap)
    if f.units == "na":
        raise WorkbenchError(f"FAP {f.number} ({f.name}) is high-level and has no unit")
    return fapu.unit(f.units)
