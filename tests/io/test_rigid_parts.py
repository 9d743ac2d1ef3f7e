"""Marking a part rigid (issue 14.4): ``--rigid PART`` on pose/animate/show/clean and
:func:`workbench.prepare.parts.mark_rigid`, on song's eyelashes (which follow the lid
unless marked)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.errors import ModelError
from workbench.io import load_model
from workbench.prepare.parts import mark_rigid

LASH = "song_eyeblow_upper-FACES"


@pytest.fixture
def song_files(third_party):
    return (str(third_party("crystal_ttvs", "song.WRL")),
            str(third_party("crystal_ttvs", "song.fdp")))


def _report(runner, tmp_path, args) -> dict:
    rep = tmp_path / "r.json"
    from workbench.cli import app

    res = runner.invoke(app,
                        ["pose", *args, "--fap", "close_t_l_eyelid=512", "--size", "120x90",
                         "-o", str(tmp_path / "p.png"), "--report", str(rep)])
    assert res.exit_code == 0, res.output
    return json.loads(rep.read_text())["parts"]


def test_pose_rigid_keeps_the_lashes_still(song_files, tmp_path):
    wrl, fdp = song_files
    runner = CliRunner()
    free = _report(runner, tmp_path, [wrl, "--points", fdp])
    assert free[LASH]["moved_vertices"] > 0
    held = _report(runner, tmp_path, [wrl, "--points", fdp, "--rigid", LASH])
    assert held[LASH]["moved_vertices"] == 0
    # the skin and the other lashes pose as before
    assert held["song_head-FACES"] == free["song_head-FACES"]
    other = "song_eyeblow_lower-FACES"
    assert held[other] == free[other]


def test_clean_rigid_stores_the_flag(song_files, tmp_path):
    from workbench.cli import app

    wrl, fdp = song_files
    runner = CliRunner()
    res = runner.invoke(app, ["clean", wrl, "--points", fdp, "--rigid", LASH,
                              "-o", str(tmp_path / "s.wrl")])
    assert res.exit_code == 0, res.output
    back = load_model(tmp_path / "s.wrl")
    assert back.parts[LASH].follows == "rigid"
    assert back.parts["song_eyeblow_lower-FACES"].follows != "rigid"
    res = runner.invoke(app, ["info", str(tmp_path / "s.wrl"), "--json"])
    parts = {p["name"]: p for p in json.loads(res.output)["parts"]}
    assert parts[LASH]["follows"] == "head"
    assert parts["song_eyeblow_lower-FACES"]["follows"] == "skin"
    assert "marked rigid: " + LASH in " ".join(back.provenance.notes)


def test_mark_rigid_refuses_unknown_parts_and_the_skin(song_files):
    m = load_model(*song_files)
    assert mark_rigid(m, []) is m
    with pytest.raises(ModelError, match=r"--rigid lashes: .* has no part 'lashes' \(its "
                                         r"parts: song_head-FACES, "):
        mark_rigid(m, ["lashes"])
    with pytest.raises(ModelError, match="the skin cannot be rigid"):
        mark_rigid(m, ["song_head-FACES"])
    with pytest.warns(UserWarning, match="role teeth_lower is moved by FAPs, which it keeps"):
        mark_rigid(m, ["song_teeth_lower-FACES"])
    twice = mark_rigid(m, [LASH, LASH])
    assert twice.parts[LASH].follows == "rigid"
    np.testing.assert_array_equal(twice.parts[LASH].vertices, m.parts[LASH].vertices)


def test_unknown_rigid_part_is_a_clear_cli_error(song_files, tmp_path):
    from workbench.cli import app

    wrl, fdp = song_files
    res = CliRunner().invoke(app, ["pose", wrl, "--points", fdp, "--rigid", "nope",
                                   "-o", str(tmp_path / "p.png"), "--size", "80x60"])
    # the command raises it; facewb's main prints it as "error: ..." and exits 1
    assert isinstance(res.exception, ModelError)
    assert str(res.exception).startswith("--rigid nope: song has no part 'nope'")
