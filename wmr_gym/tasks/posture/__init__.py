"""The posture-regulation task: drive the unicycle to a goal pose.

Its config, goals, observation, kernel stage and simulator; the envs are
:mod:`wmr_gym.envs.posture` (``wmr_gym/UnicyclePosture-v0``).
"""

from wmr_gym.tasks.posture.config import (
    POSTURE_OPTIONS,
    GoalTolerance,
    PostureConfig,
    PostureReward,
    make_posture_config,
)
from wmr_gym.tasks.posture.goals import (
    GOALS,
    GoalDistribution,
    compose,
    get_goals,
    invert,
    relative_pose,
)
from wmr_gym.tasks.posture.observation import PostureLayout, PostureObservationConfig
from wmr_gym.tasks.posture.simulator import PostureSimulator
from wmr_gym.tasks.posture.stage import POSTURE, POSTURE_TERMS, polar_coordinates

__all__ = [
    "GOALS",
    "POSTURE",
    "POSTURE_OPTIONS",
    "POSTURE_TERMS",
    "GoalDistribution",
    "GoalTolerance",
    "PostureConfig",
    "PostureLayout",
    "PostureObservationConfig",
    "PostureReward",
    "PostureSimulator",
    "compose",
    "get_goals",
    "invert",
    "make_posture_config",
    "polar_coordinates",
    "relative_pose",
]
