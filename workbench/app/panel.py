"""The unit of the web page: a :class:`Panel` owns its state, handlers and widgets.

The app (:class:`workbench.app.server.WorkbenchApp`) lays its panels out in
three places, named by :attr:`Panel.side`: the left and right side panels
(collapsible drawers, one titled section per panel) and the bottom bar (the
timeline). A panel is built in two steps: :meth:`Panel.bind` sets its initial
state and registers its handlers (methods), then :meth:`Panel.ui` adds its
widgets inside its section. The app calls the ``*_changed`` hooks on every
panel when the primary model, the selected feature point or the shown frame
changes, so panels never call each other directly.

A new panel (a speech *Say* panel, a FAP-stream monitor, a method chooser) is
a subclass registered with :meth:`WorkbenchApp.add_panel` before the page is
built, or listed in :data:`WorkbenchApp.PANELS`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

from workbench.errors import WorkbenchError

if TYPE_CHECKING:  # the app imports the panels
    from workbench.app.server import WorkbenchApp

#: Where a panel goes on the page.
SIDES = ("left", "right", "bottom")


def error_message(exc: BaseException) -> str:
    """What the page says about an exception: a WorkbenchError as is, anything else named."""
    return str(exc) if isinstance(exc, WorkbenchError) else (
        f"internal error: {type(exc).__name__}: {exc}")


class Panel:
    """One section of the page over the app's :class:`~workbench.app.workspace.Workspace`.

    Parameters
    ----------
    app
        The page it belongs to (its ``state``, ``ctrl``, ``ws`` and ``push``).
    """

    #: Registry name (also the section's element id: ``panel-<name>``).
    name: ClassVar[str] = ""
    #: Section title.
    title: ClassVar[str] = ""
    #: Section icon (Material Design Icons name).
    icon: ClassVar[str] = "mdi-square-outline"
    #: ``left``, ``right`` or ``bottom``.
    side: ClassVar[str] = "left"
    #: Whether the section starts open.
    open: ClassVar[bool] = True

    def __init__(self, app: WorkbenchApp) -> None:
        self.app = app
        self.server = app.server
        self.state = app.state
        self.ctrl = app.ctrl
        self.ws = app.ws

    def bind(self) -> None:
        """Set the panel's initial state and register its handlers."""

    def ui(self) -> None:
        """Add the panel's widgets (called inside its section of the layout)."""

    # -- app events (no-ops unless a panel cares) ---------------------------
    def model_changed(self) -> None:
        """The primary model is new or edited (lists and cards are out of date)."""

    def selection_changed(self, fp_id: str | None) -> None:
        """The selected feature point changed."""

    def frame_changed(self) -> None:
        """The timeline shows another frame (its picture is sent)."""

    def rig_ready(self) -> bool:
        """The primary model's rig is built; return whether the panel sent a picture."""
        return False

    def view_clicked(self, x: float, y: float) -> bool:
        """A click on the view at render-window pixel (x, y); return whether it was taken."""
        return False

    def fail(self, exc: BaseException) -> None:
        """Show ``exc`` in the page's message line."""
        self.app.fail(exc)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name!r} ({self.side})>"


def upload_list(value: Any) -> list[dict]:
    """The files of a VFileInput value (one file dict or a list of them)."""
    if not value:
        return []
    return value if isinstance(value, list) else [value]


def upload_content(f: dict) -> bytes:
    """The bytes of one uploaded file dict (trame sends big files in chunks).

    Raises
    ------
    WorkbenchError
        Larger than :data:`~workbench.app.workspace.MAX_UPLOAD_BYTES`.
    """
    from workbench.app.workspace import MAX_UPLOAD_BYTES

    content = f.get("content")
    if isinstance(content, list):
        content = b"".join(content)
    content = content or b""
    if len(content) > MAX_UPLOAD_BYTES:
        raise WorkbenchError(f"{f.get('name', 'upload')}: {len(content) / 1e6:.0f} MB is more "
                             f"than an upload may be ({MAX_UPLOAD_BYTES / 1e6:.0f} MB)")
    return content
