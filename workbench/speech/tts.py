"""espeak-ng through ctypes: text -> PCM audio and phonemes with their timing.

The library and its voice data come from the ``espeakng-loader`` wheel (libespeak-ng 1.52;
nothing is downloaded). It runs in synchronous mode (``AUDIO_OUTPUT_SYNCHRONOUS``) with
phoneme events switched on: ``espeak_Synth`` returns once the whole text is spoken, having
called our callback with every block of 16-bit samples and the events that fall in it.
Event type 7 (``espeakEVENT_PHONEME``) carries the phoneme mnemonic in ``id.string`` and
its position in the audio (``sample``, a sample index; ``audio_position`` is the same in
whole ms).

Repeatability: espeak-ng keeps state from one text to the next in function statics of its
wave generator (the pitch-flutter index among them) that nothing resets, so a text spoken
after others comes out a few samples longer or shorter, its phoneme boundaries shifted by up
to a millisecond. The engine therefore lives in a helper process that initialises espeak-ng
and never speaks: every text is spoken by a fresh fork of it, from the same pristine state,
so the same text, voice and rate always give the same samples and times (in every process).
Where ``os.fork`` does not exist the engine runs in-process instead (not repeatable). The
library is never terminated: ``espeak_Terminate`` hangs in synchronous mode (stack.md
§Speech); it goes with its process. Calls are serialised by a lock.
"""

from __future__ import annotations

import atexit
import ctypes
import functools
import os
import socket
import subprocess
import sys
import threading
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from workbench.errors import WorkbenchError

#: espeak_AUDIO_OUTPUT value: synthesise into the callback, return when done.
AUDIO_OUTPUT_SYNCHRONOUS = 2
#: espeak_Initialize option bit: raise phoneme events (mnemonics, not IPA).
INITIALIZE_PHONEME_EVENTS = 1
#: espeak_EVENT_TYPE values used here.
EVENT_LIST_TERMINATED = 0
EVENT_PHONEME = 7
#: espeak_Synth: positions count characters; the text is UTF-8.
POS_CHARACTER = 1
CHARS_UTF8 = 1
#: espeak_PARAMETER: speaking rate in words per minute.
PARAM_RATE = 1

#: Stress and emphasis marks espeak-ng may put in front of a phoneme mnemonic.
STRESS_MARKS = "'," + "%="


class TtsError(WorkbenchError):
    """espeak-ng could not be loaded, a voice could not be selected, or synthesis failed."""


class _EventId(ctypes.Union):
    _fields_ = [("number", ctypes.c_int), ("name", ctypes.c_char_p),
                ("string", ctypes.c_char * 8)]


class _Event(ctypes.Structure):
    # speak_lib.h espeak_EVENT
    _fields_ = [("type", ctypes.c_int), ("unique_identifier", ctypes.c_uint),
                ("text_position", ctypes.c_int), ("length", ctypes.c_int),
                ("audio_position", ctypes.c_int), ("sample", ctypes.c_int),
                ("user_data", ctypes.c_void_p), ("id", _EventId)]


_CALLBACK = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_short), ctypes.c_int,
                             ctypes.POINTER(_Event))


@dataclass(frozen=True)
class PhonemeEvent:
    """One phoneme espeak-ng spoke.

    Attributes
    ----------
    name
        The espeak-ng mnemonic without stress marks (``"eI"``, ``"tS;h"``, ``"_:"``).
    stress
        The stress / emphasis marks that preceded it (``"'"``, ``""``).
    start_ms, end_ms
        Where it lies in the audio, ms from the first sample (the end is the next
        phoneme's start, or the end of the audio).
    text_position
        1-based character position in the text of the word it belongs to.
    """

    name: str
    stress: str
    start_ms: float
    end_ms: float
    text_position: int

    @property
    def centre_ms(self) -> float:
        """Middle of the phoneme, ms."""
        return 0.5 * (self.start_ms + self.end_ms)


@dataclass(frozen=True, eq=False)
class Synthesis:
    """What espeak-ng made of a text.

    Attributes
    ----------
    text, voice
        The input and the espeak-ng voice name used.
    sample_rate
        Samples per second (22050 for the wheel's voices).
    audio
        (n,) int16 mono PCM samples.
    phonemes
        The phonemes in audio order, zero-length ones (word boundaries) dropped.
    """

    text: str
    voice: str
    sample_rate: int
    audio: np.ndarray
    phonemes: tuple[PhonemeEvent, ...]

    @property
    def duration_ms(self) -> float:
        """Length of the audio, ms."""
        return 1000.0 * len(self.audio) / self.sample_rate


class _Engine:
    """The loaded library, its sample rate and the callback's collecting buffers."""

    def __init__(self) -> None:
        try:
            import espeakng_loader
        except ImportError as exc:  # pragma: no cover - a declared dependency
            raise TtsError(f"espeak-ng is not installed (pip install espeakng-loader): {exc}"
                           ) from None
        try:
            lib = ctypes.CDLL(espeakng_loader.get_library_path())
        except OSError as exc:
            raise TtsError(f"cannot load libespeak-ng: {exc}") from None
        lib.espeak_Initialize.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p,
                                          ctypes.c_int]
        lib.espeak_Initialize.restype = ctypes.c_int
        lib.espeak_SetSynthCallback.argtypes = [_CALLBACK]
        lib.espeak_SetSynthCallback.restype = None
        lib.espeak_SetVoiceByName.argtypes = [ctypes.c_char_p]
        lib.espeak_SetVoiceByName.restype = ctypes.c_int
        lib.espeak_SetParameter.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.espeak_SetParameter.restype = ctypes.c_int
        lib.espeak_Synth.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_uint,
                                     ctypes.c_int, ctypes.c_uint, ctypes.c_uint,
                                     ctypes.c_void_p, ctypes.c_void_p]
        lib.espeak_Synth.restype = ctypes.c_int
        lib.espeak_Synchronize.restype = ctypes.c_int
        data = espeakng_loader.get_data_path().encode()
        rate = lib.espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, data,
                                     INITIALIZE_PHONEME_EVENTS)
        if rate <= 0:
            raise TtsError(f"espeak-ng failed to initialise (data {data.decode()})")
        self.lib = lib
        self.sample_rate = int(rate)
        self.lock = threading.Lock()
        self._blocks: list[np.ndarray] = []
        self._events: list[tuple[str, int, int]] = []
        self._callback = _CALLBACK(self._collect)  # kept alive as long as the engine
        lib.espeak_SetSynthCallback(self._callback)

    def _collect(self, wav, n: int, events) -> int:
        if n > 0 and wav:
            self._blocks.append(np.ctypeslib.as_array(wav, shape=(n,)).astype(np.int16))
        i = 0
        while events[i].type != EVENT_LIST_TERMINATED:
            e = events[i]
            if e.type == EVENT_PHONEME:
                raw = bytes(e.id.string).split(b"\0", 1)[0]
                self._events.append((raw.decode("utf-8", "replace"), int(e.sample),
                                     int(e.text_position)))
            i += 1
        return 0  # 0 = go on synthesising

    def speak(self, text: str, voice: str, rate: int | None
              ) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
        """Samples and raw (mnemonic, sample, text position) events of one text."""
        with self.lock:
            if self.lib.espeak_SetVoiceByName(voice.encode()) != 0:
                raise TtsError(f"espeak-ng voice {voice!r} failed to load")
            if rate is not None:
                self.lib.espeak_SetParameter(PARAM_RATE, int(rate), 0)
            self._blocks, self._events = [], []
            data = text.encode("utf-8") + b"\0"
            status = self.lib.espeak_Synth(data, len(data), 0, POS_CHARACTER, 0, CHARS_UTF8,
                                           None, None)
            self.lib.espeak_Synchronize()
            if rate is not None:
                self.lib.espeak_SetParameter(PARAM_RATE, DEFAULT_RATE, 0)
            if status != 0:
                raise TtsError(f"espeak-ng failed to synthesise {text!r} (error {status})")
            audio = (np.concatenate(self._blocks) if self._blocks
                     else np.zeros(0, dtype=np.int16))
            events, self._blocks, self._events = self._events, [], []
        return audio, events


def _serve(fd: int) -> None:
    """The helper process: a pristine engine; each request is spoken by a fork of it.

    Requests are ``(text, voice, rate)``; replies ``("ok", audio, events)`` or
    ``("error", message)``, sent by the fork, or by the helper when the fork died.
    """
    conn = Connection(fd)
    try:
        eng = _Engine()
    except TtsError as exc:
        conn.send(("error", str(exc)))
        return
    conn.send(("ready", eng.sample_rate))
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return
        pid = os.fork()
        if pid == 0:  # pragma: no cover - runs in the fork
            code = 0
            try:
                conn.send(("ok", *eng.speak(*request)))
            except TtsError as exc:
                conn.send(("error", str(exc)))
            except BaseException:
                code = 1
            finally:
                os._exit(code)
        _, status = os.waitpid(pid, 0)
        if status != 0:
            conn.send(("error", f"espeak-ng crashed speaking {request[0]!r} (status {status})"))


class _Helper:
    """The main process's end of the helper: start it, send texts, receive what it spoke."""

    #: Seconds to wait for the helper to start and for one text.
    TIMEOUT = 120.0

    def __init__(self) -> None:
        ours, theirs = socket.socketpair()
        root = str(Path(__file__).resolve().parents[2])  # the folder holding `workbench`
        # one thread: the helper forks, and a fork inherits no BLAS worker threads
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                   MKL_NUM_THREADS="1", PYTHONPATH=os.pathsep.join(
                       [root, *filter(None, [os.environ.get("PYTHONPATH")])]))
        code = f"from workbench.speech.tts import _serve; _serve({theirs.fileno()})"
        self.process = subprocess.Popen([sys.executable, "-c", code], pass_fds=(theirs.fileno(),),
                                        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                        env=env)
        theirs.close()
        self.conn = Connection(ours.detach())
        self.lock = threading.Lock()
        kind, value = self._reply()
        if kind != "ready":
            raise TtsError(value)
        self.sample_rate = int(value)
        atexit.register(self.close)

    def _reply(self) -> tuple:
        if not self.conn.poll(self.TIMEOUT):
            raise TtsError("espeak-ng did not answer (helper process timed out)")
        try:
            return self.conn.recv()
        except (EOFError, OSError) as exc:
            raise TtsError(f"the espeak-ng helper process ended ({exc or 'no reply'})") from None

    def speak(self, text: str, voice: str, rate: int | None
              ) -> tuple[np.ndarray, list[tuple[str, int, int]]]:
        with self.lock:
            self.conn.send((text, voice, rate))
            reply = self._reply()
        if reply[0] != "ok":
            raise TtsError(reply[1])
        return reply[1], reply[2]

    def close(self) -> None:
        self.conn.close()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover
            self.process.kill()


#: espeak-ng's default speaking rate, words per minute.
DEFAULT_RATE = 175


def _timed(events: list[tuple[str, int, int]], n_samples: int, rate: int
           ) -> tuple[PhonemeEvent, ...]:
    """Raw (mnemonic, sample, text position) events -> phonemes with start and end (ms)."""
    out = []
    for k, (raw, sample, pos) in enumerate(events):
        end = events[k + 1][1] if k + 1 < len(events) else n_samples
        if end <= sample:
            continue  # a zero-length word boundary (`_|`)
        name = raw.lstrip(STRESS_MARKS)
        out.append(PhonemeEvent(name, raw[: len(raw) - len(name)], 1000.0 * sample / rate,
                                1000.0 * end / rate, pos))
    return tuple(out)


@functools.cache
def engine() -> _Helper | _Engine:
    """The espeak-ng engine: the forking helper process (started on first use), or the
    library in this process where ``os.fork`` does not exist."""
    return _Helper() if hasattr(os, "fork") else _Engine()


def synthesize(text: str, voice: str, rate: int | None = None) -> Synthesis:
    """Speak ``text`` with an espeak-ng voice, keeping the audio and the phoneme timing.

    Parameters
    ----------
    text
        UTF-8 text (Chinese characters for ``cmn``, pinyin with tone digits for
        ``cmn-latn-pinyin``).
    voice
        espeak-ng voice name: ``"en"``, ``"en-us"``, ``"cmn"``, ``"cmn-latn-pinyin"``...
    rate
        Speaking rate in words per minute (espeak-ng's default 175 when ``None``).

    Returns
    -------
    Synthesis
        The same samples and times for the same arguments, every time.

    Raises
    ------
    TtsError
        The library cannot be loaded, the voice fails to load or synthesis fails.
    """
    eng = engine()
    audio, events = eng.speak(text, voice, rate)
    audio.setflags(write=False)
    return Synthesis(text, voice, eng.sample_rate, audio,
                     _timed(events, len(audio), eng.sample_rate))
