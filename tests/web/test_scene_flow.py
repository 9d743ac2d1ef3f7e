"""SceneView's side of the page's canvas: pictures go out on the workbench's own topic,
numbered; the page's acknowledgement by number takes that picture and the older ones off
their way (an older one was replaced before the page drew it: no timing for it); the view
size the page reports reaches the render window and trame-vtk's own bookkeeping. No
browser: the image delivery is a recording stand-in (the browser tests drive the real one).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from workbench.app import scene as scene_module
from workbench.app.scene import PICTURE_TOPIC, Picture, SceneView


class _Delivery:
    def __init__(self) -> None:
        self.sent: list[tuple[str, dict]] = []
        self.tracking_views = {"7": {"originalSize": [400, 300]}}

    def addAttachment(self, data: bytes) -> str:  # noqa: N802 (trame-vtk's name)
        return f"attachment:{len(data)}"

    def publish(self, topic: str, message: dict) -> None:
        self.sent.append((topic, message))

    def get_global_id(self, _rw) -> str:
        return "7"


class _Window:
    def __init__(self, size) -> None:
        self.size = list(size)

    def GetSize(self):  # noqa: N802 (VTK's name)
        return list(self.size)

    def SetSize(self, w, h):  # noqa: N802
        self.size = [w, h]


@pytest.fixture
def view(monkeypatch):
    rw = _Window((400, 300))
    app = SimpleNamespace(ws=SimpleNamespace(plotter=SimpleNamespace(render_window=rw)))
    v = SceneView(app)
    delivery = _Delivery()
    monkeypatch.setattr(v, "_delivery", lambda: delivery)
    return v, delivery, rw


def _picture(tag) -> Picture:
    return Picture(b"jpeg-bytes", (200, 150), tag, {"render": 1.0})


def test_pictures_go_out_numbered_on_the_workbench_topic(view):
    v, delivery, _ = view
    for tag in ("a", "b", "c"):
        assert v.publish(_picture(tag))
    assert [topic for topic, _ in delivery.sent] == [PICTURE_TOPIC] * 3
    assert [m["number"] for _, m in delivery.sent] == [1, 2, 3]
    assert delivery.sent[0][1]["size"] == [200, 150]
    assert delivery.sent[0][1]["image"] == "attachment:10"
    assert v.busy


def test_an_acknowledgement_takes_its_picture_and_the_older_ones(view):
    v, _, _ = view
    for tag in ("a", "b", "c"):
        v.publish(_picture(tag))
    v.picture_shown(2)  # "a" was replaced before the page drew it
    assert v.shown_tag == "b"
    assert len(v.timing) == 1 and "shown" in v.timing[0]
    assert v.busy  # "c" is on its way
    v.picture_shown(2)  # again (a late duplicate): nothing more leaves
    assert v.busy
    v.picture_shown(3)
    assert v.shown_tag == "c" and not v.busy and v._free.is_set()
    v.picture_shown("not a number")  # nothing on its way: nothing happens
    assert not v.busy


def test_a_picture_of_an_unknown_number_takes_the_oldest(view):
    v, _, _ = view
    v.publish(_picture("a"))
    v.publish(_picture("b"))
    v.picture_shown(None)
    assert v.shown_tag == "a" and v.busy


def test_the_pages_view_size_reaches_the_window_and_trame_vtk(view, monkeypatch):
    v, delivery, rw = view
    pushed = []
    monkeypatch.setattr(v, "push", lambda new, interactive=False: pushed.append(new))
    v.view_resized(620, 540)
    assert rw.size == [620, 540]
    assert delivery.tracking_views["7"]["originalSize"] == [620, 540]
    assert pushed == [False]
    v.view_resized(620, 540)  # the same size: nothing to draw again
    v.view_resized(5, 5)  # a collapsed view: kept at its last size
    v.view_resized("x", None)
    assert rw.size == [620, 540] and pushed == [False]


def test_listening_drops_what_was_sent_before_and_sends_the_picture(view, monkeypatch):
    v, _, rw = view
    pushed = []
    monkeypatch.setattr(v, "push", lambda new, interactive=False: pushed.append(new))
    v.publish(_picture("before"))
    v.view_listening(640, 480)
    assert not v.busy
    assert rw.size == [640, 480] and pushed == [False]


def test_the_page_script_names_the_topic_and_the_triggers():
    js = scene_module.CANVAS_VIEW_JS
    assert f"'{PICTURE_TOPIC}'" in js
    for trigger in ("picture_shown", "view_listening", "view_resized"):
        assert f"'{trigger}'" in js
