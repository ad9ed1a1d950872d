"""The posture task's configuration: goals, success tolerance, reward, episode.

:func:`make_posture_config` validates the env's keyword arguments into one
frozen :class:`PostureConfig`; every default lives here.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

from wmr_gym.core.validation import (
    check_nonnegative,
    check_poses,
    check_positive,
    normalize_numbers,
    require,
    sub_config,
)
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.conditions import Conditions, get_conditions
from wmr_gym.robot.profiles import RobotProfile, get_robot
from wmr_gym.sim.simulator import check_episode_steps
from wmr_gym.tasks.posture.goals import GoalDistribution, get_goals
from wmr_gym.tasks.posture.observation import PostureLayout, PostureObservationConfig

__all__ = ["GoalTolerance", "PostureReward", "PostureConfig", "POSTURE_OPTIONS",
           "make_posture_config"]

#: Keyword arguments of the posture envs (besides ``render_mode``; the vector
#: env adds ``num_envs`` and ``autoreset_mode``).
POSTURE_OPTIONS = ("goals", "goal", "conditions", "robot", "dt", "v_max", "omega_max",
                   "duration", "tolerance", "reward", "observation", "max_distance")


@dataclasses.dataclass(frozen=True)
class GoalTolerance:
    """When the goal counts as reached (measured on the *true* pose).

    Parameters
    ----------
    position
        Largest distance ``rho`` to the goal [m].
    heading
        Largest ``|e3|`` [rad].
    dwell
        Time [s] both must hold, without a break, before the episode ends in success.
    """

    position: float = 0.02
    heading: float = 0.05
    dwell: float = 0.5

    def __post_init__(self) -> None:
        check_positive("GoalTolerance", "position", self.position)
        check_positive("GoalTolerance", "heading", self.heading, high=math.pi)
        check_nonnegative("GoalTolerance", "dwell", self.dwell, high=3600.0)
        normalize_numbers(self, ("position", "heading", "dwell"))

    def dwell_steps(self, dt: float) -> int:
        """Control periods of the dwell (at least 1)."""
        return max(1, math.ceil(self.dwell / dt - 1e-9))


@dataclasses.dataclass(frozen=True)
class PostureReward:
    """The posture reward (see :mod:`wmr_gym.tasks.posture.stage`).

    ``r = progress - time_cost - w_e effort - w_s smoothness + success_bonus [success]``
    with ``progress = Phi(after) - Phi(before)``,
    ``Phi = -(rho / progress_scale + heading_weight |e3| + precision_weight
    (ln(1 + rho / tol_xy) + ln(1 + |e3| / tol_theta)))`` (``tol``: the goal tolerance).

    Parameters
    ----------
    progress_scale
        Distance [m] worth one unit of reward.
    heading_weight
        Reward per radian of heading error removed [1/rad].
    time_cost
        Reward paid every control period (so standing still, dithering or
        spinning always lose).
    success_bonus
        Reward of the period in which the goal is reached (and held).
    effort_weight, smoothness_weight
        Weights of the squared normalized command and of its squared change.
    precision_weight
        Weight of the potential's logarithmic terms, whose slope near the goal
        is ``precision_weight / tol`` (the last centimetres pay).
    """

    progress_scale: float = 1.0
    heading_weight: float = 0.5
    time_cost: float = 0.01
    success_bonus: float = 5.0
    effort_weight: float = 0.005
    smoothness_weight: float = 0.01
    precision_weight: float = 0.0

    def __post_init__(self) -> None:
        check_positive("PostureReward", "progress_scale", self.progress_scale)
        fields = ("heading_weight", "time_cost", "success_bonus", "effort_weight",
                  "smoothness_weight", "precision_weight")
        for field in fields:
            check_nonnegative("PostureReward", field, getattr(self, field), high=1e6)
        normalize_numbers(self, ("progress_scale", *fields))


@dataclasses.dataclass(frozen=True)
class PostureConfig:
    """Everything that defines a posture-regulation task; built by
    :func:`make_posture_config`.

    Parameters
    ----------
    goals
        Distribution of the goal relative to the start pose.
    goal
        A fixed goal pose ``(x, y, theta)`` in the world [m, m, rad] (the start
        is then drawn around it), or ``None`` (the start is the origin).
    robot, conditions
        As in tracking.
    tolerance, reward, observation
        See their classes.
    dt
        Control period [s].
    duration
        Time limit [s] of an episode (truncation).
    max_distance
        The episode terminates (lost) when the true distance to the goal exceeds it [m].
    """

    goals: GoalDistribution
    goal: tuple[float, float, float] | None
    robot: RobotProfile
    conditions: Conditions
    tolerance: GoalTolerance
    reward: PostureReward
    observation: PostureObservationConfig
    dt: float = 0.05
    duration: float = 20.0
    max_distance: float = 10.0

    #: The action mode (the posture task has no feedforward to add a residual to).
    action_mode = "absolute"

    def __post_init__(self) -> None:
        check_positive("env", "dt", self.dt)
        check_positive("env", "duration", self.duration)
        check_positive("env", "max_distance", self.max_distance)
        check_episode_steps("duration", self.duration, self.dt)
        require(self.goals.max_distance < self.max_distance, "env", "max_distance",
                f"must exceed the farthest goal ({self.goals.max_distance} m), got "
                f"{self.max_distance}")
        normalize_numbers(self, ("dt", "duration", "max_distance"))

    @functools.cached_property
    def action_map(self) -> ActionMap:
        """Action-to-command conversion (absolute: ``v = a0 v_max``, ``omega = a1 omega_max``)."""
        return ActionMap(self.robot.v_max, self.robot.omega_max, "absolute", 0.5)

    @functools.cached_property
    def layout(self) -> PostureLayout:
        """Observation layout of this task."""
        return PostureLayout.from_config(self.observation)

    @property
    def n_steps(self) -> int:
        """Control periods per episode (the time limit over ``dt``)."""
        return int(self.duration / self.dt + 1e-9)

    @property
    def dwell_steps(self) -> int:
        """Control periods the tolerance must hold for success."""
        return self.tolerance.dwell_steps(self.dt)


def check_pose(name: str, pose: Any) -> tuple[float, float, float]:
    """A finite pose ``(x, y, theta)`` as a tuple of floats, or ``ValueError`` naming it."""
    p = check_poses(name, pose)
    return (float(p[0]), float(p[1]), float(p[2]))


def make_posture_config(goals: Any = "any", goal: Any = None, conditions: Any = "realistic",
                        robot: Any = "pioneer3dx", dt: float = 0.05, v_max: float | None = None,
                        omega_max: float | None = None, duration: float = 20.0,
                        tolerance: Any = None, reward: Any = None, observation: Any = None,
                        max_distance: float = 10.0) -> PostureConfig:
    """Validate the posture env's keyword arguments (see the env docstring)."""
    for name, value in (("v_max", v_max), ("omega_max", omega_max)):
        if value is not None:
            check_positive("env", name, value)
    return PostureConfig(
        goals=get_goals(goals), goal=None if goal is None else check_pose("env.goal", goal),
        robot=get_robot(robot).with_limits(v_max, omega_max),
        conditions=get_conditions(conditions), tolerance=sub_config(GoalTolerance, tolerance,
                                                              "tolerance"),
        reward=sub_config(PostureReward, reward, "reward"),
        observation=sub_config(PostureObservationConfig, observation, "observation"), dt=dt,
        duration=duration, max_distance=max_distance)
