"""Co-articulation: timed mouth-shape targets -> FAP tracks sampled at the frame rate.

Two ways to join the targets of consecutive units:

* :func:`dominance_blend`, Cohen and Massaro's dominance model (coarticulation.md §1): every
  segment ``s`` has, per FAP ``p``, a target ``T_sp`` and a dominance
  ``D_sp(t) = alpha_sp * exp(-theta_sp * |tau|)`` with ``tau = t_centre_s - t`` (``theta``
  for ``tau >= 0`` is the anticipation rate, for ``tau < 0`` the carry-over rate), and the
  track is ``F_p(t) = sum_s D_sp T_sp / sum_s D_sp``. Short segments undershoot, lingual
  consonants take the neighbouring vowels' rounding, ``h`` takes the next vowel's shape.
  A pause dominates its whole interval (``tau`` is the distance to it) with a weight that
  grows with its length (:func:`pause_weight`), so long pauses relax to the neutral face
  and short ones barely show.
* :func:`linear_ramps`, the plain mode for comparison: straight lines between the targets
  placed at the segment centres (pauses hold neutral over their interval), every target
  reached, no co-articulation (Crystal TTVS's scheme, coarticulation.md §3).

Neither closes the lips reliably for a fast /p b m/: :func:`apply_closure` then forces the
lip FAPs to a model's closed-lips values at every bilabial centre (the frame nearest to it
at least), fading back over :data:`CLOSURE_FADE_MS` on each side.

Times are in ms, FAP values in FAPU (AU for angles), arrays indexed by FAP number (69
columns, 0-2 unused) like :class:`workbench.animation.fap.FapFrame` values.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from workbench.errors import ParseError
from workbench.speech.tables import DATA, number, read_rows

#: FAP slots of a value row (index = FAP number).
SLOTS = 69

#: FAP channels of the co-articulation parameters: which FAPs each controls.
CHANNELS: dict[str, tuple[int, ...]] = {
    "open": (4, 5, 8, 9, 10, 11, 51, 52, 55, 56, 57, 58),
    "jaw": (3, 14, 15, 18),
    "width": (6, 7, 12, 13, 53, 54, 59, 60),
    "protrusion": (16, 17),
    "tongue": (43, 44, 45, 46, 47),
}
#: Every FAP speech drives, ascending.
SPEECH_FAPS: tuple[int, ...] = tuple(sorted(f for fs in CHANNELS.values() for f in fs))

#: Segments farther than this from a frame are left out of its blend (ms): their
#: dominance there is below exp(-0.03 * 300) ~ 1e-4 of a vowel's.
WINDOW_MS = 300.0
#: A pause this long (ms, about 3 frames at 25 fps) or longer pulls to neutral with its full
#: dominance; shorter ones with less (:func:`pause_weight`).
PAUSE_FULL_MS = 120.0
#: Beyond the half frame around a bilabial centre, the closure fades out over this (ms).
CLOSURE_FADE_MS = 30.0

FILE = "coarticulation.csv"
COLUMNS = ("class", "channel", "alpha", "theta_before", "theta_after")


@dataclass(frozen=True)
class Dominance:
    """Per-FAP dominance parameters of one co-articulation class.

    Attributes
    ----------
    alpha, theta_before, theta_after
        (69,) arrays: magnitude, anticipation rate and carry-over rate (1/ms) per FAP
        (0 where the class says nothing: FAPs outside :data:`SPEECH_FAPS`).
    """

    alpha: np.ndarray
    theta_before: np.ndarray
    theta_after: np.ndarray


@functools.cache
def dominance_table() -> dict[str, Dominance]:
    """The co-articulation classes of ``data/coarticulation.csv``.

    Raises
    ------
    ParseError
        Malformed file: unknown channel, non-positive number, a class missing a channel.
    """
    raw: dict[str, dict[str, tuple[float, float, float]]] = {}
    for line, r in read_rows(FILE, COLUMNS):
        if r["channel"] not in CHANNELS:
            raise ParseError(DATA + FILE, line, f"a channel ({', '.join(CHANNELS)})",
                             r["channel"])
        vals = tuple(number(FILE, line, r[k], f"a positive {k}")
                     for k in ("alpha", "theta_before", "theta_after"))
        if not all(np.isfinite(v) and v > 0 for v in vals):
            raise ParseError(DATA + FILE, line, "positive finite alpha and theta",
                             ",".join(r[k] for k in COLUMNS[2:]))
        raw.setdefault(r["class"], {})[r["channel"]] = vals  # type: ignore[assignment]
    out = {}
    for klass, channels in raw.items():
        missing = sorted(set(CHANNELS) - set(channels))
        if missing:
            raise ParseError(DATA + FILE, None, f"class {klass!r} with every channel",
                             "missing " + ", ".join(missing))
        arrays = np.zeros((3, SLOTS))
        for ch, vals in channels.items():
            arrays[:, list(CHANNELS[ch])] = np.array(vals)[:, None]
        for a in arrays:
            a.setflags(write=False)
        out[klass] = Dominance(*arrays)
    return out


@dataclass(frozen=True, eq=False)
class Segment:
    """A mouth-shape target held over a time span.

    Attributes
    ----------
    start_ms, end_ms
        The span, ms.
    target
        (69,) FAP values of the shape (FAPU / AU).
    dominance
        Its class's :class:`Dominance`.
    plateau
        Dominate the whole span (pauses), not just the centre.
    weight
        Factor on ``alpha`` (:func:`pause_weight` for pauses, 1 otherwise).
    """

    start_ms: float
    end_ms: float
    target: np.ndarray
    dominance: Dominance
    plateau: bool = False
    weight: float = 1.0

    @property
    def centre_ms(self) -> float:
        return 0.5 * (self.start_ms + self.end_ms)


def pause_weight(duration_ms: float) -> float:
    """Dominance factor of a pause: ``min(1, duration / PAUSE_FULL_MS) ** 2``.

    The word boundaries espeak-ng leaves between syllables (a frame or less) then barely
    move the mouth, while a comma or a full stop relaxes it to neutral: the mouth closes
    only in pauses of about 3 frames or more.
    """
    return min(1.0, max(0.0, duration_ms) / PAUSE_FULL_MS) ** 2


def frame_times(duration_ms: float, fps: float) -> np.ndarray:
    """Presentation times of the frames of ``duration_ms`` at ``fps``: ``k * 1000 / fps``.

    ``round(duration * fps)`` frames (at least one), so that the video lasts as long as
    the audio to within half a frame.
    """
    n = max(1, int(round(duration_ms * fps / 1000.0)))
    return np.arange(n) * (1000.0 / fps)


def _tau(seg: Segment, t: np.ndarray) -> np.ndarray:
    """Signed time from ``t`` to the segment's centre (a pause: to its interval), ms."""
    if seg.plateau:
        return np.where(t < seg.start_ms, seg.start_ms - t,
                        np.where(t > seg.end_ms, seg.end_ms - t, 0.0))
    return seg.centre_ms - t


def dominance_blend(segments: Sequence[Segment], times_ms: np.ndarray) -> np.ndarray:
    """Cohen-Massaro dominance-weighted mean of the segment targets.

    Parameters
    ----------
    segments
        Timed targets in any order.
    times_ms
        (n,) sample times, ascending, ms.

    Returns
    -------
    numpy.ndarray
        (n, 69) FAP values; 0 (neutral) where no segment lies within :data:`WINDOW_MS`
        or no segment has dominance over a FAP.
    """
    t = np.asarray(times_ms, dtype=np.float64)
    num = np.zeros((len(t), SLOTS))
    den = np.zeros((len(t), SLOTS))
    for seg in segments:
        lo = np.searchsorted(t, seg.start_ms - WINDOW_MS)
        hi = np.searchsorted(t, seg.end_ms + WINDOW_MS, side="right")
        if lo >= hi:
            continue
        tau = _tau(seg, t[lo:hi])[:, None]
        d = seg.dominance
        theta = np.where(tau >= 0, d.theta_before, d.theta_after)
        D = (seg.weight * d.alpha) * np.exp(-theta * np.abs(tau))
        num[lo:hi] += D * seg.target
        den[lo:hi] += D
    out = np.zeros_like(num)
    np.divide(num, den, out=out, where=den > 0)
    return out


def linear_ramps(segments: Sequence[Segment], times_ms: np.ndarray) -> np.ndarray:
    """Plain mode: piecewise-linear tracks through every target, no co-articulation.

    Each segment's target sits at its centre (a pause holds it from its start to its
    end); between those key times the values change linearly, and they are held
    before the first key and after the last.

    Parameters
    ----------
    segments
        Timed targets.
    times_ms
        (n,) sample times, ms.

    Returns
    -------
    numpy.ndarray
        (n, 69) FAP values.
    """
    t = np.asarray(times_ms, dtype=np.float64)
    keys: list[tuple[float, np.ndarray]] = []
    for seg in sorted(segments, key=lambda s: s.start_ms):
        if seg.plateau:
            keys += [(seg.start_ms, seg.target), (seg.end_ms, seg.target)]
        else:
            keys.append((seg.centre_ms, seg.target))
    if not keys:
        return np.zeros((len(t), SLOTS))
    kt = np.array([k for k, _ in keys])
    kv = np.array([v for _, v in keys])
    # strictly increasing key times for np.interp (a pause end can equal the next start)
    kt = kt + 1e-9 * np.arange(len(kt))
    return np.stack([np.interp(t, kt, kv[:, f]) for f in range(SLOTS)], axis=1)


def closure_weights(centres_ms: Sequence[float], times_ms: np.ndarray, fps: float
                    ) -> np.ndarray:
    """How much each frame is pulled to closed lips by the bilabials around it.

    1 within half a frame period of a bilabial centre (so the frame nearest to every
    centre is closed), then a Gaussian fade of :data:`CLOSURE_FADE_MS`; the strongest
    bilabial wins.

    Returns
    -------
    numpy.ndarray
        (n,) weights in [0, 1].
    """
    t = np.asarray(times_ms, dtype=np.float64)
    half = 500.0 / fps
    w = np.zeros(len(t))
    for c in centres_ms:
        beyond = np.maximum(np.abs(t - c) - half, 0.0)
        w = np.maximum(w, np.exp(-((beyond / CLOSURE_FADE_MS) ** 2)))
    return w


def apply_closure(values: np.ndarray, weights: np.ndarray, closed: np.ndarray,
                  closed_mask: np.ndarray) -> np.ndarray:
    """Blend the lip FAPs towards closed lips: ``(1 - w) F + w C`` on ``closed_mask``.

    Parameters
    ----------
    values
        (n, 69) FAP tracks.
    weights
        (n,) closure weights (:func:`closure_weights`).
    closed, closed_mask
        (69,) the model's closed-lips values and which FAPs they set.

    Returns
    -------
    numpy.ndarray
        A new (n, 69) array.
    """
    out = np.array(values, dtype=np.float64)
    cols = np.flatnonzero(closed_mask)
    w = np.asarray(weights)[:, None]
    out[:, cols] = (1.0 - w) * out[:, cols] + w * closed[cols]
    return out
