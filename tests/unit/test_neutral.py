"""The neutral-face report of `facewb info` (issue 14.7), on hand-moved points and real heads."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from workbench.datasets import resolve_model
from workbench.model import FeaturePoint
from workbench.prepare.neutral import neutral_report

RULES = ["gaze along +z", "lids tangent to the iris", "lips touching", "teeth closed",
         "tongue tip between the teeth"]


def _by_rule(model) -> dict[str, tuple[str, str]]:
    return {c.rule: (c.status, c.detail) for c in neutral_report(model)}


def _moved(model, fp_id: str, delta) -> object:
    """``model`` with a free copy of ``fp_id`` moved by ``delta`` (model units)."""
    fps = dict(model.feature_points)
    fps[fp_id] = FeaturePoint(fp_id, None, None, model.position(fp_id) + np.asarray(delta))
    return model.with_feature_points(fps)


def test_generic_face_report_and_what_moves_each_rule_off():
    m = resolve_model("generic-a")
    r = _by_rule(m)
    assert list(r) == RULES
    for rule in ("gaze along +z", "lids tangent to the iris", "lips touching"):
        assert r[rule][0] == "holds", (rule, r[rule])
    # oracle: move one point by a known amount and read it back in the detail
    opened = _by_rule(_moved(m, "2.3", [0, -6.0, 0]))["lips touching"]
    gap = np.linalg.norm(m.position("2.2") - m.position("2.3") + [0, 6.0, 0])
    assert opened[0] == "off" and f"{gap:.3g} mm apart" in opened[1]
    tip = m.position("9.11") + [0.0, -0.9, -2.2]
    placed = _moved(m, "6.1", tip - m.position("6.1"))
    assert "2.2 mm behind and 0.9 below" in _by_rule(placed)["tongue tip between the teeth"][1]
    gaze = _by_rule(_moved(m, "3.5", [5.0, 0, 0]))["gaze along +z"]
    assert gaze[0] == "off" and "left" in gaze[1]


def test_missing_points_are_not_checkable():
    m = resolve_model("generic-b")
    bare = m.with_feature_points({k: v for k, v in m.feature_points.items()
                                  if not k.startswith(("6.", "9."))})
    r = _by_rule(bare)
    assert r["teeth closed"] == ("not checkable", "needs feature point(s) 9.10, 9.11")
    assert r["tongue tip between the teeth"][0] == "not checkable"


def test_info_json_reports_neutral_texture_and_follows(third_party):
    from workbench.cli import app

    runner = CliRunner()
    for model in ("generic-a", "generic-b", str(third_party("crystal_ttvs", "song.WRL"))):
        res = runner.invoke(app, ["info", model, "--json"])
        assert res.exit_code == 0, res.output
        d = json.loads(res.output)
        assert [c["rule"] for c in d["neutral"]] == RULES
        assert {c["status"] for c in d["neutral"]} <= {"holds", "off", "not checkable"}
        for p in d["parts"]:
            assert "texture" in p and p["follows"]
        if model.endswith("song.WRL"):
            parts = {p["name"]: p for p in d["parts"]}
            assert parts["song_head-FACES"]["texture"] == "front.tga"
            assert parts["song_eyeblow_upper-FACES"]["follows"] == "skin"
            assert parts["song_teeth_lower-FACES"]["follows"] == "jaw"
            n = {c["rule"]: c["status"] for c in d["neutral"]}
            assert n["teeth closed"] == "not checkable"  # song.fdp has no 9.10/9.11
        else:
            assert all(p["texture"] is None for p in d["parts"])


@pytest.mark.parametrize("name", ["generic-a", "generic-b"])
def test_our_faces_are_neutral_by_every_rule(name):
    # the generator places the tongue tip at the teeth's boundary (issue 14.7): every rule
    # holds, and the tip's detail is what the generator built (bite height: 0.15 mm above
    # 9.11, i.e. half the 0.3 mm between the cutting edges; 1.3 mm incisor edge + 0.1 mm)
    m = resolve_model(name)
    r = _by_rule(m)
    assert all(status == "holds" for status, _ in r.values()), r
    d = m.position("6.1") - m.position("9.11")
    assert d[1] == pytest.approx(0.15) and d[2] == pytest.approx(-1.4)
    assert r["tongue tip between the teeth"][1] == \
        "6.1 is 1.4 mm behind and 0.15 above the lower incisal edge 9.11"


def test_tongue_detail_says_in_front_and_above():
    m = resolve_model("generic-a")
    ahead = _moved(m, "6.1", m.position("9.11") + [0.0, 0.5, 2.0] - m.position("6.1"))
    status, detail = _by_rule(ahead)["tongue tip between the teeth"]
    assert status == "off" and detail == ("6.1 is 2 mm in front of and 0.5 above the lower "
                                          "incisal edge 9.11")
