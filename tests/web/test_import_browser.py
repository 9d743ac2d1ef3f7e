"""Model import in a real browser: upload a mesh with its points, read the clean-up card,
click Clean; a bad upload shows its error; a model without points still shows.

The ``page`` fixture is conftest.py's; the waiting helpers are browsing.py's, the
defective model uploads.py's.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from browsing import docs_screenshot, view_image, wait_for_change, wait_for_picture
from uploads import defective, upload_files

from workbench.datasets import resolve_model

BAD = Path(__file__).resolve().parents[1] / "data" / "bad"


@pytest.fixture(scope="module")
def upload_dir(tmp_path_factory):
    """face.obj (generic-a with a repeated face, a doubled vertex, an unused vertex) with
    face.fp.json, and bare.obj (the same mesh, no points)."""
    d = tmp_path_factory.mktemp("upload")
    model = resolve_model("generic-a")
    upload_files(defective(model), d)
    bare = d / "bare"
    bare.mkdir()
    (bare / "bare.obj").write_bytes((d / "face.obj").read_bytes())
    return d


def _model_field(page) -> str:
    return page.locator(".v-select:has(#model-select)").inner_text()


def test_import_shows_the_cleanup_card_and_clean_replaces_the_model(page, upload_dir):
    before = view_image(page)
    page.locator("#mesh-upload").set_input_files(str(upload_dir / "face.obj"))
    page.locator("#points-upload").set_input_files(str(upload_dir / "face.fp.json"))
    page.locator("#import-btn").click()
    title = page.locator("#cleanup-title")
    title.wait_for()
    assert "changes to make" in title.inner_text()
    rows = page.locator("#cleanup-rows").inner_text()
    for label in ("duplicate vertices merged", "duplicate faces removed",
                  "unreferenced vertices removed"):
        assert label in rows
    assert "face.obj" in _model_field(page)
    # the fields are emptied: a later import does not reuse these points (issue 18 item 7)
    page.wait_for_function(
        "!document.querySelector('.v-file-input:has(#points-upload)').innerText"
        ".includes('face.fp.json')")
    wait_for_change(page, before)  # the imported model is drawn (new camera framing)
    page.wait_for_function("!document.querySelector('#rig-status')")  # rig built
    docs_screenshot(page, "import")
    page.locator("#clean-btn").click()
    page.locator("#cleanup-title", has_text="nothing to fix").wait_for()
    assert page.locator("#clean-btn").is_disabled()
    page.wait_for_function("!document.querySelector('#rig-status')")
    # the import joined the second-model list too
    page.locator(".v-select:has(#second-model-select) .v-field").click()
    options = page.locator(".v-overlay--active .v-list-item")
    options.first.wait_for()
    assert "face.obj" in options.all_inner_texts()
    page.keyboard.press("Escape")


def test_bad_upload_shows_the_readers_error_and_keeps_the_model(page, upload_dir):
    was = _model_field(page)
    page.locator("#mesh-upload").set_input_files(str(BAD / "obj" / "bad_number.obj"))
    page.locator("#import-btn").click()
    error = page.locator("#error-message")
    error.wait_for()
    assert error.inner_text().startswith("bad_number.obj:")
    assert "expected" in error.inner_text()
    assert _model_field(page) == was


def test_model_without_points_shows_and_faps_say_why(page, upload_dir):
    page.locator("#mesh-upload").set_input_files(str(upload_dir / "bare" / "bare.obj"))
    page.locator("#points-upload").set_input_files([])
    page.locator("#import-btn").click()
    page.locator("#fp-title-none").wait_for()
    page.locator(".v-select:has(#model-select)", has_text="bare.obj").wait_for()
    error = page.locator("#error-message")
    error.wait_for()  # the rig could not be built: said once it is known
    assert "no rig" in error.inner_text()
    wait_for_picture(page)  # it is drawn


def _import(page, mesh_files, points=None) -> None:
    page.locator("#mesh-upload").set_input_files([str(p) for p in mesh_files])
    page.locator("#points-upload").set_input_files(str(points) if points else [])
    page.locator("#import-btn").click()


def _no_error(page) -> None:
    """No message over the view (the page has taken every message it was sent)."""
    page.wait_for_function("!document.querySelector('#rig-status')")  # said by now
    errors = page.locator("#error-message")
    assert errors.count() == 0, errors.inner_text()


def test_song_then_mediapipe_imports_without_the_songs_points(page):
    """Issue 18 item 7 as reported: song.WRL + song.fdp, then the MediaPipe OBJ alone, which
    must not be read with song.fdp (``song.fdp:24: feature point 2.2 affects part ...``);
    and again after a page reload (the page's fields come back empty, not with song.fdp)."""
    from sharedpaths import shared_path

    song = shared_path("data", "third_party", "crystal_ttvs")
    mediapipe = shared_path("data", "third_party", "mediapipe", "canonical_face_model.obj")
    for reload in (False, True):
        _import(page, [song / "song.WRL", *sorted(song.glob("*.tga"))], song / "song.fdp")
        page.locator(".v-select:has(#model-select)", has_text="song.WRL").wait_for()
        _no_error(page)
        if not reload:  # song is drawn with its texture images, a switch turns them off
            switch = page.locator("#textures-switch")
            assert switch.is_checked()
            textured = wait_for_picture(page)
            docs_screenshot(page, "textures")
            switch.uncheck()
            plain = wait_for_change(page, textured, min_fraction=0.05)
            switch.check()
            wait_for_change(page, plain, min_fraction=0.05)
        if reload:
            page.reload()
            wait_for_picture(page)
            assert "song.fdp" not in page.locator(".v-file-input:has(#points-upload)").inner_text()
        before = view_image(page)
        _import(page, [mediapipe])
        page.locator(".v-select:has(#model-select)", has_text="canonical_face_model.obj"
                     ).wait_for()
        wait_for_change(page, before)  # the MediaPipe mesh is drawn
        errors = page.locator("#error-message")
        # the OBJ has no feature points: the page says it has no rig, nothing about song.fdp
        if errors.count():
            assert "song" not in errors.inner_text(), errors.inner_text()
            page.locator("#error-message .v-alert__close button").click()
