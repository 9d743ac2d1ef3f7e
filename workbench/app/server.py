"""The web workbench: a trame page over one :class:`~workbench.app.workspace.Workspace`.

:class:`WorkbenchApp` is the page: its panels (:mod:`workbench.app.panels`,
each a :class:`~workbench.app.panel.Panel` with its own state, handlers and
widgets) sit in a collapsible left side panel (model, photos, plugin), a
collapsible right one (feature point, FAPs) and a bottom bar (the ``.fap``
timeline), round the 3D view (:class:`~workbench.app.scene.SceneView`). The
app holds what panels share: the workspace, the message line, the picture
(:meth:`WorkbenchApp.push`), the rig built in a worker thread, and the events
it passes to every panel (model, selection and frame changed).

The picture is rendered on the server (VTK offscreen, EGL) and streamed to the
browser. One trame server process has one state, so one browser at a time
drives it: a second browser gets a page saying the workbench is in use and how
to start another server (:mod:`workbench.app.gate`; see ``docs/web.md``).
"""

from __future__ import annotations

import asyncio
import atexit
import contextlib
import logging
import os
import tempfile
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import ClassVar

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

from workbench.app import keys  # noqa: E402
from workbench.app.access import TOKEN_PARAM, token_middleware  # noqa: E402
from workbench.app.gate import SessionGate, gate_middleware  # noqa: E402
from workbench.app.panel import SIDES, Panel, error_message  # noqa: E402
from workbench.app.panels.faps import FapPanel, fap_controls  # noqa: E402
from workbench.app.panels.fpcard import FeaturePointPanel  # noqa: E402
from workbench.app.panels.method import MethodPanel  # noqa: E402
from workbench.app.panels.models import ModelPanel  # noqa: E402
from workbench.app.panels.photo import PhotoPanel  # noqa: E402
from workbench.app.panels.plugins import PluginPanel  # noqa: E402
from workbench.app.panels.say import SayPanel  # noqa: E402
from workbench.app.panels.stream import StreamPanel  # noqa: E402
from workbench.app.panels.timeline import TimelinePanel  # noqa: E402
from workbench.app.scene import SceneView  # noqa: E402
from workbench.app.workspace import Workspace  # noqa: E402
from workbench.atomic import temporary_folder  # noqa: E402
from workbench.errors import WorkbenchError  # noqa: E402

__all__ = ["WorkbenchApp", "fap_controls", "make_app", "serve"]

#: The server's temporary folder is ``.facewb-serve.XXXXXXXX`` in the system's temporary
#: directory (screenshots, downloads, uploads, photo calibrations).
TEMP_NAME = "facewb-serve"

#: Width of the side panels (CSS pixels).
LEFT_WIDTH = 340
RIGHT_WIDTH = 320
#: At load, side panels start folded while the view would get less than this share of
#: the window's width (the right one first: at 800x600 both open left the view 140 px).
MIN_VIEW_SHARE = 0.45

#: The page tells the server its window's width once, at load (:meth:`fit_panels`).
WINDOW_WIDTH_JS = "window.trame.trigger('window_width', [window.innerWidth]);"

#: The page's own style. Sliders jump to the values the server sets instead of sliding there:
#: while a file plays, the frame slider and the FAP sliders follow it twice a second, and
#: each 0.2 s slide cost headless Chromium a dozen redrawn frames (6 of its 28 ms of CPU a
#: shown picture, docs/web.md "Speed"). A drag still moves the thumb with the pointer.
PAGE_CSS = """
.v-slider-thumb, .v-slider-track__fill { transition: none !important; }
"""


def panels_that_fit(width: float) -> tuple[bool, bool]:
    """Whether the (left, right) side panels start open in a window ``width`` px wide.

    Each folds while the view would get less than :data:`MIN_VIEW_SHARE` of the width,
    the right one first (at 800x600 both open left the view 140 px).
    """
    keep = MIN_VIEW_SHARE * width
    right = width - LEFT_WIDTH - RIGHT_WIDTH >= keep
    left = right or width - LEFT_WIDTH >= keep
    return left, right

#: Vuetify defaults of the page. A select's menu takes the width of its longest item (the
#: plugin list's descriptions): as wide as the page, it was clamped to the window, its
#: list's scroll bar changed its width, and the list's resize observers went round a loop
#: (Chromium's "ResizeObserver loop completed with undelivered notifications" on the
#: console); a menu narrower than the window keeps one width.
VUETIFY_CONFIG = {"defaults": {
    "VSelect": {"menuProps": {"maxWidth": 560}},
    "VAutocomplete": {"menuProps": {"maxWidth": 560}},
}}


class WorkbenchApp:
    """The web workbench page (not started): panels round a 3D view over one workspace.

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name (default: the default dataset).
    port, host
        Where the server listens (``0``: a free port chosen by the OS).
    fap
        A ``.fap`` file put on the timeline at frame 0 (``None``: none).
    workdir
        The work folder: files the page names are saved there (default: the
        current directory; see :mod:`workbench.app.access`).
    token
        The token every request must carry (``None``: none; see
        :func:`~workbench.app.access.check_token_policy`).

    Add panels with :meth:`add_panel` before :meth:`build`; :data:`PANELS` are
    the built-in ones, in page order within each side.
    """

    #: The built-in panels, in the order they appear on their side.
    PANELS: ClassVar[tuple[type[Panel], ...]] = (
        ModelPanel, MethodPanel, PhotoPanel, PluginPanel, SayPanel, StreamPanel, FeaturePointPanel,
        FapPanel, TimelinePanel)

    def __init__(self, model_spec: str | None = None, port: int = 0,
                 host: str = "127.0.0.1", fap: str | Path | None = None,
                 workdir: str | Path | None = None, token: str | None = None) -> None:
        from trame.app import get_server

        self.server = get_server(f"facewb-{uuid.uuid4().hex}", client_type="vue3")
        self.server.cli.set_defaults(port=port, host=host)
        self.state, self.ctrl = self.server.state, self.server.controller
        self.token = token
        self.fap_path = Path(fap) if fap else None
        if self.fap_path is not None and not self.fap_path.is_file():
            raise WorkbenchError(f"--fap {fap}: no such file")
        # the page's temporary files in one locked folder: removed when the server stops, and
        # by the next server's start when this one was killed outright (the lock went with it)
        self._temporaries = contextlib.ExitStack()
        self.temp_dir = self._temporaries.enter_context(
            temporary_folder(Path(tempfile.gettempdir()) / TEMP_NAME))
        self.ctrl.on_server_exited.add(self.close)
        atexit.register(self.close)  # also when the server ends otherwise (an exception)
        self.ws = Workspace(model_spec, workdir=workdir)
        self.ws.temp_dir = self.temp_dir
        self.ws.build_rig()
        self.ws.draw()
        self.shots = Path(tempfile.mkdtemp(prefix="shots-", dir=self.temp_dir))
        self.downloads = Path(tempfile.mkdtemp(prefix="downloads-", dir=self.temp_dir))
        self.server.enable_module({"serve": {"shots": str(self.shots),
                                             "downloads": str(self.downloads)}})
        self.gate = SessionGate()
        # before the web app starts: a second browser gets a refusal page (workbench.app.gate)
        self.ctrl.on_server_bind.add(self._install_middleware)
        # one rig build at a time; a later request wins (Workspace.rig_job skips stale ones)
        self._rig_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="facewb-rig")
        self.scene = SceneView(self)
        self.panels: dict[str, Panel] = {}
        self._built = False
        for cls in self.PANELS:
            self.add_panel(cls)

    def close(self, **_) -> None:
        """Remove the server's temporary folder (at the server's exit; again: nothing)."""
        self._temporaries.close()

    # -- panels ----------------------------------------------------------------
    def add_panel(self, cls: type[Panel]) -> Panel:
        """Register a panel (a :class:`Panel` subclass) before the page is built."""
        if self._built:
            raise RuntimeError("add panels before WorkbenchApp.build()")
        if cls.side not in SIDES:
            raise ValueError(f"panel {cls.name!r}: side must be one of {SIDES}")
        panel = cls(self)
        self.panels[panel.name] = panel
        return panel

    def side(self, where: str) -> list[Panel]:
        """The panels of one side, in page order."""
        return [p for p in self.panels.values() if p.side == where]

    # -- what panels share -------------------------------------------------------
    def fail(self, exc: BaseException) -> None:
        """Show ``exc`` in the page's message line."""
        self.state[keys.ERROR] = error_message(exc)

    def clear_error(self) -> None:
        self.state[keys.ERROR] = ""

    def push(self, interactive: bool = False) -> None:
        """Redraw and send the picture (``interactive``: a slider move or a playback frame,
        sent smaller at once and full-size when such changes pause; see
        :meth:`SceneView.push`)."""
        ws = self.ws
        try:
            new = ws.draw()
        except Exception as exc:  # a plugin failing must not stop the page
            self.fail(exc)
            if len(ws.session.models) < 2 and "second model" in str(exc):
                self.state[keys.ERROR] += (" In this page: choose it in the Second model "
                                           "field (Model panel, left).")
            ws.plugin = None
            self.state[keys.PLUGIN] = None  # PluginPanel keeps the message (nothing to change)
            new = ws.draw()
        self.scene.push(new, interactive)
        self.state[keys.LAYER_NOTES] = list(ws.layer.notes) if ws.layer is not None else []
        self.state[keys.RENDER_COUNT] += 1  # makes screenshot names unique

    def model_changed(self) -> None:
        """The primary model is new or edited: every panel, then the rig in the background."""
        for panel in self.panels.values():
            panel.model_changed()
        self.selection_changed()
        self.start_rig()
        self.push()  # at rest until the rig is there; the FAPs (kept) apply then

    def selection_changed(self) -> None:
        fp = self.ws.session.selected_fp
        for panel in self.panels.values():
            panel.selection_changed(fp)

    def frame_changed(self) -> None:
        """The timeline shows another frame (the picture is sent): panels follow it."""
        for panel in self.panels.values():
            panel.frame_changed()

    def view_clicked(self, x: float, y: float) -> None:
        """A click on the view at render-window pixel (x, y) (lower left origin)."""
        for panel in self.panels.values():
            if panel.view_clicked(x, y):
                return

    # -- the rig -------------------------------------------------------------------
    def start_rig(self) -> None:
        """Build the primary model's rig in the worker thread (the page stays live)."""
        job = self.ws.rig_job()
        if job is None:
            if not self.ws.rig_building:  # e.g. undo brought a built rig back
                self.state[keys.RIG_STATUS] = ""
            return
        self.state[keys.RIG_STATUS] = f"building the rig of {self.ws.model_spec}\u2026"
        asyncio.ensure_future(self._build_rig(job, self.ws.session))

    async def _build_rig(self, job, target) -> None:
        try:
            await self._build_rig_now(job, target)
        except Exception:
            import traceback
            traceback.print_exc()
            raise

    async def _build_rig_now(self, job, target) -> None:
        loop = asyncio.get_running_loop()
        try:
            built, error = await loop.run_in_executor(self._rig_pool, job), None
        except Exception as exc:  # reported in the page: the model stays at rest
            built, error = target, exc
        ws, s = self.ws, self.state
        with s:
            if not ws.rig_done(built, error):
                if not ws.rig_building:
                    s[keys.RIG_STATUS] = ""
                return  # a later model's build reports
            s[keys.RIG_STATUS] = ""
            if error is not None:
                s[keys.ERROR] = (f"{ws.model_spec}: no rig, so no FAPs or plugins that need "
                                 f"one: {ws.rig_error}")
                self.push()
                return
            drawn = [panel.rig_ready() for panel in self.panels.values()]
            if not any(drawn):
                self.push()

    def _install_middleware(self, web) -> None:
        if self.token:  # first: a request without the token learns nothing else
            web.app.middlewares.append(token_middleware(self.token))
        web.app.middlewares.append(gate_middleware(self.gate))
        # the trame client first asks a ParaView-style launcher where to connect (POST
        # /paraview/) and falls back to /ws when that fails: answer it, no 405 on each load
        web.app.router.add_post("/paraview/", _session_url)

    # -- the page --------------------------------------------------------------------
    def take_screenshot(self) -> None:
        s = self.state
        name = f"facewb-{time.strftime('%Y%m%d-%H%M%S')}-{s[keys.RENDER_COUNT]}.png"
        try:
            self.ws.screenshot(self.shots / name)
        except Exception as exc:
            self.fail(exc)
            return
        s[keys.SHOT_NAME] = name
        s[keys.SHOT_URL] = f"/shots/{name}"

    def _init_state(self) -> None:
        s = self.state
        s[keys.TITLE] = "MPEG-4 face workbench"
        s[keys.ERROR] = ""
        s[keys.RENDER_COUNT] = 0
        s[keys.RIG_STATUS] = ""
        s[keys.LAYER_NOTES] = []
        s[keys.SHOT_URL] = ""
        s[keys.SHOT_NAME] = ""
        s[keys.WARNINGS] = []
        s[keys.LEFT_OPEN] = True
        s[keys.RIGHT_OPEN] = True
        self.ctrl.screenshot = self.take_screenshot
        self.server.trigger("window_width")(self.fit_panels)

    def fit_panels(self, width: float) -> None:
        """Fold the side panels a window ``width`` px wide has no room for (at load)."""
        try:
            left, right = panels_that_fit(float(width))
        except (TypeError, ValueError):
            return  # not a width: leave the panels as they are
        self.state[keys.LEFT_OPEN] = left
        self.state[keys.RIGHT_OPEN] = right

    def build(self):
        """Bind every panel, lay the page out; returns the trame server (not started)."""
        self._built = True
        self._init_state()
        for panel in self.panels.values():
            panel.bind()
        self._layout()
        for panel in self.panels.values():
            panel.model_changed()
        self.server.workspace = self.ws  # for tests and scripts
        self.server.gate = self.gate
        self.server.workbench = self
        return self.server

    def _sections(self, where: str) -> None:
        """One titled, collapsible section per panel of a side."""
        from trame.widgets import vuetify3 as v3

        panels = self.side(where)
        with v3.VExpansionPanels(v_model=(f"{keys.OPEN_SECTIONS}_{where}",
                                          [p.name for p in panels if p.open]),
                                 multiple=True, variant="accordion", flat=True,
                                 id=f"{where}-sections"):
            for panel in panels:
                with v3.VExpansionPanel(value=panel.name, id=f"panel-{panel.name}"):
                    v3.VExpansionPanelTitle(panel.title, classes="text-subtitle-1 py-1",
                                            id=f"panel-{panel.name}-title")
                    with v3.VExpansionPanelText():
                        panel.ui()

    def _layout(self) -> None:
        from trame.ui.vuetify3 import VAppLayout
        from trame.widgets import html
        from trame.widgets import vuetify3 as v3

        with VAppLayout(self.server, full_height=True, vuetify_config=VUETIFY_CONFIG):
            from trame.widgets import client

            client.Script(WINDOW_WIDTH_JS)
            client.Style(PAGE_CSS)
            with v3.VAppBar(density="compact", elevation=1):
                v3.VAppBarNavIcon(click=f"{keys.LEFT_OPEN} = !{keys.LEFT_OPEN}",
                                  id="left-toggle")
                v3.VAppBarTitle("MPEG-4 face workbench")
                v3.VSpacer()
                v3.VBtn("Screenshot", prepend_icon="mdi-camera", click=self.ctrl.screenshot,
                        id="screenshot-btn", variant="tonal", classes="mr-2")
                html.A(f"download {{{{ {keys.SHOT_NAME} }}}}", v_if=keys.SHOT_URL,
                       href=(keys.SHOT_URL,), download=(keys.SHOT_NAME,), id="shot-link",
                       classes="mr-4")
                v3.VBtn(icon="mdi-dock-right", click=f"{keys.RIGHT_OPEN} = !{keys.RIGHT_OPEN}",
                        variant="text", id="right-toggle")
            with v3.VNavigationDrawer(v_model=(keys.LEFT_OPEN,), width=LEFT_WIDTH,
                                      mobile=("false",), id="left-panel"):
                self._sections("left")
            with v3.VNavigationDrawer(v_model=(keys.RIGHT_OPEN,), width=RIGHT_WIDTH,
                                      location="right", mobile=("false",), id="right-panel"):
                self._sections("right")
            with v3.VFooter(app=True, classes="d-block pa-2", id="bottom-panel",
                            style="max-height: 40vh; overflow-y: auto;"):
                for panel in self.side("bottom"):
                    with html.Div(id=f"panel-{panel.name}"):
                        panel.ui()
            with v3.VMain():
                with html.Div(style="position: relative; height: 100%; width: 100%;"):
                    v3.VAlert(v_if=keys.ERROR, text=(keys.ERROR,), type="error",
                              closable=True, density="compact", id="error-message",
                              classes="wb-overlay",
                              style="position: absolute; top: 8px; left: 8px; right: 8px; "
                                    "z-index: 10;",
                              click_close=f"{keys.ERROR} = ''")
                    v3.VAlert(v_if=f"{keys.WARNINGS}.length", type="warning",
                              closable=True, density="compact", id="warning-message",
                              classes="wb-overlay",
                              text=(f"{keys.WARNINGS}.join(' ')",),
                              style="position: absolute; top: 56px; left: 8px; right: 8px; "
                                    "z-index: 9;",
                              click_close=f"{keys.WARNINGS} = []")
                    with html.Div(v_if=keys.RIG_STATUS, id="rig-status",
                                  classes="wb-overlay d-flex align-center pa-2 bg-surface "
                                          "rounded",
                                  style="position: absolute; bottom: 8px; right: 8px; "
                                        "z-index: 6; opacity: 0.92;"):
                        v3.VProgressCircular(indeterminate=True, size=18, width=2,
                                             color="primary", classes="mr-2")
                        html.Span(f"{{{{ {keys.RIG_STATUS} }}}}", classes="text-body-2")
                    self.scene.ui()


async def _session_url(request):
    """The launcher answer: the websocket next to the page (``…/paraview/`` -> ``…/ws``)."""
    from aiohttp import web

    scheme = "wss" if request.secure else "ws"
    base = request.path[: -len("paraview/")]
    return web.json_response({"sessionURL": f"{scheme}://{request.host}{base}ws"})


def make_app(model_spec: str | None = None, port: int = 0, host: str = "127.0.0.1",
             **options):
    """Build the web workbench with its built-in panels (not started).

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name (default: the default dataset).
    port, host
        Where :meth:`start` listens (``0``: a free port chosen by the OS).
    **options
        ``fap``, ``workdir``, ``token``: see :class:`WorkbenchApp`.

    Returns
    -------
    trame_server.Server
        Call ``server.start()`` (or use :func:`serve`); ``server.workbench`` is
        the :class:`WorkbenchApp`.
    """
    return WorkbenchApp(model_spec, port, host, **options).build()


def start_urls(host: str, port: int, token: str | None) -> list[str]:
    """The URLs to print at start (with ``?token=…`` when a token is required)."""
    import socket

    query = f"?{TOKEN_PARAM}={token}" if token else ""
    hosts = [host]
    if host in ("0.0.0.0", "::", ""):  # every interface: this machine's names
        hosts = [socket.gethostname(), "127.0.0.1"]
    return [f"http://{h}:{port}/{query}" for h in hosts]


def serve(model_spec: str | None = None, port: int = 8080, host: str = "127.0.0.1", *,
          fap: str | Path | None = None, workdir: str | Path | None = None,
          token: str | None = None, no_token: bool = False,
          log: str | Path | None = None) -> None:
    """Start the web workbench and block until it is stopped (Ctrl-C).

    Parameters
    ----------
    model_spec
        A mesh path or embedded dataset name.
    port, host
        Where to listen.
    fap
        A ``.fap`` file shown on the timeline at frame 0.
    workdir
        The work folder (default: the current directory).
    token, no_token
        The token required of every request (default: a random one);
        ``no_token`` serves without one, on loopback only.
    log
        The log file (default ``facewb-serve.log`` in the work folder): what the
        server says, handler errors with their tracebacks, and a crash's
        traceback (:mod:`faulthandler`).

    Raises
    ------
    WorkbenchError
        ``--no-token`` beyond loopback, a missing ``--fap`` file or work folder.
    """
    from workbench.app.access import check_token_policy

    work = Path(workdir or Path.cwd())
    if not work.is_dir():
        raise WorkbenchError(f"--workdir {workdir}: no such directory")
    token = check_token_policy(host, token, no_token)
    log_path = Path(log) if log else work / "facewb-serve.log"
    log_file = start_log(log_path)
    server = make_app(model_spec, port, host, fap=fap, workdir=work, token=token)

    def announce(**_) -> None:
        real_port = getattr(server, "port", None) or port
        urls = start_urls(host, real_port, token)
        print("The MPEG-4 face workbench is running; open", " or ".join(urls), flush=True)
        print(f"work folder {work.resolve()}; log {log_path.resolve()}", flush=True)
        logging.getLogger("workbench.app").info("serving at %s", " ".join(urls))
        asyncio.get_event_loop().set_exception_handler(_log_loop_error)

    server.controller.on_server_ready.add(announce)
    try:
        server.start(port=port, host=host, open_browser=False, show_connection_info=False)
    finally:
        log_file.flush()


def start_log(path: Path):
    """Log to ``path`` (appended): the ``logging`` records of trame, wslink and the app, and a
    hard crash's traceback; returns the open file."""
    import faulthandler

    fh = open(path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 - open while serving
    handler = logging.StreamHandler(fh)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    root.setLevel(min(root.level or logging.INFO, logging.INFO))
    faulthandler.enable(fh)  # a segfault in VTK / EGL leaves its traceback here
    return fh


def _log_loop_error(loop, context) -> None:
    """An exception nobody awaited (a handler's task): logged, the server carries on."""
    exc = context.get("exception")
    logging.getLogger("workbench.app").error(
        "%s", context.get("message", "error in the event loop"),
        exc_info=(type(exc), exc, exc.__traceback__) if exc is not None else None)
