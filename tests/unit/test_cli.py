"""The ``facewb`` command end to end, as a user runs it (subprocess)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BAD_FAP = REPO / "tests" / "data" / "bad" / "fap"


def facewb(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, COLUMNS="200", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    return subprocess.run(
        [sys.executable, "-m", "workbench.cli", *args],
        capture_output=True, text=True, env=env, cwd=cwd, timeout=300,
    )


def assert_clean_error(res: subprocess.CompletedProcess, *fragments: str) -> None:
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    line = res.stderr.strip()
    assert line.startswith("facewb: error:"), line
    for f in fragments:
        assert f in line


def test_standard_faps_json():
    res = facewb("standard", "faps", "--json")
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert len(rows) == 68
    keys = {"number", "name", "units", "direction", "positive_motion", "group", "fp", "quant_step"}
    assert keys <= set(rows[0])
    assert rows[2]["name"] == "open_jaw" and rows[2]["fp"] == "2.1"


@pytest.mark.parametrize("table,count", [("points", 84), ("fapu", 6), ("visemes", 15),
                                         ("expressions", 7)])
def test_standard_tables(table, count):
    res = facewb("standard", table, "--json")
    assert res.returncode == 0, res.stderr
    assert len(json.loads(res.stdout)) == count
    assert facewb("standard", table).returncode == 0


def test_fap_info_json_on_generated_file(tmp_path):
    from workbench.animation.fap import FapStream, frame_from_values
    from workbench.animation.fapfile import write_fap

    path = tmp_path / "two.fap"
    frames = [frame_from_values({"open_jaw": 100 * k, 19: -5}, number=k) for k in range(3)]
    write_fap(path, FapStream("2.1", "two", 25.0, 3), frames)
    res = facewb("fap-info", str(path), "--json")
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert (d["version"], d["fps"], d["n_frames"], d["masked"]) == ("2.1", 25.0, 3, [3, 19])
    assert facewb("fap-info", str(path)).returncode == 0


def test_malformed_fap_is_one_line_exit_2():
    res = facewb("fap-info", str(BAD_FAP / "value_nan.fap"))
    assert_clean_error(res, "value_nan.fap:")


def test_missing_model_file_is_one_line_exit_2(tmp_path):
    assert_clean_error(facewb("info", str(tmp_path / "nope.wrl")), "nope.wrl")
    assert_clean_error(facewb("info", "no-such-dataset"), "no-such-dataset")


def test_unknown_format_is_one_line_exit_2(tmp_path):
    f = tmp_path / "face.xyz"
    f.write_text("1 2 3\n")
    assert_clean_error(facewb("info", str(f)), "face.xyz", "unknown mesh format")


def test_bad_render_size(tmp_path):
    res = facewb("render", "-o", str(tmp_path / "x.png"), "--size", "big")
    assert_clean_error(res, "800x600")
    assert not (tmp_path / "x.png").exists()


def test_plugins_json():
    res = facewb("plugins", "--json")
    assert res.returncode == 0, res.stderr
    assert isinstance(json.loads(res.stdout), list)


def test_datasets_lists_generic_faces():
    res = facewb("datasets", "--json")
    assert res.returncode == 0, res.stderr
    names = {d["name"] for d in json.loads(res.stdout)}
    assert {"generic-a", "generic-b"} <= names


def test_info_json_default_model():
    res = facewb("info", "--json")
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert {"parts", "feature_points", "fapu", "constraints"} <= set(d)
    assert {"name", "n_vertices", "n_faces"} <= set(d["parts"][0])
    assert {"defined", "missing"} <= set(d["feature_points"])
    assert {"ES0", "IRISD0", "ENS0", "MNS0", "MW0"} <= set(d["fapu"])
    assert facewb("info").returncode == 0


def test_render_writes_png(tmp_path):
    out = tmp_path / "shot.png"
    res = facewb("render", "-o", str(out), "--size", "320x240", "--view", "side")
    assert res.returncode == 0, res.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["shot.png"]  # no temp file left


def _small_fap(path):
    from workbench.animation.fap import FapStream, frame_from_values
    from workbench.animation.fapfile import write_fap

    frames = [frame_from_values({"open_jaw": 300 * k, "raise_l_cornerlip": 100 * k}, number=k)
              for k in range(3)]
    write_fap(path, FapStream("2.1", "small", 10.0, 3), frames)
    return path


def test_pose_changes_the_picture(tmp_path):
    from workbench.view.render import read_png

    a, b = tmp_path / "neutral.png", tmp_path / "open.png"
    assert facewb("pose", "-o", str(a), "--size", "320x240").returncode == 0
    res = facewb("pose", "--fap", "open_jaw=800", "--expression", "joy", "-o", str(b),
                 "--size", "320x240")
    assert res.returncode == 0, res.stderr
    assert (read_png(a) != read_png(b)).any(axis=-1).sum() > 200


def test_pose_bad_fap_option(tmp_path):
    assert_clean_error(facewb("pose", "--fap", "open_jaw", "-o", str(tmp_path / "x.png")),
                       "--fap")
    assert_clean_error(facewb("pose", "--fap", "no_such_fap=3", "-o", str(tmp_path / "x.png")),
                       "no_such_fap")
    assert not (tmp_path / "x.png").exists()


def test_animate_to_video_and_frames(tmp_path):
    fap = _small_fap(tmp_path / "small.fap")
    video = tmp_path / "out.mp4"
    res = facewb("animate", "generic-a", str(fap), "-o", str(video), "--size", "160x120")
    assert res.returncode == 0, res.stderr
    assert video.stat().st_size > 1000 and video.read_bytes()[4:8] == b"ftyp"
    frames = tmp_path / "frames"
    res = facewb("animate", "generic-a", str(fap), "-o", str(frames), "--size", "160x120")
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in frames.iterdir()) == [f"frame_{k:05d}.png" for k in range(3)]


def test_animate_antialias_option(tmp_path):
    fap = _small_fap(tmp_path / "small.fap")
    shots = {}
    for aa in ("none", "fxaa", "msaa"):
        res = facewb("animate", "generic-a", str(fap), "-o", str(tmp_path / aa), "--size",
                     "160x120", "--antialias", aa)
        assert res.returncode == 0, res.stderr
        shots[aa] = (tmp_path / aa / "frame_00000.png").read_bytes()
    assert len(set(shots.values())) == 3  # three different edge treatments
    res = facewb("animate", "generic-a", str(fap), "-o", str(tmp_path / "x"), "--antialias", "ssaa")
    assert res.returncode != 0 and "ssaa" in res.stderr and "Traceback" not in res.stderr


def test_a_failed_frames_run_leaves_the_folder_as_it_was(tmp_path):
    """Frames go to a temporary folder first: a stream that breaks half-way (a NaN in its
    last frame) leaves the earlier run's frames untouched, and a complete shorter run
    replaces them all (no stale frames mixed in)."""
    fap = _small_fap(tmp_path / "small.fap")
    frames = tmp_path / "frames"
    assert facewb("animate", "generic-a", str(fap), "-o", str(frames),
                  "--size", "160x120").returncode == 0
    (frames / "notes.txt").write_text("mine")
    for k in range(3, 6):  # frames of a longer earlier run
        (frames / f"frame_{k:05d}.png").write_bytes(b"old")
    before = {p.name: p.read_bytes() for p in frames.iterdir()}
    lines = fap.read_text().splitlines()
    broken = tmp_path / "late_nan.fap"
    broken.write_text("\n".join(lines[:-1] + [lines[-1].rsplit(" ", 1)[0] + " nan"]) + "\n")
    res = facewb("animate", "generic-a", str(broken), "-o", str(frames), "--size", "160x120")
    assert_clean_error(res, "late_nan.fap")
    assert {p.name: p.read_bytes() for p in frames.iterdir()} == before
    assert facewb("animate", "generic-a", str(fap), "-o", str(frames),
                  "--size", "160x120").returncode == 0
    assert sorted(p.name for p in frames.iterdir()) == [
        "frame_00000.png", "frame_00001.png", "frame_00002.png", "notes.txt"]
    assert [p for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize("fps", ["0", "-5", "nan", "inf"])
def test_animate_refuses_a_bad_frame_rate(tmp_path, fps):
    fap = _small_fap(tmp_path / "small.fap")
    res = facewb("animate", "generic-a", str(fap), "-o", str(tmp_path / "x.mp4"), "--fps", fps)
    assert_clean_error(res, "--fps")
    assert not (tmp_path / "x.mp4").exists()


def test_output_suffixes_are_checked(tmp_path):
    fap = _small_fap(tmp_path / "small.fap")
    assert_clean_error(facewb("animate", "generic-a", str(fap), "-o", str(tmp_path / "a.avi")),
                       "a.avi", ".avi")
    assert_clean_error(facewb("render", "generic-a", "-o", str(tmp_path / "x.jpg")),
                       "x.jpg", "PNG")
    assert list(tmp_path.iterdir()) == [fap]


def test_errors_stay_on_one_line_in_a_narrow_terminal(tmp_path):
    env = dict(os.environ, COLUMNS="40", VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    res = subprocess.run([sys.executable, "-m", "workbench.cli", "fap-info",
                          str(BAD_FAP / "value_count.fap")],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 2
    assert len(res.stderr.strip().splitlines()) == 1 and "value_count.fap" in res.stderr


def test_show_and_compare_use_the_given_faps(tmp_path):
    out = tmp_path / "x.png"
    res = facewb("compare", "generic-a", "generic-b", "--fap", "raise_l_cornerlip=300",
                 "-o", str(out), "--size", "320x240")
    assert res.returncode == 0, res.stderr
    assert "open_jaw" not in res.stdout and "frame 0" in res.stdout
    res = facewb("show", "generic-a", "--plugin", "fap-displacement", "--fap",
                 "raise_l_cornerlip=300", "-o", str(out), "--size", "320x240")
    assert res.returncode == 0, res.stderr
    assert "open_jaw" not in res.stdout


def test_animate_malformed_fap_leaves_no_output(tmp_path):
    video = tmp_path / "bad.mp4"
    res = facewb("animate", "generic-a", str(BAD_FAP / "value_count.fap"), "-o", str(video))
    assert_clean_error(res, "value_count.fap")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "plugin,extra",
    [
        ("influence-regions", ["--param", "fp=5.3"]),
        ("sibson-weights", ["--param", "field=sum"]),
        ("fap-displacement", ["--param", "fap=open_jaw", "--param", "value=400"]),
        ("geodesic-regions", ["--param", "fp=4.1"]),
        ("cleanup-report", []),
        ("compare-models", ["--with", "generic-b"]),
    ],
)
def test_show_every_builtin_plugin(tmp_path, plugin, extra):
    out = tmp_path / f"{plugin}.png"
    res = facewb("show", "generic-a", "--plugin", plugin, *extra, "-o", str(out),
                 "--size", "320x240")
    assert res.returncode == 0, res.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_show_bad_parameter_is_one_line(tmp_path):
    res = facewb("show", "generic-a", "--plugin", "influence-regions", "--param", "fp=2.99",
                 "-o", str(tmp_path / "x.png"))
    assert_clean_error(res, "parameter fp", "2.99")
    res = facewb("show", "generic-a", "--plugin", "no-such-plugin", "-o", str(tmp_path / "x.png"))
    assert_clean_error(res, "no-such-plugin")
    assert list(tmp_path.iterdir()) == []


def test_compare_command(tmp_path):
    out = tmp_path / "cmp.png"
    res = facewb("compare", "generic-a", "generic-b", "--fap", "open_jaw=512", "-o", str(out),
                 "--size", "480x240")
    assert res.returncode == 0, res.stderr
    assert out.exists()
