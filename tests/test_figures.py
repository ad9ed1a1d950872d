"""The report's figures: one colour per policy in every figure."""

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
