"""Calibration targets from files (workbench.io.targets).

Oracle: the model the files were written from — its feature-point positions
are the targets, whichever file carries them.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from synthetic import blob_model

from workbench.errors import FeaturePointError, WorkbenchError
from workbench.io import save_model
from workbench.io.points import write_points
from workbench.io.targets import read_targets, targets_of_model


@pytest.fixture(scope="module")
def model():
    return blob_model()


def same_points(got, model):
    assert set(got) == set(model.feature_points)
    for i, p in got.items():
        np.testing.assert_allclose(p, model.position(i), rtol=0, atol=1e-9 * model.size)


def test_point_file_gives_its_positions_without_a_mesh(model, tmp_path):
    path = tmp_path / "blob.fp.json"
    write_points(model, path)
    source = read_targets(path)
    same_points(source.points, model)
    assert source.model is None and source.surface is None and source.units is None
    assert source.description == str(path)


def test_mesh_file_gives_its_points_and_its_skin(model, tmp_path):
    written = save_model(model, tmp_path / "blob.wrl")
    source = read_targets(written[0])
    same_points(source.points, model)
    V, F = source.surface
    assert len(V) == model.skin.n_vertices and len(F) == len(model.skin.faces)
    assert source.units == model.units


def test_model_targets_name_the_model(model):
    source = targets_of_model(model)
    same_points(source.points, model)
    assert source.description == "blob" and source.model is model


def test_bad_target_files_are_named(model, tmp_path):
    with pytest.raises(WorkbenchError, match="nothing.fp.json: no such file"):
        read_targets(tmp_path / "nothing.fp.json")
    fdp = tmp_path / "face.fdp"
    fdp.write_text("<?xml version='1.0'?>\n<xfdp><head><source>"
                   "<entity alias='Rest' category='Face'><mesh file='face.wrl'/></entity>"
                   "</source></head></xfdp>\n")
    with pytest.raises(WorkbenchError, match="face.fdp: an .fdp holds vertex indices"):
        read_targets(fdp)
    partial = tmp_path / "p.fp.json"
    write_points(model, partial)
    doc = json.loads(partial.read_text())
    first = doc["points"][0]
    del first["position"]
    partial.write_text(json.dumps(doc))
    with pytest.raises(FeaturePointError, match=f"p.fp.json: points {first['id']} have no "
                                                "position"):
        read_targets(partial)
