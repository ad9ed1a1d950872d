"""Rendering: human mode draws into a window, rgb_array frames feed RecordVideo."""

import warnings

import gymnasium as gym
import matplotlib
import numpy as np
import pytest

from wmr_gym import ENV_ID

matplotlib.use("Agg")  # no display here: the "window" is an Agg figure


def test_human_mode_updates_a_window_each_step():
    env = gym.make(ENV_ID, render_mode="human", trajectory="circle", conditions="ideal")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*non-interactive.*")
        env.reset(seed=0)
        renderer = env.unwrapped._renderer
        fig, _ = renderer._window
        first = np.asarray(renderer._image.get_array()).copy()
        for _ in range(20):
            env.step(np.array([1.0, 0.0], np.float32))  # off the circle: the robot moves
        latest = np.asarray(renderer._image.get_array())
    assert first.shape == latest.shape and first.shape[2] == 3
    assert not np.array_equal(first, latest)  # the window shows the new state
    assert env.render() is None  # human mode returns nothing
    env.close()
    assert renderer._window is None and not matplotlib.pyplot.fignum_exists(fig.number)


def test_record_video_writes_an_episode(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.wrappers.RecordVideo(
        gym.make(ENV_ID, render_mode="rgb_array", trajectory="line",
                 trajectory_kwargs={"duration": 1.0}),
        str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_frame_shows_both_axis_labels_whole():
    import gymnasium as gym

    import wmr_gym

    env = gym.make(wmr_gym.ENV_ID, render_mode="rgb_array", trajectory="figure_eight")
    env.reset(seed=0)
    env.render()
    renderer = env.unwrapped._renderer
    fig, ax = renderer.fig, renderer.ax
    canvas_renderer = fig.canvas.get_renderer()
    for label in (ax.xaxis.label, ax.yaxis.label):
        box = label.get_window_extent(canvas_renderer)
        assert box.x0 >= 0 and box.y0 >= 0, label.get_text()
        assert box.x1 <= fig.bbox.width and box.y1 <= fig.bbox.height, label.get_text()


def test_a_renderer_that_drew_other_frames_draws_what_a_fresh_one_draws():
    """The renderer moves its artists from frame to frame instead of drawing them anew:
    each frame is the fresh renderer's, pixel for pixel, whatever came before (a
    trail or none, point B or none, another reference)."""
    from wmr_gym.envs.rendering import TrackingRenderer

    s = np.linspace(0.0, 2 * np.pi, 200)
    trail = [np.array([1.0 + 0.01 * i, 0.02 * i, 0.1]) for i in range(120)]
    reused = TrackingRenderer()
    for i, (steps, point_b) in enumerate([(0, None), (5, None), (60, 0.3), (0, 0.3),
                                          (119, None)]):
        reference = (1.0 + 0.2 * i) * np.c_[np.cos(s), np.sin(s)]
        pose = np.array([1.0 + 0.01 * steps, 0.02 * steps, 0.7 * i])
        args = (reference, trail[:steps], pose, np.array([0.5, 0.2, 0.0]), point_b)
        frame = reused.draw(*args)
        np.testing.assert_array_equal(frame, TrackingRenderer().draw(*args), err_msg=str(i))
