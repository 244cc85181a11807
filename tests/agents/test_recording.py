import imageio.v3 as iio
import numpy as np
import pytest
from helpers import data_scenario

from agents.expert import make_expert_env
from agents.recording import FrameRecorder, _mp4_plugin, check_video_path, save_animation
from relopush_env.errors import RelopushError


def test_recorder_keeps_evenly_spaced_frames_within_the_bound():
    env = make_expert_env("rgb_array", render_scale=20.0)
    env.reset(seed=0, options={"scenario": data_scenario("straight_push")})
    rec = FrameRecorder(period_s=0.1, max_frames=5)
    rec(env)
    for _ in range(30):
        env.step(np.array([0.5, 0.0]))
        rec(env)
    rec.finish(env)
    env.close()
    assert 2 <= len(rec.frames) <= 6  # the bound, plus the final frame
    steps = np.diff(rec.times[:-1])
    assert np.allclose(steps, steps[0])
    assert steps[0] == pytest.approx(rec.period_s)
    assert rec.period_s > 0.1  # doubled at least once
    assert rec.times[-1] == pytest.approx(3.0)
    assert rec.frames[0].shape == rec.frames[-1].shape
    assert rec.frames[0].dtype == np.uint8
    # The car moved: first and last frames differ.
    assert not np.array_equal(rec.frames[0], rec.frames[-1])


def test_recorder_needs_rgb_array_frames():
    env = make_expert_env(None)
    env.reset(seed=0, options={"scenario": data_scenario("straight_push")})
    with pytest.raises(RelopushError, match="rgb_array"):
        FrameRecorder()(env)
    env.close()


def test_gif_round_trip(tmp_path):
    frames = [np.full((20, 30, 3), v, dtype=np.uint8) for v in (0, 128, 255)]
    path = save_animation(frames, tmp_path / "a.gif", fps=10)
    back = iio.imread(path, index=None)
    assert back.shape[:3] == (3, 20, 30)
    assert back[2, ..., :3].min() == 255
    assert back[0, ..., :3].max() == 0
    assert not list(tmp_path.glob(".*tmp"))


def test_bad_video_names_and_missing_backend(tmp_path):
    with pytest.raises(RelopushError, match=r"\.gif or \.mp4"):
        check_video_path(tmp_path / "a.png")
    with pytest.raises(RelopushError, match="no frames"):
        save_animation([], tmp_path / "a.gif")
    if _mp4_plugin() is None:
        with pytest.raises(RelopushError, match="ffmpeg backend"):
            check_video_path(tmp_path / "a.mp4")
