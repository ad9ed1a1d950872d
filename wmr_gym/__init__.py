"""wmr-gym: a Gymnasium benchmark for wheeled-mobile-robot trajectory tracking.

``import wmr_gym`` registers ``wmr_gym/UnicycleTracking-v0`` and
``wmr_gym/UnicyclePosture-v0`` (each with a native vector entry point for
``gym.make_vec``).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from wmr_gym.core.schedule import set_threads, threads
from wmr_gym.core.version import VERSION
from wmr_gym.envs.env import UnicycleTrackingEnv
from wmr_gym.envs.posture import UnicyclePostureEnv, UnicyclePostureVectorEnv
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.references.base import Reference, ReferenceDistribution
from wmr_gym.references.families import FAMILIES, make_reference
from wmr_gym.references.feasibility import FeasibilityReport, check_feasibility
from wmr_gym.references.splines import SplineReference
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.conditions import CONDITIONS, INITIAL_ERRORS, Conditions, InitialError
from wmr_gym.robot.kinematics import tracking_error, unicycle_step, wrap_angle
from wmr_gym.robot.profiles import ROBOTS, RobotProfile
from wmr_gym.tasks.tracking.config import TrackingConfig, make_config
from wmr_gym.tasks.tracking.observation import ObservationConfig, ObservationLayout
from wmr_gym.tasks.tracking.reward import RewardConfig

__version__ = VERSION

__all__ = [
    "ENV_ID",
    "POSTURE_ENV_ID",
    "ActionMap",
    "CONDITIONS",
    "Conditions",
    "FAMILIES",
    "FeasibilityReport",
    "INITIAL_ERRORS",
    "InitialError",
    "ObservationConfig",
    "ObservationLayout",
    "ROBOTS",
    "Reference",
    "ReferenceDistribution",
    "RewardConfig",
    "RobotProfile",
    "SplineReference",
    "TrackingConfig",
    "UnicyclePostureEnv",
    "UnicyclePostureVectorEnv",
    "UnicycleTrackingEnv",
    "UnicycleTrackingVectorEnv",
    "check_feasibility",
    "make_config",
    "make_reference",
    "set_threads",
    "threads",
    "tracking_error",
    "unicycle_step",
    "wrap_angle",
]

#: The registered id of the tracking task.
ENV_ID = "wmr_gym/UnicycleTracking-v0"
#: The registered id of the posture-regulation task.
POSTURE_ENV_ID = "wmr_gym/UnicyclePosture-v0"

for _id, _single, _vector in (
        (ENV_ID, "wmr_gym.envs.env:UnicycleTrackingEnv",
         "wmr_gym.envs.vector_env:UnicycleTrackingVectorEnv"),
        (POSTURE_ENV_ID, "wmr_gym.envs.posture:UnicyclePostureEnv",
         "wmr_gym.envs.posture:UnicyclePostureVectorEnv")):
    if _id not in registry:
        register(id=_id, entry_point=_single, vector_entry_point=_vector)
