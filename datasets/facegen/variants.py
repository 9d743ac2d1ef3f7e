"""The two generic heads: one design, two sets of proportions and two meshings.

:func:`design` turns a handful of proportions (face width and length, lip
fullness, nose size...) into every number the generator needs: the skin's
radial function (:class:`~.head.HeadShape`), the mouth and eyes, where the
feature points go, the accessories and the mesh resolution.

``generic-a`` is coarse and structured (rows of vertices, ~3.4k skin vertices)
with a narrower, longer face; ``generic-b`` is fine and irregular (blue-noise
vertices, ~15k) with a wider, shorter face, fuller lips and a broader,
shorter nose. They play the part of the two labs' models of the paper: same
feature points, different proportions, vertex counts and connectivity.

All lengths are millimetres with 7.1 (top of the spine) at the origin.
"""

from __future__ import annotations

from dataclasses import dataclass

from facewb_datasets.facegen.head import Blob, Ear, EyeSpec, HeadShape, Ridge, Superellipsoid
from facewb_datasets.facegen.openings import MouthSpec, lip_bumps
from facewb_datasets.facegen.triangulate import Sampling


@dataclass(frozen=True)
class Proportions:
    """What tells one generated face from another.

    Parameters
    ----------
    width
        Horizontal scale of the face and head (1 = about 140 mm cheek to cheek).
    length
        Vertical scale of the face below the eyes and of the forehead.
    lips
        Fullness of the lips (volume and height of the red lip).
    nose_width, nose_length, nose_projection
        Scales of the nose.
    mouth_width
        Scale of the mouth's width.
    eye_spacing
        Scale of the distance between the pupils.
    jaw
        Scale of the jaw's width.
    """

    width: float = 1.0
    length: float = 1.0
    lips: float = 1.0
    nose_width: float = 1.0
    nose_length: float = 1.0
    nose_projection: float = 1.0
    mouth_width: float = 1.0
    eye_spacing: float = 1.0
    jaw: float = 1.0


@dataclass(frozen=True)
class Meshing:
    """Resolution of the skin and the accessories."""

    sampling: Sampling
    mouth_per_lip: int
    mouth_rings: int
    eye_per_lid: int
    eye_zetas: tuple[float, ...]
    neck_points: int
    eyeball: tuple[int, int]
    teeth_along: int
    tongue: tuple[int, int]


@dataclass(frozen=True)
class Landmarks:
    """Front-view (x, y) mm of the feature points placed on the general skin (left side).

    The right-side points are mirrored. Midline points (2.1, 2.10, 9.3, 9.15)
    are found on the profile; their entries are not needed.
    """

    brow: tuple[tuple[float, float], tuple[float, float], tuple[float, float]]
    cheek_x: float
    cheekbone: tuple[float, float]
    nostril: tuple[float, float]
    nose_bottom: tuple[float, float]
    nose_bone_top: tuple[float, float]
    nose_bone_low_x: float
    chin_corner_y: float
    jaw_angle: tuple[float, float, float]
    hairline_y: float
    hairline_end: tuple[float, float]


@dataclass(frozen=True)
class Colours:
    """Vertex colours of the skin and the iris (RGB in [0, 1])."""

    skin: tuple[float, float, float]
    lips: tuple[float, float, float]
    brows: tuple[float, float, float]
    hair: tuple[float, float, float]
    iris: tuple[float, float, float]


@dataclass(frozen=True)
class Variant:
    """Everything that defines one generated model."""

    name: str
    description: str
    proportions: Proportions
    shape: HeadShape
    mouth: MouthSpec
    landmarks: Landmarks
    meshing: Meshing
    colours: Colours
    neck_cut: tuple[float, float]
    #: teeth: (y of the upper cutting edge, z of the upper front face)
    teeth: tuple[float, float]


def design(name: str, description: str, p: Proportions, meshing: Meshing,
           colours: Colours) -> Variant:
    """All parameters of a head with proportions ``p`` (see the module docstring)."""
    sx, sy = p.width, p.length
    y_eye = 40.0

    def Y(y: float) -> float:
        # vertical scaling about the eye line
        return y_eye + (y - y_eye) * sy

    Z = 98.0
    bodies = (
        Superellipsoid((0, Y(62), 0), (75 * sx, 94 * (0.5 + 0.5 * sy), 97), 2.2),  # cranium
        Superellipsoid((0, Y(0), 22), (64 * sx, 72 * sy, 76), 2.3),  # mid-face
        Superellipsoid((0, Y(-36), 30), (45 * sx * p.jaw, 30 * sy, 58), 2.3, pitch=-18),  # jaw
        Superellipsoid((0, -110, 0), (50 * sx, 140, 55), 2.0),  # neck
    )
    nw, nl, npj = p.nose_width * sx, p.nose_length * sy, p.nose_projection
    # the nose tip, and the parts of the nose, relative to it
    y_tip = Y(1)

    def N(dy: float) -> float:
        return y_tip + dy * sy

    # the lip line, and what sits around the mouth, relative to it
    y_lip = Y(-23)

    def L(dy: float) -> float:
        return y_lip + dy * sy

    mouth = MouthSpec(
        y_lip=y_lip,
        half_width=23.5 * p.mouth_width * sx,
        upper=7.5 * p.lips * sy,
        lower=9.0 * p.lips * sy,
        depth=(4.0 * p.lips**0.5, 4.6 * p.lips**0.5, -2.2),
        band=(4.0 * sy, 7.0 * sy, 9.0 * sx),
    )
    bumps: tuple[Blob | Ridge, ...] = (
        # forehead and brow
        Blob((0, Y(100), Z), (40 * sx, 25 * sy, 30), 2.0),
        Blob((0, Y(61), Z), (9 * sx, 7 * sy, 20), 2.5),  # glabella
        Ridge((10 * sx, Y(59), Z), (46 * sx, Y(59), Z - 8), (7, 5, 20), 3.5, 1.5, mirror=True),
        Blob((31 * sx, Y(41), Z), (13 * sx, 9, 25), -9.0, mirror=True),  # eye socket
        Blob((48 * sx, Y(38), Z - 10), (8, 12, 25), 3.0, mirror=True),  # lateral orbital rim
        # nose
        Ridge((0, Y(50), Z), (0, N(6 * nl), Z), (5.5 * nw, 5, 30), 1.0, 13.0 * npj),
        Blob((0, y_tip, Z), (7.5 * nw, 5.5 * nl, 30), 10.0 * npj,
             sigma_neg=(7.5 * nw, 3.5 * nl, 30)),  # tip lobule
        Blob((13 * nw, y_tip - 7 * nl, Z), (5.5 * nw, 5.0, 30), 8.0 * npj, mirror=True,
             sigma_neg=(5.0 * nw, 3.5, 30)),  # alae
        Blob((0, y_tip - 5.5 * nl, Z), (2.0 * nw, 3.0, 30), 2.0),  # columella
        Blob((7 * nw, y_tip - 11 * nl, Z), (5 * nw, 3, 30), 5.0, mirror=True),  # nostril sill
        Blob((10 * nw, N(12), Z), (6 * nw, 12 * nl, 30), 2.5, mirror=True),  # side walls
        # cheeks
        Blob((40 * sx, Y(14), Z), (15 * sx, 13 * sy, 30), 5.0, mirror=True),
        Blob((52 * sx, Y(27), Z - 10), (10, 7, 25), 3.5, mirror=True),  # cheekbone
        # around the mouth
        Blob((0, L(5), Z), (24 * sx, 14 * sy, 30), 7.0, sigma_neg=(24 * sx, 9 * sy, 30)),
        Blob((0, L(15), Z), (2.2, 5 * sy, 30), -1.2),  # philtrum groove
        Blob((16 * sx, L(7), Z), (7 * sx, 4 * sy, 30), 3.0, mirror=True),  # under the alae
        *lip_bumps(mouth, Z),
        Ridge((-14 * sx, L(-15.5), Z), (14 * sx, L(-15.5), Z), (5, 3.5, 30), -2.5, -2.5),
        Blob((0, Y(-51), Z), (14 * sx, 8 * sy, 30), 6.0),  # chin boss
    )
    eye = EyeSpec(centre=(31.5 * p.eye_spacing * sx, y_eye, 78.0), radius=12.0,
                  iris_radius=5.6, half_width=14.5, corner_y=(0.0, 0.0),
                  lid_axes=(17.5, 12.8, 12.8), band=(9.0, 5.0, 8.0, 8.0))
    shape = HeadShape(centre=(0, -10, 20), bodies=bodies, softness=7.0, bumps=bumps, eye=eye,
                      ear=Ear(centre=(70 * sx, 24, 2)))
    ex = eye.centre[0]
    lm = Landmarks(
        brow=((ex - 15, Y(58.5)), (ex, Y(62)), (ex + 17, Y(58))),
        cheek_x=40 * sx,
        cheekbone=(ex + 9, Y(18)),
        nostril=(16 * nw, y_tip - 7 * nl),
        nose_bottom=(9 * nw, y_tip - 9 * nl),
        nose_bone_top=(8 * nw, Y(46)),
        nose_bone_low_x=6.5 * nw,
        chin_corner_y=Y(-52),
        jaw_angle=(50 * sx * p.jaw, Y(-40), 8.0),
        hairline_y=Y(122),
        hairline_end=(52 * sx, Y(100)),
    )
    return Variant(name=name, description=description, proportions=p, shape=shape,
                   mouth=mouth, landmarks=lm, meshing=meshing, colours=colours,
                   neck_cut=(-100.0, -50.0), teeth=(y_lip - 0.8, 94.0))


VARIANTS: dict[str, Variant] = {
    "generic-a": design(
        "generic-a",
        "coarse structured mesh (rows of vertices); narrower, longer face",
        Proportions(width=0.95, length=1.04, lips=0.9, nose_width=0.92, nose_length=1.0,
                    nose_projection=1.05, mouth_width=1.02, eye_spacing=1.04, jaw=0.95),
        Meshing(Sampling("rows", face=4.6, back=9.0), mouth_per_lip=10, mouth_rings=5,
                eye_per_lid=8, eye_zetas=(0.0, 0.12, 0.3, 0.55, 1.0), neck_points=40,
                eyeball=(16, 10), teeth_along=15, tongue=(12, 7)),
        Colours(skin=(0.91, 0.76, 0.65), lips=(0.74, 0.42, 0.42), brows=(0.36, 0.26, 0.2),
                hair=(0.3, 0.22, 0.16), iris=(0.33, 0.45, 0.62)),
    ),
    "generic-b": design(
        "generic-b",
        "fine irregular mesh (blue-noise vertices); wider, shorter face, fuller lips, "
        "broader and shorter nose",
        Proportions(width=1.06, length=0.96, lips=1.25, nose_width=1.15, nose_length=0.92,
                    nose_projection=0.9, mouth_width=1.04, eye_spacing=1.0, jaw=1.06),
        Meshing(Sampling("blue", face=1.35, back=2.9, seed=20240607), mouth_per_lip=36,
                mouth_rings=12, eye_per_lid=24,
                eye_zetas=(0.0, 0.04, 0.09, 0.15, 0.22, 0.3, 0.39, 0.49, 0.6, 0.72, 0.85, 1.0),
                neck_points=150, eyeball=(40, 24), teeth_along=41, tongue=(32, 17)),
        Colours(skin=(0.86, 0.68, 0.55), lips=(0.68, 0.36, 0.36), brows=(0.18, 0.13, 0.1),
                hair=(0.12, 0.09, 0.07), iris=(0.42, 0.28, 0.16)),
    ),
}
