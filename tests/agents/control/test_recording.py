import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from helpers import data_scenario

import agents.control.recording
from agents.control.expert import make_expert_env
from agents.control.recording import FrameRecorder, check_video_path, even_frames, save_animation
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
    assert check_video_path(tmp_path / "a.MP4") == tmp_path / "a.MP4"


def test_mp4_without_imageio_ffmpeg_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(agents.control.recording, "mp4_available", lambda: False)
    with pytest.raises(RelopushError, match=r"needs the imageio-ffmpeg package \(pip install imageio-ffmpeg\)"):
        save_animation([np.zeros((4, 4, 3), np.uint8)], tmp_path / "a.mp4")
    assert list(tmp_path.iterdir()) == []


def read_mp4(path):
    """Frames and frame rate of an MP4, read with imageio-ffmpeg's bundled ffmpeg (independent of the writer)."""
    gen = imageio_ffmpeg.read_frames(str(path))
    try:
        meta = next(gen)
        w, h = meta["size"]
        frames = [np.frombuffer(f, np.uint8).reshape(h, w, 3) for f in gen]
    finally:
        gen.close()
    return frames, meta["fps"]


def test_mp4_round_trip_without_a_system_ffmpeg(tmp_path, monkeypatch):
    # No ffmpeg on PATH: the binary bundled with imageio-ffmpeg writes the file.
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    values = (0, 60, 120, 180, 240, 30, 200)
    frames = [np.full((21, 31, 3), v, dtype=np.uint8) for v in values]
    frames[3][:, 15:] = 10  # left half light, right half dark
    path = save_animation(frames, tmp_path / "out" / "a.mp4", fps=10)
    assert path == tmp_path / "out" / "a.mp4"
    back, fps = read_mp4(path)
    assert fps == pytest.approx(10.0)
    assert len(back) == len(values)
    assert back[0].shape == (22, 32, 3)  # padded to even sizes
    for i, (frame, v) in enumerate(zip(back, values, strict=True)):
        if i != 3:
            assert abs(float(frame.mean()) - v) < 3.0
    assert back[3][:, :14].mean() > 170
    assert back[3][:, 17:].mean() < 20
    assert sorted(p.name for p in path.parent.iterdir()) == ["a.mp4"]


def test_even_frames_repeat_the_last_row_and_column():
    stack = np.arange(2 * 3 * 5 * 3, dtype=np.uint8).reshape(2, 3, 5, 3)
    even = even_frames(stack)
    assert even.shape == (2, 4, 6, 3)
    assert np.array_equal(even[:, :3, :5], stack)
    assert np.array_equal(even[:, 3, :5], stack[:, 2])
    assert np.array_equal(even[:, :3, 5], stack[:, :, 4])
    assert even_frames(even).shape == even.shape
