"""Episode animations: frames of the environment's ``rgb_array`` render, evenly spaced in simulated time.

:class:`FrameRecorder` is an observer for :func:`agents.expert.execute_plan`: it keeps one frame every
``period_s`` of simulated time. An episode's length is not known in advance, so when more than ``max_frames``
frames are kept it drops every other one and doubles the period: the frames stay evenly spaced in time and the
memory bounded (``max_frames`` frames of ``H x W x 3`` bytes). :func:`save_animation` writes them as a GIF (Pillow,
always available) or an MP4 (needs an ffmpeg backend for imageio: ``imageio-ffmpeg`` or ``av``), atomically.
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
from relopush_env.files import atomic_write_bytes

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
        RelopushError: Unknown suffix, or ``.mp4`` without an ffmpeg backend for imageio.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise RelopushError(f"{p}: expected a {' or '.join(VIDEO_SUFFIXES)} file name")
    if suffix == ".mp4" and _mp4_plugin() is None:
        raise RelopushError(
            f"{p}: writing MP4 needs an ffmpeg backend for imageio (pip install imageio-ffmpeg, or av); use --gif"
        )
    return p


def _mp4_plugin() -> str | None:
    """The imageio plugin that writes MP4 here (``pyav`` or ``FFMPEG``), or None."""
    if importlib.util.find_spec("av") is not None:
        return "pyav"
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        return "FFMPEG"
    return None


def save_animation(frames: list[np.ndarray], path: str | Path, fps: float = 12.0) -> Path:
    """Write frames ``(H, W, 3)`` uint8 as a GIF or MP4 (by suffix), atomically. Returns the path written.

    Raises:
        RelopushError: No frames, unknown suffix, or MP4 without a backend (:func:`check_video_path`).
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
    plugin = _mp4_plugin()
    assert plugin is not None  # check_video_path raised otherwise
    p.parent.mkdir(parents=True, exist_ok=True)
    # The ffmpeg backends write to a file name: a temporary file in the same folder, renamed when complete.
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".mp4", dir=p.parent)
    os.close(fd)
    try:
        iio.imwrite(tmp, stack, plugin=plugin, fps=fps)
        os.replace(tmp, p)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return p
