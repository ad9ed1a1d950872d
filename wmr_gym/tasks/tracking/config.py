"""Resolving the environment's keyword arguments into one validated configuration."""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections.abc import Mapping
from typing import Any

from wmr_gym.core.validation import check_positive, normalize_numbers, require, sub_config
from wmr_gym.references.base import Reference, ReferenceDistribution
from wmr_gym.references.families import make_reference
from wmr_gym.references.feasibility import check_feasibility
from wmr_gym.references.random_smooth import RandomSmoothFamily
from wmr_gym.robot.actions import ACTION_MODES, ActionMap
from wmr_gym.robot.conditions import Conditions, InitialError, get_conditions, get_initial_error
from wmr_gym.robot.profiles import RobotProfile, get_robot
from wmr_gym.sim.simulator import check_episode_steps
from wmr_gym.tasks.tracking.observation import ObservationConfig, ObservationLayout
from wmr_gym.tasks.tracking.reward import RewardConfig

__all__ = ["TrackingConfig", "make_config"]

@dataclasses.dataclass(frozen=True)
class TrackingConfig:
    """Everything that defines a tracking task; built by :func:`make_config`.

    Parameters
    ----------
    reference
        A fixed reference or a distribution drawn per episode.
    robot
        Robot profile, with the env's ``v_max``/``omega_max`` applied.
    conditions, initial_error, reward, observation
        See their classes.
    dt
        Control period [s].
    action_mode, residual_scale
        See :class:`~wmr_gym.robot.actions.ActionMap`.
    max_position_error
        Episode terminates when the true ``||(e1, e2)||`` exceeds this [m].
    """

    reference: Reference | ReferenceDistribution
    robot: RobotProfile
    conditions: Conditions
    initial_error: InitialError
    reward: RewardConfig
    observation: ObservationConfig
    dt: float = 0.05
    action_mode: str = "absolute"
    residual_scale: float = 0.5
    max_position_error: float = 5.0

    def __post_init__(self) -> None:
        check_positive("env", "dt", self.dt)
        require(self.action_mode in ACTION_MODES, "env", "action_mode",
                f"must be one of {ACTION_MODES}, got {self.action_mode!r}")
        check_positive("env", "residual_scale", self.residual_scale)
        check_positive("env", "max_position_error", self.max_position_error)
        check_episode_steps("trajectory", self.reference.duration, self.dt)
        normalize_numbers(self, ("dt", "residual_scale", "max_position_error"))

    @functools.cached_property
    def action_map(self) -> ActionMap:
        """Action-to-command conversion of this task."""
        return ActionMap(self.robot.v_max, self.robot.omega_max, self.action_mode,
                         self.residual_scale)

    @functools.cached_property
    def layout(self) -> ObservationLayout:
        """Observation layout of this task."""
        return ObservationLayout.from_config(self.observation)

    @property
    def n_steps(self) -> int:
        """Control periods per episode (the reference's duration over ``dt``)."""
        return int(self.reference.duration / self.dt + 1e-9)


def make_config(trajectory: Any = "random", conditions: Any = "realistic",
                robot: Any = "pioneer3dx", dt: float = 0.05, v_max: float | None = None,
                omega_max: float | None = None, action_mode: str = "absolute",
                initial_error: Any = "small", reward: Any = None, observation: Any = None,
                trajectory_kwargs: Mapping[str, Any] | None = None, residual_scale: float = 0.5,
                max_position_error: float = 5.0, warn_infeasible: bool = True
                ) -> TrackingConfig:
    """Validate the env's keyword arguments (see the env docstring) into a config."""
    require(isinstance(warn_infeasible, bool), "env", "warn_infeasible",
            f"must be True or False, got {warn_infeasible!r}")
    for name, value in (("v_max", v_max), ("omega_max", omega_max)):
        if value is not None:
            check_positive("env", name, value)
    check_positive("env", "dt", dt)
    profile = get_robot(robot).with_limits(v_max, omega_max)
    ref = make_reference(trajectory, profile, trajectory_kwargs)
    config = TrackingConfig(
        reference=ref, robot=profile, conditions=get_conditions(conditions),
        initial_error=get_initial_error(initial_error),
        reward=sub_config(RewardConfig, reward, "reward"),
        observation=sub_config(ObservationConfig, observation, "observation"), dt=float(dt),
        action_mode=action_mode, residual_scale=residual_scale,
        max_position_error=max_position_error)
    if warn_infeasible and isinstance(ref, Reference):
        report = check_feasibility(ref, profile)
        if report.exceeds_limits or (report.stops and ref.persistent):
            warnings.warn(f"{type(ref).__name__} on {profile.name}: {report}", stacklevel=3)
    if warn_infeasible and isinstance(ref, RandomSmoothFamily) and (
            ref.speed_range[1] > profile.v_max):
        warnings.warn(f"RandomSmoothFamily on {profile.name}: speed_range reaches "
                      f"{ref.speed_range[1]:g} m/s, above v_max {profile.v_max:g} m/s; the "
                      "draws faster than v_max are infeasible", stacklevel=3)
    return config
