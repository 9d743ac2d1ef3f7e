"""The Method panel: the methods offered, the rig options a choice makes and the rig the
workspace then builds (headless), and choosing a method in the page (browser)."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.animation.fap import FapStream, frame_from_values
from workbench.app.methodchoice import (
    describe_choice,
    method_items,
    param_fields,
    rig_options,
    use_rig_options,
)
from workbench.errors import WorkbenchError

#: A mouth pose that different rigs deform differently (FAPU).
POSE = {"open_jaw": 400.0, "stretch_l_cornerlip": 300.0, "stretch_r_cornerlip": 300.0,
        "raise_b_midlip": -200.0}


def test_method_items_follow_the_registry():
    from workbench.methods import describe

    rows = describe()
    items = method_items(rows)
    assert [i["value"] for i in items] == [r["name"] for r in rows]
    assert {"paper", "workbench", "rbf", "geodesic", "raised-cosine", "direct"} <= {
        i["value"] for i in items}
    broken = method_items([{"name": "x", "description": "", "error": "x failed to load"}])
    assert broken[0]["props"] == {"disabled": True, "subtitle": "x failed to load"}


def test_param_fields_and_rig_options():
    from workbench.methods import describe

    paper = next(r for r in describe() if r["name"] == "paper")
    fields = param_fields(paper)
    assert [(f["name"], f["value"]) for f in fields] == [("depth", "8")]
    fields[0]["value"] = "6"
    assert rig_options("paper", fields) == {"method": "paper", "depth": 6}
    assert rig_options("paper", [{"name": "depth", "value": " "}]) == {"method": "paper",
                                                                      "depth": 8}
    assert rig_options("workbench") == {}
    assert describe_choice({}) == "workbench"
    assert describe_choice({"method": "paper", "depth": 6}) == "paper (depth=6)"
    with pytest.raises(WorkbenchError, match="depth"):
        rig_options("paper", [{"name": "depth", "value": "six"}])
    with pytest.raises(WorkbenchError, match="no deformation method named 'nope'"):
        rig_options("nope")


def test_the_workspace_poses_with_the_chosen_method():
    """After a choice the workspace's rig is the method's rig (the registry's own build is
    the oracle), and choosing today's rig again brings its pose back."""
    from workbench import methods
    from workbench.app.workspace import Workspace

    ws = Workspace("generic-a")
    ws.build_rig()
    frame = frame_from_values(POSE)
    faps = {int(k): float(frame.values[k]) for k in np.flatnonzero(frame.mask)}
    ws.set_faps(faps)
    today = ws.session.pose(0)[ws.model.skin.name].copy()
    assert use_rig_options(ws, {"method": "paper", "depth": 6})
    assert not ws.rig_ready and ws.session.frame is not None  # the frame is kept
    ws.build_rig()
    got = ws.session.pose(0)[ws.model.skin.name]
    want = methods.build(ws.model, "paper", depth=6).pose(frame)[ws.model.skin.name]
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert np.abs(got - today).max() > 1e-3  # a different method moves the skin differently
    assert not use_rig_options(ws, {"method": "paper", "depth": 6})  # nothing to do
    assert use_rig_options(ws, {})
    ws.build_rig()
    np.testing.assert_allclose(ws.session.pose(0)[ws.model.skin.name], today, atol=1e-9)


# -- in the browser --------------------------------------------------------------------------


def test_choose_a_method_in_the_page(page, tmp_path):
    from browsing import (
        assert_picture_fits_view,
        choose,
        content_aspect,
        docs_screenshot,
        image_difference,
        poll,
        view_image,
        wait_for_change,
        wait_for_picture,
    )

    from workbench.animation.fapfile import write_fap

    path = write_fap(tmp_path / "mouth.fap", FapStream("2.1", "mouth", 25.0, 1),
                     [frame_from_values(POSE, number=0)])
    before = view_image(page)
    page.locator("#fap-upload").set_input_files(str(path))
    wait_for_change(page, before)
    posed = wait_for_picture(page)  # the timeline's tracks took room: the view resized
    page.locator("#panel-method-title").click()
    choose(page, "method-select", "paper")
    depth = page.locator("#method-param-depth")
    depth.fill("6")
    page.locator("#method-apply").click()
    poll(page, lambda: True if "paper (depth=6)" in page.locator("#method-in-use").inner_text()
         else None, "the page to name the method in use")
    # the model shows at rest while the paper's rig is built, then the same frame under it
    poll(page, lambda: True if page.locator("#rig-status").count() == 0 else None,
         "the rig to be built")

    seen = []

    def paper_pose():  # differs from both, and settled (two pictures in a row agree)
        img = view_image(page)
        moved = image_difference(img, posed) > 0.002 and image_difference(img, before) > 0.002
        settled = bool(seen) and image_difference(img, seen[-1]) == 0.0
        seen.append(img)
        return img if moved and settled else None

    paper = poll(page, paper_pose, "the frame deformed by the paper's rule")
    # the new rig's plotter has the view's size: the head keeps its outline, not stretched
    assert_picture_fits_view(page)
    # (the head's width over height: the chin may move a little under the other rule)
    assert content_aspect(paper) == pytest.approx(content_aspect(posed), rel=0.04)
    docs_screenshot(page, "method")
    # a bad parameter is one line in the page, and the rig stays
    depth.fill("six")
    page.locator("#method-apply").click()
    poll(page, lambda: True if "depth" in (page.locator("#error-message").inner_text()
                                            if page.locator("#error-message").count() else "")
         else None, "the message about the bad depth")
    assert "paper (depth=6)" in page.locator("#method-in-use").inner_text()
