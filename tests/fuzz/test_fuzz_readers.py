"""Fuzzing every reader: seeded mutations of real files end in a clear error or a valid result.

Each seed is a real file from ``../shared/data/third_party`` (or, for formats no real file
here is in, PLY and STL, the real MediaPipe face mesh written in that format). Every case
applies 1-3 mutations (:mod:`fuzzcases`: byte flips, truncation, NaN/huge/odd numbers in
place of a value, duplicated and deleted lines, binary garbage, 20000-character lines) and
reads the result. It must either be refused with a :class:`~workbench.errors.WorkbenchError`
naming the file, or give a model / stream / feature points that hold together (finite
coordinates, faces inside their part, FAP values within what the reader promises). Any
other exception, or a read that does not end (``pytest-timeout``), fails the test with the
seed, the case number and the mutations, enough to replay it.

``FACEWB_FUZZ_CASES`` (default 6 per seed, see ``make fuzz``) sets how many cases run.
"""

from __future__ import annotations

import struct
import warnings
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from fuzzcases import CASES, check_model, check_points, mutate, run_case
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sharedpaths import shared_path

from workbench.animation.fap import REFUSE_FACTOR, max_gap_frames, standard_extent
from workbench.animation.fapfile import read_fap
from workbench.errors import ParseError, WorkbenchError
from workbench.io import load_model
from workbench.io.greta import read_greta_points
from workbench.io.points import read_points
from workbench.io.xface_fdp import read_fdp

pytestmark = pytest.mark.timeout(300)


def _third_party(*parts: str) -> Path:
    return shared_path("data", "third_party", *parts)


def check_stream(seq) -> None:
    """A stream that was read: finite values within the refusal limit, numbers increasing,
    gaps no longer than the reader allows."""
    limit = REFUSE_FACTOR * standard_extent()
    numbers = [f.number for f in seq]
    assert all(b > a for a, b in zip(numbers, numbers[1:], strict=False))
    assert all(b - a <= max_gap_frames(seq.header.fps) for a, b in
               zip(numbers, numbers[1:], strict=False))
    for f in seq:
        assert np.isfinite(f.values).all() and (np.abs(f.values) <= limit).all(), f.number


# -- seeds ------------------------------------------------------------------------------------


@cache
def _mediapipe():
    return load_model(_third_party("mediapipe", "canonical_face_model.obj"))


@cache
def _song():
    return load_model(_third_party("crystal_ttvs", "song.WRL"), points=None)


@cache
def _greta():
    return load_model(_third_party("greta_cpp", "greta_vertices.vtx"))


@cache
def _generic_a():
    from workbench.datasets import resolve_model

    return resolve_model("generic-a", None)


def _ascii_ply(model) -> bytes:
    V, F = model.skin.vertices, model.skin.faces
    head = (f"ply\nformat ascii 1.0\nelement vertex {len(V)}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {len(F)}\n"
            "property list uchar int vertex_indices\nend_header\n")
    rows = [" ".join(f"{c:.6g}" for c in v) for v in V] + [f"3 {a} {b} {c}" for a, b, c in F]
    return (head + "\n".join(rows) + "\n").encode()


def _binary_ply(model) -> bytes:
    V, F = model.skin.vertices, model.skin.faces
    head = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(V)}\n"
            "property float x\nproperty float y\nproperty float z\n"
            f"element face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    body = V.astype("<f4").tobytes() + b"".join(
        struct.pack("<B3i", 3, *map(int, f)) for f in F)
    return head.encode() + body


def _binary_stl(model) -> bytes:
    V, F = model.skin.vertices, model.skin.faces
    out = [b"facewb fuzz seed".ljust(80, b" "), struct.pack("<I", len(F))]
    for f in F:
        out.append(struct.pack("<3f", 0, 0, 1) + V[f].astype("<f4").tobytes() + b"\0\0")
    return b"".join(out)


def _ascii_stl(model) -> bytes:
    V, F = model.skin.vertices, model.skin.faces
    rows = ["solid seed"]
    for f in F:
        rows += ["facet normal 0 0 1", "outer loop"]
        rows += [f"vertex {x:.6g} {y:.6g} {z:.6g}" for x, y, z in V[f]]
        rows += ["endloop", "endfacet"]
    return ("\n".join([*rows, "endsolid seed"]) + "\n").encode()


def _vrml(model) -> bytes:
    import tempfile

    from workbench.io.vrml import write_vrml

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "seed.wrl"
        write_vrml(model, p)
        return p.read_bytes()


def _file(*parts: str) -> Callable[[], bytes]:
    return lambda: _third_party(*parts).read_bytes()


Reader = Callable[[Path], object]

#: seed name -> (file suffix, bytes of the seed, reader, check of a result, big seed?)
SEEDS: dict[str, tuple[str, Callable[[], bytes], Reader, Callable, bool]] = {
    "xface-joy.fap": (".fap", _file("xface", "joy.fap"), read_fap, check_stream, False),
    "vreng-jag.fap": (".fap", _file("vreng", "jag.fap"), read_fap, check_stream, False),
    "semaine-example2.fap": (".fap", _file("semaine", "example2.fap"), read_fap, check_stream,
                             False),
    "greta-bari21_1.fap": (".fap", _file("greta_cpp", "bari21_1.fap"), read_fap, check_stream,
                           True),
    "crystal-7_basic_emotion.fap": (".fap", _file("crystal_ttvs", "7_basic_emotion.fap"),
                                    read_fap, check_stream, False),
    "mediapipe.obj": (".obj", _file("mediapipe", "canonical_face_model.obj"), load_model,
                      check_model, False),
    "eos-sfm.obj": (".obj", _file("eos_sfm", "sfm_reference.obj"), load_model, check_model,
                    False),
    "mediapipe.wrl": (".wrl", lambda: _vrml(_mediapipe()), load_model, check_model, False),
    "song.wrl": (".wrl", _file("crystal_ttvs", "song.WRL"), load_model, check_model, True),
    "mediapipe-ascii.ply": (".ply", lambda: _ascii_ply(_mediapipe()), load_model, check_model,
                            False),
    "mediapipe-binary.ply": (".ply", lambda: _binary_ply(_mediapipe()), load_model,
                             check_model, False),
    "mediapipe-binary.stl": (".stl", lambda: _binary_stl(_mediapipe()), load_model,
                             check_model, False),
    "mediapipe-ascii.stl": (".stl", lambda: _ascii_stl(_mediapipe()), load_model, check_model,
                            False),
    "candide3.wfm": (".wfm", _file("candide3", "candide3.wfm"), load_model, check_model, False),
    "greta.vtx": (".vtx", _file("greta_cpp", "greta_vertices.vtx"), load_model, check_model,
                  True),
    "song.fdp": (".fdp", _file("crystal_ttvs", "song.fdp"), lambda p: read_fdp(p, _song()),
                 check_points, False),
    "greta_FDPs.txt": ("_FDPs.txt", _file("greta_cpp", "greta_FDPs.txt"),
                       lambda p: read_greta_points(p, _greta()), check_points, False),
    "generic-a.fp.json": (".fp.json", lambda: (Path(__file__).parents[2] / "datasets" /
                                               "generic-a" / "generic-a.fp.json").read_bytes(),
                          lambda p: read_points(p, _generic_a()), check_points, False),
}


def _cases(big: bool) -> int:
    return max(1, CASES // 6) if big else CASES


@pytest.mark.parametrize("seed_name", sorted(SEEDS))
def test_mutated_real_files_are_read_or_refused_clearly(seed_name, tmp_path):
    suffix, seed_bytes, read, check, big = SEEDS[seed_name]
    data = seed_bytes()
    # the seed itself reads (otherwise its mutations prove nothing)
    seed_path = tmp_path / f"seed{suffix}"
    seed_path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check(read(seed_path))
    failures = []
    outcomes = {"ok": 0, "refused": 0}
    for case in range(_cases(big)):
        mutated, applied = mutate(data, seed_name, case)
        path = tmp_path / f"case{case}{suffix}"
        path.write_bytes(mutated)
        print(f"{seed_name} case {case}: {applied}")  # shown if the case hangs
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                outcomes[run_case(path, read, check)] += 1
        except Exception as exc:  # noqa: BLE001 - every other exception is the finding
            failures.append(f"{seed_name} case {case} {applied}: {type(exc).__name__}: "
                            f"{str(exc)[:200]}")
        path.unlink()
    assert not failures, "\n".join(failures)
    assert sum(outcomes.values()) == _cases(big)


# -- hypothesis: token soup in the lines whose regexes used to backtrack -----------------------

_TOKENS = st.sampled_from(["0", "1234", "12x", "1e5", "-3.5", "nan", "1e999", ".", "1_0",
                           "\x00", "\x1f", "9" * 30, "+", "e"])


def _mask(n: int) -> str:
    return " ".join("1" if 3 <= k < 3 + n else "0" for k in range(1, 69))


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tokens=st.lists(_TOKENS, min_size=1, max_size=40))
def test_fap_value_lines_of_any_tokens(tmp_path, tokens):
    n = min(len(tokens), 66)
    p = tmp_path / "soup.fap"
    p.write_text(f"2.1 soup 25 1\n{_mask(n)}\n0 {' '.join(tokens[:n])}\n", encoding="utf-8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            seq = read_fap(p)
        except ParseError as exc:
            assert str(exc).startswith(f"{p}:3: ")
            return
    check_stream(seq)


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tokens=st.lists(_TOKENS, min_size=3, max_size=6))
def test_obj_vertex_lines_of_any_tokens(tmp_path, tokens):
    p = tmp_path / "soup.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv " + " ".join(tokens) + "\nf 1 2 3\n", encoding="utf-8")
    try:
        model = load_model(p)
    except ParseError as exc:
        assert str(exc).startswith(f"{p}:3: ")
        return
    except WorkbenchError as exc:  # e.g. a 30-digit coordinate: an absurd extent
        assert str(exc).startswith(f"{p}: ")
        return
    check_model(model)
