"""The *Say* panel: type a text, Speak, and the face says it with its sound in the page.

The text is spoken on the server (:func:`workbench.speech.say.say`, in a worker thread so
the page stays live); the WAV goes to the page as a ``data:`` URL in an HTML audio element
(:mod:`workbench.app.speaking`). The audio element is the clock: while it plays, the page
asks for the frame due at its current time (the ``say_at`` trigger) and asks again only
when the previous picture is sent, so frames the page cannot take are skipped, never
queued, and the face stays in step with the sound. Pausing, seeking the audio element,
the scrub slider and the phoneme labels all show the frame at that time.
"""

from __future__ import annotations

import asyncio
import functools
import time

from workbench.app import keys
from workbench.app.panel import Panel
from workbench.app.speaking import (
    EXPRESSIONS,
    LANGUAGES,
    expression_spec,
    frame_at,
    frame_faps,
    phoneme_marks,
    wav_data_url,
)
from workbench.errors import WorkbenchError

#: The panel's state variables.
TEXT, LANG = "say_text", "say_lang"
EXPRESSION, INTENSITY = "say_expression", "say_intensity"
BUSY, AUDIO = "say_busy", "say_audio"
N, FPS, FRAME = "say_n", "say_fps", "say_frame"
MARKS, INFO, STATS = "say_marks", "say_info", "say_stats"
#: Frame rate of the spoken stream (the rate ``facewb say`` writes by default).
SAY_FPS = 25.0

#: The page side of the audio clock: ask for the frame at the audio's time, one request in
#: flight at a time (the newest time wins), every animation frame while it plays.
SAY_JS = """
window.facewbSay = window.facewbSay || (function () {  // once, however often shown
  let want = null, busy = false, running = false, last = -1;
  const audio = () => document.getElementById('say-audio');
  const fps = () => window.trame.state.get('say_fps') || 25;
  async function send(t) {
    want = t;
    if (busy) return;
    busy = true;
    try {
      while (want !== null) {
        const x = want; want = null;
        await window.trame.trigger('say_at', [x]);
      }
    } finally { busy = false; }
  }
  function tick() {
    const a = audio();
    if (!a || a.paused || a.ended) { running = false; return; }
    const k = Math.floor(a.currentTime * fps() + 1e-6);
    if (k !== last && !busy) { last = k; send(a.currentTime); }
    requestAnimationFrame(tick);
  }
  const mine = (e) => e.target && e.target.id === 'say-audio';
  document.addEventListener('play', (e) => {
    if (mine(e) && !running) { running = true; last = -1; requestAnimationFrame(tick); }
  }, true);
  document.addEventListener('pause', (e) => { if (mine(e)) send(e.target.currentTime); }, true);
  document.addEventListener('seeked', (e) => { if (mine(e)) send(e.target.currentTime); }, true);
  return {
    seek(frame) {  // the middle of the frame: its time, not the previous frame's end
      const a = audio();
      if (a) a.currentTime = (Number(frame) + 0.5) / fps();
    },
  };
})();
"""


class SayPanel(Panel):
    """Text, language and an optional expression -> the face speaks, with sound."""

    name = "say"
    title = "Say"
    icon = "mdi-account-voice"
    side = "left"
    open = False

    def __init__(self, app) -> None:
        super().__init__(app)
        self.utterance = None
        self._shown = 0  # frames shown since Speak
        self._t0 = 0.0

    def bind(self) -> None:
        s = self.state
        s[TEXT] = "Bob may pay Pam"
        s[LANG] = "en"
        s[EXPRESSION] = "none"
        s[INTENSITY] = 40
        s[BUSY] = False
        s[AUDIO] = ""
        s[N] = 0
        s[FPS] = SAY_FPS
        s[FRAME] = 0
        s[MARKS] = []
        s[INFO] = ""
        s[STATS] = ""
        self.ctrl.say_speak = self.speak
        self.server.trigger("say_at")(self.show_at)

    # -- handlers ----------------------------------------------------------------------
    def speak(self) -> None:
        """Speak the text on the primary model (in a worker thread: the page stays live)."""
        asyncio.ensure_future(self._speak())

    async def _speak(self) -> None:
        from workbench.speech.say import say

        s = self.state
        try:
            expression = expression_spec(s[EXPRESSION], s[INTENSITY])
        except WorkbenchError as exc:
            self.fail(exc)
            return
        with s:
            s[BUSY] = True
            s[keys.PLAYING] = False  # the timeline's playback would fight over the face
        job = functools.partial(say, self.ws.model, str(s[TEXT] or ""), str(s[LANG] or "en"),
                                fps=SAY_FPS, expression=expression)
        try:
            utterance = await asyncio.get_running_loop().run_in_executor(None, job)
            audio = wav_data_url(utterance)
        except Exception as exc:  # a bad text is one line in the page
            with s:
                s[BUSY] = False
                self.fail(exc)
            return
        with s:
            self.utterance = utterance
            self._shown, self._t0 = 0, time.monotonic()
            s[BUSY] = False
            s[N] = len(utterance.values)
            s[FPS] = utterance.fps
            s[MARKS] = phoneme_marks(utterance)
            s[INFO] = (f"{len(utterance.units)} phonemes, {utterance.duration_ms / 1000:.2f} s, "
                       f"{len(utterance.values)} frames at {utterance.fps:g} fps "
                       f"(voice {utterance.voice})")
            s[STATS] = ""
            s[AUDIO] = audio  # the audio element plays it (autoplay): its clock drives frames
            self.app.clear_error()
            self.show_frame(0)

    def show_at(self, seconds: float) -> int:
        """Show the frame due at audio time ``seconds`` (the page's trigger); its index."""
        if self.utterance is None:
            return -1
        k = frame_at(seconds, self.utterance.fps, len(self.utterance.values))
        with self.state:
            self.show_frame(k)
        return k

    def show_frame(self, k: int) -> None:
        """Pose the face with frame ``k`` of the utterance and send the picture."""
        s = self.state
        try:
            self.ws.set_faps(frame_faps(self.utterance.frames[k]))
        except WorkbenchError as exc:  # e.g. the rig is still being built
            self.fail(exc)
            return
        s[FRAME] = k
        self.app.push(interactive=True)  # a played frame: see WorkbenchApp.push
        self.app.frame_changed()
        self._shown += 1
        s[STATS] = f"{self._shown} pictures sent"

    # -- app events ----------------------------------------------------------------------
    def model_changed(self) -> None:
        # the closed lips of /p b m/ are solved on the model: speak again on a new one
        self.utterance = None
        self.state[AUDIO] = ""
        self.state[N] = 0
        self.state[MARKS] = []
        self.state[INFO] = ""

    # -- widgets --------------------------------------------------------------------------
    def ui(self) -> None:
        from trame.widgets import client, html
        from trame.widgets import vuetify3 as v3

        client.Script(SAY_JS)
        v3.VTextarea(v_model=(TEXT,), label="Text", rows=2, auto_grow=True, density="compact",
                     hide_details=True, id="say-text", classes="mb-2")
        with html.Div(classes="d-flex"):
            v3.VSelect(v_model=(LANG,), label="Language", density="compact", hide_details=True,
                       items=([{"title": t, "value": v} for v, t in LANGUAGES.items()],),
                       id="say-lang", classes="mr-2")
            v3.VSelect(v_model=(EXPRESSION,), label="Expression", items=(list(EXPRESSIONS),),
                       density="compact", hide_details=True, id="say-expression")
        v3.VSlider(v_if=f"{EXPRESSION} !== 'none'", v_model=(INTENSITY,), min=0, max=63, step=1,
                   label="Intensity", thumb_label=True, density="compact", hide_details=True,
                   id="say-intensity")
        v3.VBtn("Speak", prepend_icon="mdi-account-voice", click=self.ctrl.say_speak,
                loading=(BUSY,), disabled=(BUSY,), block=True, variant="tonal",
                id="say-speak", classes="my-2")
        html.Div(f"{{{{ {INFO} }}}}", v_if=INFO, classes="text-caption", id="say-info")
        # autoplay: the Speak click is the user's gesture the browser asks for
        html.Audio(v_show=AUDIO, src=(AUDIO,), controls=True, autoplay=True, id="say-audio",
                   style="width: 100%;")
        with html.Div(v_if=N):
            v3.VSlider(model_value=(FRAME,), min=0, max=(f"{N} - 1",), step=1,
                       update_modelValue="window.facewbSay.seek($event)", density="compact",
                       hide_details=True, id="say-slider")
            html.Div(f"frame {{{{ {FRAME} + 1 }}}} / {{{{ {N} }}}} · {{{{ {STATS} }}}}",
                     classes="text-caption", id="say-frame")
            with html.Div(classes="d-flex flex-wrap", id="say-phonemes"):
                v3.VChip("{{ m.phoneme }}", v_for=f"(m, i) in {MARKS}", key="i", size="x-small",
                         label=True, classes="ma-1",
                         color=(f"m.frame === {FRAME} ? 'primary' : undefined",),
                         title=("`${m.syllable ? m.syllable + ' ' : ''}viseme ${m.viseme}"
                                "${m.group ? ' ' + m.group : ''}, ${m.start_ms}-${m.end_ms} ms`",),
                         click="window.facewbSay.seek(m.frame)")
