"""Episode animations: frames of the environment's ``rgb_array`` render, evenly spaced in simulated time.

:class:`FrameRecorder` is an observer for :func:`agents.control.expert.execute_plan`: it keeps one frame every
``period_s`` of simulated time. An episode's length is not known in advance, so when more than ``max_frames``
frames are kept it drops every other one and doubles the period: the frames stay evenly spaced in time and the
memory bounded (``max_frames`` frames of ``H x W x 3`` bytes). :func:`save_animation` writes them as a GIF (Pillow)
or an MP4 (H.264 through imageio's ffmpeg plugin with the ffmpeg binary that the ``imageio-ffmpeg`` package
bundles, so no system ffmpeg is needed), atomically.
"""

from __future__ import annotations

import importlib.util
import os
import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from relopush_env.envs.push import PushEnv
from relopush_env.errors import RelopushError
from relopush_env.files import OutputError, atomic_write_bytes, check_output_file, describe_os_error

#: Animation formats by file suffix.
VIDEO_SUFFIXES = (".gif", ".mp4")


class FrameRecorder:
    """Keeps frames of an environment every ``period_s`` of simulated time (module docstring).

    Args:
        period_s: Simulated time between kept frames at first, seconds.
        max_frames: Most frames kept (at least 2).
    """

    def __init__(self, period_s: float = 0.25, max_frames: int = 300) -> None:
        if not period_s > 0.0:
            raise RelopushError(f"frame period must be > 0 s, got {period_s!r}")
        if max_frames < 2:
            raise RelopushError(f"max_frames must be >= 2, got {max_frames!r}")
        self.period_s = period_s
        self.max_frames = max_frames
        self.frames: list[np.ndarray] = []
        self.times: list[float] = []

    def __call__(self, env: gym.Env[Any, Any]) -> None:
        """Keep a frame if ``period_s`` has passed since the last one."""
        t = _sim_time(env)
        if self.times and t < self.times[-1] + self.period_s - 1e-9:
            return
        self._keep(env, t)

    def finish(self, env: gym.Env[Any, Any]) -> None:
        """Keep the final state's frame (if it is not the last kept one)."""
        t = _sim_time(env)
        if not self.times or t > self.times[-1] + 1e-9:
            self._keep(env, t)

    def _keep(self, env: gym.Env[Any, Any], t: float) -> None:
        if env.render_mode != "rgb_array":
            raise RelopushError(
                f"recording frames needs an environment made with render_mode='rgb_array', not {env.render_mode!r}"
            )
        frame = env.render()
        assert isinstance(frame, np.ndarray)
        self.frames.append(frame)
        self.times.append(t)
        if len(self.frames) > self.max_frames:
            self.frames = self.frames[::2]
            self.times = self.times[::2]
            self.period_s *= 2.0


def _sim_time(env: gym.Env[Any, Any]) -> float:
    base = env.unwrapped
    if not isinstance(base, PushEnv):
        raise RelopushError(f"recording frames needs a push environment, got {type(base).__name__}")
    return base.world.time


def check_video_path(path: str | Path) -> Path:
    """The path, if its suffix is a known animation format and that format can be written here.

    Raises:
        RelopushError: Unknown suffix, or ``.mp4`` without the ``imageio-ffmpeg`` package.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise RelopushError(f"{p}: expected a {' or '.join(VIDEO_SUFFIXES)} file name")
    if suffix == ".mp4" and not mp4_available():
        raise RelopushError(f"{p}: writing MP4 needs the imageio-ffmpeg package (pip install imageio-ffmpeg)")
    return p


def mp4_available() -> bool:
    """Whether MP4 can be written here (the ``imageio-ffmpeg`` package, a dependency of relopush, is installed)."""
    return importlib.util.find_spec("imageio_ffmpeg") is not None


def even_frames(stack: np.ndarray) -> np.ndarray:
    """Frames ``(N, H, W, 3)`` padded by repeating their last row and column to an even height and width.

    H.264 in the yuv420p pixel format every player reads stores colour at half resolution, so both sizes must be
    even; padding keeps every pixel instead of letting the writer rescale the picture.
    """
    _, h, w, _ = stack.shape
    return np.pad(stack, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def save_animation(frames: list[np.ndarray], path: str | Path, fps: float = 12.0) -> Path:
    """Write frames ``(H, W, 3)`` uint8 as a GIF or MP4 (by suffix), atomically. Returns the path written.

    An MP4 has the frames padded to an even size (:func:`even_frames`), one video frame per frame at ``fps``.

    Raises:
        RelopushError: No frames, unknown suffix, or MP4 without ``imageio-ffmpeg`` (:func:`check_video_path`).
    """
    import imageio.v3 as iio

    p = check_video_path(path)
    if not frames:
        raise RelopushError(f"{p}: no frames to write")
    if not fps > 0.0:
        raise RelopushError(f"frame rate must be > 0, got {fps!r}")
    stack = np.stack(frames)
    if p.suffix.lower() == ".gif":
        data = iio.imwrite("<bytes>", stack, extension=".gif", duration=round(1000.0 / fps), loop=0)
        return atomic_write_bytes(p, data)
    # The rename below must not replace a symbolic link, a FIFO or a device either (as atomic_write_bytes).
    check_output_file(p)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        # ffmpeg writes to a file name: a temporary file in the same folder, renamed when complete.
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".mp4", dir=p.parent)
    except OSError as exc:
        raise OutputError(f"{p}: cannot write: {describe_os_error(exc)}") from None
    os.close(fd)
    try:
        iio.imwrite(tmp, even_frames(stack), plugin="FFMPEG", fps=fps, macro_block_size=2)
        os.replace(tmp, p)
    except OSError as exc:
        raise OutputError(f"{p}: cannot write: {describe_os_error(exc)}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p
