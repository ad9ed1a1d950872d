"""Posture regulation: drive the unicycle to a goal pose, on the tracking task's simulator.

``import wmr_gym`` registers ``wmr_gym/UnicyclePosture-v0`` (with a native
vector entry point for ``gym.make_vec``).
"""

from wmr_gym.envs.posture import (
    POSTURE_RESET_OPTIONS,
    UnicyclePostureEnv,
    UnicyclePostureVectorEnv,
    posture_observation_space,
)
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
    "POSTURE_RESET_OPTIONS",
    "POSTURE_TERMS",
    "GoalDistribution",
    "GoalTolerance",
    "PostureConfig",
    "PostureLayout",
    "PostureObservationConfig",
    "PostureReward",
    "PostureSimulator",
    "UnicyclePostureEnv",
    "UnicyclePostureVectorEnv",
    "compose",
    "get_goals",
    "invert",
    "make_posture_config",
    "polar_coordinates",
    "posture_observation_space",
    "relative_pose",
]
