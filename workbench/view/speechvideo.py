"""A spoken utterance on a face: the lip gap per frame and the MP4 with its sound.

The video is rendered by the project's animation path (:func:`workbench.view.render.animate`)
into a silent temporary MP4; the utterance's WAV is then muxed in with imageio-ffmpeg's
ffmpeg binary (video stream copied, audio encoded as AAC) into a temporary file that is
renamed to the output only when complete.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from workbench.animation.fap import FapFrame
from workbench.atomic import atomic_path
from workbench.errors import FeaturePointError, WorkbenchError
from workbench.view.render import VIDEO_SUFFIXES, animate

#: Inner-lip points whose distance is the lip gap (upper and lower midpoint).
UPPER_LIP, LOWER_LIP = "2.2", "2.3"


def lip_gaps(rig, frames: Iterable[FapFrame]) -> np.ndarray:
    """Distance between the inner-lip midpoints 2.2 and 2.3 on the posed face, per frame.

    Parameters
    ----------
    rig
        A :class:`workbench.animation.rig.Rig`.
    frames
        Held FAP frames.

    Returns
    -------
    numpy.ndarray
        (n,) gaps in units of the model's MNS0 (mouth-nose separation).

    Raises
    ------
    FeaturePointError
        The model lacks 2.2 / 2.3, or its MNS0 cannot be measured.
    """
    model = rig.model
    mns0 = rig.kinematics.fapu.unit("MNS") * 1024.0 if rig.kinematics.fapu.MNS0 else None
    if not mns0:
        raise FeaturePointError(f"{model.name}: MNS0 cannot be measured (lip gap in MNS0)")
    points = [model.feature_point(i) for i in (UPPER_LIP, LOWER_LIP)]
    out = []
    for frame in frames:
        if all(p.vertex is not None and p.part == model.skin.name for p in points):
            skin = rig.pose(frame)[model.skin.name]
            a, b = skin[points[0].vertex], skin[points[1].vertex]
        else:  # a point not on the skin: the posed model places it
            posed = rig.deformed_model(frame)
            a, b = posed.position(UPPER_LIP), posed.position(LOWER_LIP)
        out.append(float(np.linalg.norm(a - b)) / mns0)
    return np.array(out)


def ffmpeg_exe() -> str:
    """The ffmpeg binary bundled with imageio-ffmpeg."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def mux(video: Path, wav: Path, output: Path) -> Path:
    """Copy ``video``'s stream and ``wav`` (as AAC) into ``output``, atomically.

    Raises
    ------
    WorkbenchError
        ffmpeg failed (its message is included).
    """
    with atomic_path(output) as tmp:
        cmd = [ffmpeg_exe(), "-y", "-loglevel", "error", "-i", str(video), "-i", str(wav),
               "-map", "0:v:0", "-map", "1:a:0", "-c:v", "copy", "-c:a", "aac", "-b:a",
               "128k", "-movflags", "+faststart", str(tmp)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise WorkbenchError(f"{output}: ffmpeg could not add the sound: "
                                 f"{done.stderr.strip().splitlines()[-1:] or done.returncode}")
    return output


def speech_video(rig, utterance, output: str | os.PathLike[str],
                 size: tuple[int, int] = (640, 480), view: str = "front",
                 progress: bool = True) -> Path:
    """Render an utterance on a rigged face into an MP4 with its sound.

    Parameters
    ----------
    rig
        A :class:`workbench.animation.rig.Rig`.
    utterance
        A :class:`workbench.speech.say.Utterance` (frames, fps, audio).
    output
        ``.mp4`` (or ``.m4v``, ``.mov``, ``.mkv``); replaced only once complete.
    size, view
        Picture size in pixels and camera (as :func:`workbench.view.render.animate`).
    progress
        Show the rendering progress bar.

    Returns
    -------
    Path
        ``output``. Its video lasts ``len(frames) / fps``, within half a frame of the audio.
    """
    output = Path(output)
    if output.suffix.lower() not in VIDEO_SUFFIXES:
        raise WorkbenchError(f"{output}: a video with sound is one of "
                             f"{', '.join(VIDEO_SUFFIXES)}")
    output.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{output.stem}.", dir=output.parent))
    try:
        silent = animate(rig, utterance.frames, work / f"silent{output.suffix}",
                         fps=utterance.fps, size=size, view=view,
                         n_frames=len(utterance.frames), progress=progress)
        wav = utterance.write_wav(work / "sound.wav")
        return mux(silent, wav, output)
    finally:
        shutil.rmtree(work, ignore_errors=True)
