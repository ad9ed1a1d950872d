"""The report's figures: one colour per policy in every figure; the episode GIF."""

import numpy as np

from wmr_gym.controllers import BASELINES
from wmr_gym.controllers.gains import GAIN_SPACES
from wmr_gym.evaluation.figures import policy_colour, policy_styles
from wmr_gym.evaluation.harness import TUNED_SUFFIX
from wmr_gym.evaluation.posture import POSTURE_LAWS


def test_every_shipped_policy_has_a_colour_of_its_own():
    names = [*BASELINES, *(f"{b}{TUNED_SUFFIX}" for b in GAIN_SPACES),
             "ppo", "sac", "td3", "ppo_posture", *POSTURE_LAWS]
    colours = [policy_colour(n) for n in names]
    assert len(set(colours)) == len(names)


def test_a_policy_keeps_its_colour_whatever_else_a_figure_shows():
    alone = policy_styles(["linearized"])["linearized"]
    among = policy_styles(["ppo", "kanayama", "linearized", "mine"])["linearized"]
    assert alone == among and alone["linestyle"] == "-"
    assert policy_styles(["ppo"])["ppo"]["linestyle"] == "--"
    assert policy_styles(["point_b_tuned"])["point_b_tuned"]["linestyle"] == "-."
    assert policy_colour("mine") == policy_colour("mine")  # a stable hash


def test_the_episode_gif_has_every_frame_at_its_size_and_rate(tmp_path):
    from PIL import Image

    from wmr_gym.evaluation.figures import write_gif

    frames = [np.full((40, 40, 3), 25 * i, dtype=np.uint8) for i in range(5)]
    write_gif(tmp_path / "e.gif", frames, fps=10, size=24)
    with Image.open(tmp_path / "e.gif") as gif:
        assert gif.n_frames == 5 and gif.size == (24, 24)
        assert gif.info["duration"] == 100 and gif.info["loop"] == 0
        gif.seek(3)
        assert abs(int(np.asarray(gif.convert("RGB"))[12, 12, 0]) - 75) <= 2
