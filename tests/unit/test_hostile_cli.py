"""Issue 13 at the command line: messages printed literally, absurd options refused, and
interrupts (SIGINT, SIGTERM) of a real ``facewb animate`` that leave an existing output as
it was and no temporary file behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from workbench.atomic import atomic_path, atomic_write, remove_stale, temporary_folder
from workbench.cli.core import main

BAD_FAP = Path(__file__).resolve().parents[1] / "data" / "bad" / "fap"


def run_main(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    """``facewb ARGS`` in this process (main() with its error handling): code, stdout, stderr."""
    monkeypatch.setenv("COLUMNS", "200")
    monkeypatch.setattr(sys, "argv", ["facewb", *args])
    with pytest.raises(SystemExit) as exit_:
        main()
    captured = capsys.readouterr()
    return int(exit_.value.code or 0), captured.out, captured.err


def _small_fap(path: Path, last: int = 2) -> Path:
    mask = " ".join("1" if k == 3 else "0" for k in range(1, 69))
    path.write_text(f"2.1 small 25 2\n{mask}\n0 0\n{mask}\n{last} 400\n")
    return path


# -- messages ---------------------------------------------------------------------------------


def test_error_on_line_100_is_printed_literally(monkeypatch, capsys):
    path = BAD_FAP / "line_100.fap"
    code, _, err = run_main(monkeypatch, capsys, "fap-info", str(path))
    assert code == 2
    assert err.strip() == (f"facewb: error: {path}:100: expected a non-negative integer frame "
                           "count as the last header field, found 'one'")
    assert "\U0001f4af" not in err  # ":100:" is not rich's emoji code here


def test_markup_in_a_file_name_and_its_warnings_is_literal(monkeypatch, capsys, tmp_path):
    odd = tmp_path / "[bold]x:1234:"
    odd.mkdir()
    p = _small_fap(odd / "a[red].fap")
    p.write_text(p.read_text().replace("\n0 0\n", "\n0 5000\n", 1))  # outside the range
    code, out, err = run_main(monkeypatch, capsys, "fap-info", str(p))
    assert code == 0, err
    assert out.splitlines()[0].startswith(f"{p}: version 2.1")
    assert f"warning: {p}:3: a value outside the standard's range" in out


def test_paths_that_look_like_markup_are_printed_as_they_are(monkeypatch, capsys, tmp_path):
    """A folder called "[/x]" made rich fail ("closing tag ... doesn't match") after the
    picture was written; a table cell "[b]" vanished."""
    from workbench.cli.core import out

    odd = tmp_path / "[" / "x]:100:"
    code, stdout, err = run_main(monkeypatch, capsys, "render", "generic-a", "--size", "64x48",
                                 "-o", str(odd / "a.png"))
    assert code == 0, err
    assert stdout.strip() == f"wrote {odd / 'a.png'}"
    out.print("[yellow]kept colour[/yellow] [b]part[/b] [bold]x[/bold]")
    assert capsys.readouterr().out.strip() == "kept colour [b]part[/b] x"


def test_json_help_does_not_invite_a_value(monkeypatch, capsys):
    code, out, _ = run_main(monkeypatch, capsys, "fap-info", "--help")
    assert code == 0
    line = next(ln for ln in out.splitlines() if "--json" in ln)
    assert "<bool>" not in line


# -- absurd options ---------------------------------------------------------------------------


@pytest.mark.timeout(60)
def test_huge_render_size_is_refused_before_rendering(monkeypatch, capsys, tmp_path):
    out = tmp_path / "big.png"
    code, _, err = run_main(monkeypatch, capsys, "render", "--size", "100000x100000",
                            "-o", str(out))
    assert code == 2 and "--size 100000x100000: at most 8192 pixels a side" in err
    assert not out.exists()


@pytest.mark.parametrize("value, fragment", [
    ("open_jaw=1e308", "--fap open_jaw=1e308: give a finite value within 100x"),
    ("open_jaw=nan", "--fap open_jaw=nan: give a finite value"),
    ("nose=1", "--fap nose=1: unknown FAP 'nose'"),
])
def test_absurd_fap_options_are_refused(monkeypatch, capsys, tmp_path, value, fragment):
    code, _, err = run_main(monkeypatch, capsys, "pose", "--fap", value,
                            "-o", str(tmp_path / "p.png"))
    assert code == 2 and fragment in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps", ["1e300", "1e-300", "0"])
def test_absurd_fps_option_is_refused(monkeypatch, capsys, tmp_path, fps):
    code, _, err = run_main(monkeypatch, capsys, "animate", "generic-a",
                            str(_small_fap(tmp_path / "s.fap")), "--fps", fps,
                            "-o", str(tmp_path / "o.mp4"))
    assert code == 2 and "--fps" in err and "frame rate between 0.1 and 1000" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.fap"]


# -- stale temporaries ------------------------------------------------------------------------


def test_a_killed_writers_temporary_is_removed_by_the_next_write(tmp_path):
    target = tmp_path / "out.mp4"
    target.write_bytes(b"old")
    # a writer killed outright (SIGKILL): its temporary stays behind, unlocked
    script = ("import os, signal, sys\nfrom workbench.atomic import atomic_path\n"
              "with atomic_path(sys.argv[1]) as tmp:\n    tmp.write_bytes(b'half')\n"
              "    os.kill(os.getpid(), signal.SIGKILL)\n")
    res = subprocess.run([sys.executable, "-c", script, str(target)], timeout=120)
    assert res.returncode == -signal.SIGKILL
    stale = [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
    assert len(stale) == 1 and target.read_bytes() == b"old"
    with atomic_path(target) as tmp:
        tmp.write_bytes(b"new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.mp4"]
    assert target.read_bytes() == b"new"


def test_a_temporary_being_written_is_left_alone(tmp_path):
    target = tmp_path / "notes.txt"
    with atomic_write(target) as fh:  # still open, so still locked
        fh.write("in progress")
        temp = next(p for p in tmp_path.iterdir() if p.name.startswith(".notes.txt."))
        assert remove_stale(tmp_path, ".notes.txt.", ".part") == []
        assert temp.exists()
        with atomic_write(target) as other:  # a second writer of the same target
            other.write("second")
        assert temp.exists()
    assert target.read_text() == "in progress"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_a_killed_runs_frame_folder_is_removed_by_the_next_run(tmp_path):
    target = tmp_path / "frames"
    script = ("import os, signal, sys\nfrom workbench.atomic import temporary_folder\n"
              "with temporary_folder(sys.argv[1]) as tmp:\n"
              "    (tmp / 'frame_00000.png').write_bytes(b'half')\n"
              "    os.kill(os.getpid(), signal.SIGKILL)\n")
    res = subprocess.run([sys.executable, "-c", script, str(target)], timeout=120)
    assert res.returncode == -signal.SIGKILL
    [stale] = [p for p in tmp_path.iterdir() if p.name.startswith(".frames.")]
    with temporary_folder(target) as live:
        assert not stale.exists() and live.is_dir()
        with temporary_folder(target) as other:  # a second run beside the first
            assert live.exists() and other != live
    assert list(tmp_path.iterdir()) == []


def test_only_names_of_the_targets_temporaries_are_touched(tmp_path):
    keep = [tmp_path / ".out.mp4", tmp_path / ".out.backup.mp4", tmp_path / "out.abcdefgh.mp4"]
    for p in keep:
        p.write_bytes(b"x")
    gone = tmp_path / ".out.abcd1234.mp4"
    gone.write_bytes(b"x")
    assert remove_stale(tmp_path, ".out.", ".mp4") == [gone]
    assert all(p.exists() for p in keep)


# -- interrupts of a real animate -------------------------------------------------------------


@pytest.mark.timeout(600)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_animate_keeps_the_old_video_and_no_temporary(tmp_path, sig):
    """A long (80 s) stream: the run is stopped while ffmpeg is writing its temporary."""
    fap = _small_fap(tmp_path / "long.fap", last=2000)
    target = tmp_path / "out.mp4"
    target.write_bytes(b"the old video")
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow",
               NUMBA_NUM_THREADS="1", COLUMNS="200")
    proc = subprocess.Popen(
        [sys.executable, "-m", "workbench.cli", "animate", "generic-a", str(fap), "-o",
         str(target), "--size", "96x64"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 500
        while time.monotonic() < deadline and proc.poll() is None:
            temps = [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]
            if temps and temps[0].stat().st_size > 0:  # frames are being encoded
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(sig)
        sent = time.monotonic()
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert time.monotonic() - sent < 30  # promptly, not after the 2000 frames
    assert proc.returncode == 128 + sig, err
    assert f"facewb: interrupted by {signal.Signals(sig).name}" in err
    assert target.read_bytes() == b"the old video"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long.fap", "out.mp4"]


def test_info_keeps_long_part_names_whole_at_80_columns(monkeypatch, capsys, tmp_path):
    name = "a_rather_long_part_name_from_a_modeller"
    p = tmp_path / "parts.obj"
    p.write_text(f"g {name}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
                 "g other\nv 5 0 0\nv 6 0 0\nv 5 1 0\nf 4 5 6\n")
    monkeypatch.setattr(sys, "argv", ["facewb", "info", str(p)])
    monkeypatch.setenv("COLUMNS", "80")
    with pytest.raises(SystemExit) as exit_:
        main()
    out = capsys.readouterr().out
    assert exit_.value.code in (0, None)
    assert name in out and "…" not in out
    assert max(len(line) for line in out.splitlines()) <= 80


def test_animate_counts_the_pictures_it_plays_not_the_header(monkeypatch, capsys, tmp_path):
    # frames 0 and 10 with a header saying 2: the gap is held in time, 11 pictures are played,
    # and the progress bar is told 11
    import workbench.view.render as render

    seen: dict[str, int] = {}

    def fake_animate(rig, frames, output, *, n_frames=None, **_):
        seen["n_frames"], seen["played"] = n_frames, sum(1 for _ in frames)
        Path(output).write_bytes(b"")

    monkeypatch.setattr(render, "animate", fake_animate)
    fap = _small_fap(tmp_path / "gap.fap", last=10)
    code, out, err = run_main(monkeypatch, capsys, "animate", "generic-a", str(fap),
                              "-o", str(tmp_path / "gap.mp4"))
    assert code == 0, err
    assert seen == {"n_frames": 11, "played": 11}
    assert "(11 frames at 25 fps)" in out
