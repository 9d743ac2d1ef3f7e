"""Feature-point editing in a real browser: move a point with a click, see the constraint
report change, undo, save the points and read the file back.

The ``page`` fixture is conftest.py's; the waiting helpers are browsing.py's.
"""

from __future__ import annotations

import re
from urllib.parse import urljoin

from browsing import assert_picture_fits_view, docs_screenshot, view_image, wait_for_change

from workbench.datasets import resolve_model
from workbench.io.points import parse_points


def _choose_point(page, fp_id: str) -> None:
    field = page.locator(".v-autocomplete:has(#edit-fp-select) input")
    field.click()
    field.press("Control+a")
    field.press_sequentially(fp_id)
    page.locator(".v-overlay--active .v-list-item",
                 has_text=re.compile(rf"^\s*{re.escape(fp_id)} ")).first.click()


def test_edit_moves_a_point_reports_constraints_undoes_and_saves(page, workdir):
    tmp_path = workdir  # saves go inside the server's work folder
    title = page.locator("#constraint-title")
    page.locator("#fp-edit").check()
    page.locator("#fp-editor").wait_for()
    assert "none violated" in title.inner_text()
    _choose_point(page, "3.1")
    page.locator("#fp-title", has_text="Feature point 3.1").wait_for()
    before = view_image(page)
    box = page.locator("#view").bounding_box()
    # 3.1 is on the face's left upper eyelid; the middle of the picture is the nose
    page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.55)
    page.locator("#constraint-title", has_text="violated (tolerance").wait_for()
    lines = page.locator(".constraint-line").all_inner_texts()
    assert any(t.startswith("3.1.x = (3.7.x + 3.11.x)/2 off by") and t.endswith(" mm")
               for t in lines), lines
    # the label moved with the point: a small box, the only change (the edited model's new
    # plotter has the view's size, so the rest of the picture is the same)
    wait_for_change(page, before, min_fraction=0.0005)
    assert_picture_fits_view(page)
    page.wait_for_function("!document.querySelector('#rig-status')")
    docs_screenshot(page, "fpedit")
    # undo takes the move back
    page.locator("#undo-btn").click()
    page.locator("#constraint-title", has_text="none violated").wait_for()
    assert page.locator("#undo-btn").is_disabled()
    # move again and save the points on the server
    page.mouse.click(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.55)
    page.locator("#constraint-title", has_text="violated (tolerance").wait_for()
    target = tmp_path / "edited.fp.json"
    page.locator("#points-path").fill(str(target))
    page.locator("#save-points-btn").click()
    link = page.locator("#points-link")
    link.wait_for()
    assert page.locator("#points-saved").inner_text() == f"saved {target}"
    doc = parse_points(target)
    saved = {r.id: r for r in doc.points}
    original = resolve_model("generic-a")
    assert saved["3.1"].vertex != original.feature_points["3.1"].vertex
    assert "edited" in saved["3.1"].flags
    assert set(saved) == set(original.feature_points)
    assert all(saved[i].vertex == fp.vertex for i, fp in original.feature_points.items()
               if i != "3.1")
    # the download offers the same bytes
    response = page.request.get(urljoin(page.url, link.get_attribute("href")))
    assert response.ok and response.body() == target.read_bytes()
    with page.expect_download() as download:
        link.click()
    assert download.value.suggested_filename == "edited.fp.json"
    page.locator("#undo-btn").click()
    page.locator("#constraint-title", has_text="none violated").wait_for()
