"""The unicycle trajectory-tracking environment."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.envs.front import (
    ENV_OPTIONS,
    RESET_OPTIONS,
    action_space,
    check_action,
    check_env_options,
    check_open,
    check_seed,
    observation_space,
    parse_pose_options,
)
from wmr_gym.robot.actions import ActionMap
from wmr_gym.sim.simulator import Simulator
from wmr_gym.tasks.tracking.config import make_config
from wmr_gym.tasks.tracking.observation import ObservationLayout
from wmr_gym.tasks.tracking.simulator import TrackingSimulator

__all__ = ["TrackingTask", "UnicycleEnv", "UnicycleTrackingEnv"]


class TrackingTask:
    """What the tracking envs (single and vector) tell the shared env classes:
    options, reset options, configuration, simulator and observation space."""

    env_options = ENV_OPTIONS
    reset_options = RESET_OPTIONS
    config_factory = staticmethod(make_config)
    simulator_class = TrackingSimulator
    observation_space_of = staticmethod(observation_space)


class UnicycleEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """One robot of a task's simulator: the methods that every task's single env
    shares (:class:`UnicycleTrackingEnv`,
    :class:`~wmr_gym.tasks.posture.UnicyclePostureEnv`); a task's env sets the class
    attributes below and its docstring."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    #: The task's env options and ``reset`` options, configuration, simulator and
    #: observation space: set by the task's mixin (:class:`TrackingTask`,
    #: ``wmr_gym.envs.posture._PostureTask``), which its single and vector env share.
    env_options: tuple[str, ...]
    reset_options: tuple[str, ...]
    config_factory: Callable[..., Any]
    simulator_class: type[Simulator]
    observation_space_of: Callable[[Any], Any]

    def __init__(self, render_mode: str | None = None, **options: Any) -> None:
        check_env_options(type(self).__name__, options, self.env_options)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        self.config: Any = self.config_factory(**options)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config.dt)}
        self.sim = self.simulator_class(self.config, 1)
        self.observation_space = self.observation_space_of(self.sim)
        self.action_space = action_space()
        self._row = np.zeros(1, dtype=np.int64)
        self._trail: list[NDArray[np.float64]] = []
        self._started = False  # reset() has been called
        self._ended = False  # the episode terminated or truncated
        self._closed = False  # close() has been called
        self._renderer: Any = None
        #: Offset [m] of point B to draw, or ``None`` (set it to show point B).
        self.render_point_b: float | None = None

    @property
    def layout(self) -> ObservationLayout:
        """Named slices of the observation vector."""
        return self.sim.layout

    @property
    def action_map(self) -> ActionMap:
        """The action-to-command conversion (limits and mode)."""
        return self.config.action_map

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self.config.dt

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        check_open(self._closed, "reset")
        seed = check_seed(seed)  # everything is checked before the generator is touched
        poses = parse_pose_options(options, None, self.reset_options)
        self.sim.check_reset(**poses)
        super().reset(seed=seed)
        self.sim.reset(self._row, [self.np_random], **poses)
        self._started, self._ended = True, False
        self._trail = [self.sim.pose[0].copy()] if self.render_mode else []
        if self.render_mode == "human":
            self.render()
        return self.sim.obs[0].copy(), self.sim.info(0)

    def step(self, action: ArrayLike) -> tuple[NDArray[np.float32], float, bool, bool,
                                                dict[str, Any]]:
        """Advance one control period; see the class docstring for the pipeline.

        Raises
        ------
        ValueError
            If the action is not two finite real numbers (the state is left untouched).
        gymnasium.error.ResetNeeded
            Before the first :meth:`reset`, and after the episode ended
            (terminated or truncated): time does not run past the reference.
        gymnasium.error.ClosedEnvironmentError
            After :meth:`close`.
        """
        check_open(self._closed, "step")
        a = check_action(action)
        if not self._started:
            raise gym.error.ResetNeeded("step: call reset() before step()")
        if self._ended:
            raise gym.error.ResetNeeded("step: the episode ended (terminated or truncated); "
                                        "call reset() before step()")
        sim = self.sim
        sim.step(a.reshape(1, 2), self._row)
        if self.render_mode:
            self._trail.append(sim.pose[0].copy())
            if self.render_mode == "human":
                self.render()
        result = sim.row_result(0)
        self._ended = result[2] or result[3]
        return result

    def action_to_command(self, action: ArrayLike) -> NDArray[np.float64]:
        """SI command ``(v, omega)`` that ``action`` maps to now (before saturation)."""
        ff = self.sim.reference_rows(slice(0, 1))[0, 3:5]
        return self.action_map.to_command(action, ff)

    def command_to_action(self, command: ArrayLike) -> NDArray[np.float32]:
        """Normalized action for the SI command ``(v, omega)`` now."""
        ff = self.sim.reference_rows(slice(0, 1))[0, 3:5]
        return self.action_map.to_action(command, ff)

    def render(self) -> NDArray[np.uint8] | None:
        """The frame (``rgb_array``), or ``None`` (``human`` shows it).

        Raises
        ------
        gymnasium.error.ResetNeeded
            Before the first :meth:`reset` (there is no robot to draw).
        gymnasium.error.ClosedEnvironmentError
            After :meth:`close`.
        """
        check_open(self._closed, "render")
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode='rgb_array'")
            return None
        if not self._started:
            raise gym.error.ResetNeeded("render: call reset() before render()")
        from wmr_gym.envs.rendering import TrackingRenderer

        if self._renderer is None:
            self._renderer = TrackingRenderer()
        sim = self.sim
        frame = self._renderer.draw(sim.reference_path(0), self._trail, sim.pose[0],
                                    sim.reference_rows(slice(0, 1))[0], self.render_point_b)
        if self.render_mode == "human":
            self._renderer.show(frame, self.metadata["render_fps"])
            return None
        return frame

    def close(self) -> None:
        """Release the renderer; later ``reset``, ``step`` and ``render`` raise."""
        self._closed = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class UnicycleTrackingEnv(TrackingTask, UnicycleEnv):
    r"""Track a reference trajectory with a kinematic unicycle.

    ## Description

    A differential-drive robot, modelled as the unicycle
    ``xdot = v cos(theta), ydot = v sin(theta), thetadot = omega`` and
    stepped with the exact zero-order-hold update, must follow a reference
    ``p_d(t)``; ``theta_d, v_d, omega_d`` come from differential flatness.
    Between the policy and the pose sit what real robots have: wheel-speed
    and acceleration limits, the low-level velocity loop (a first-order
    lag), an input delay, slip and process noise; the policy sees the pose
    through localization noise. Math: ``docs/math.md``.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``; out-of-range values are clipped.

    | Num | ``action_mode="absolute"`` | ``action_mode="residual"``                         |
    |-----|----------------------------|----------------------------------------------------|
    | 0   | ``v = a0 * v_max`` [m/s]   | ``v = v_d + residual_scale * a0 * v_max``          |
    | 1   | ``omega = a1 * omega_max`` | ``omega = omega_d + residual_scale * a1 * omega_max`` |

    The command is then scaled, curvature kept, into the box and (with
    ``wheel_limits``) the wheel-speed diamond. :meth:`action_to_command` and
    :meth:`command_to_action` convert both ways.

    ## Observation Space

    ``Box(float32)``, laid out by :attr:`layout` (an
    :class:`~wmr_gym.tasks.tracking.observation.ObservationLayout`):

    | Index         | Observation                                 | Min       | Max      |
    |---------------|---------------------------------------------|-----------|----------|
    | 0             | ``e1``: error along the heading [m]         | ``-B``    | ``B``    |
    | 1             | ``e2``: error to the left [m]               | ``-B``    | ``B``    |
    | 2             | ``e3 = theta_d - theta`` wrapped [rad]      | ``-pi``   | ``pi``   |
    | 3             | ``v_d`` [m/s]                               | ``-10 v_max`` | ``10 v_max`` |
    | 4             | ``omega_d`` [rad/s]                         | ``-10 omega_max`` | ``10 omega_max`` |
    | 5 .. 5+3H-1   | preview: ``H`` future reference poses ``(dx, dy, dtheta)`` in the robot frame | ``-P``, ``-pi`` | ``P``, ``pi`` |
    | last 2        | previous normalized action (optional)       | ``-1``    | ``1``    |

    ``e`` is computed from the *measured* pose; ``B = 2 max_position_error + 1``,
    ``P = B + 10 v_max H stride dt``; values beyond a bound are clipped to it.
    ``info["error"]`` holds the true error.

    ## Rewards

    ``r = exp(-||e_p|| / sigma_p) * (1 - w_h + w_h (1 + cos e3) / 2) * (1 - w_e effort - w_s smoothness)``
    in ``[0, 1]`` from the true error (:mod:`wmr_gym.tasks.tracking.reward`); the terms are in
    ``info["reward_terms"]``. Every step earns ``>= 0``, so getting lost early
    never pays, and turning in place away from the reference earns nothing.

    ## Starting State

    The reference's start pose plus a random offset: position at a uniform
    direction and distance in ``[position_min, position_max]``, heading within
    ``+-heading_max`` (``initial_error``: ``"none"``, ``"small"`` 0.2 m / 0.2 rad,
    ``"large"`` 0.5–2 m / 3 rad). ``reset(options={"initial_pose": (x, y, theta)})``
    sets it. The low-level loop starts at the (saturated) nominal velocity.

    ## Episode End

    * Termination: the true position error ``||(e1, e2)||`` exceeds
      ``max_position_error`` (lost track).
    * Truncation: the reference ends (``duration / dt`` steps).

    ## Arguments

    | Argument            | Default         | Meaning                                                   |
    |---------------------|-----------------|-----------------------------------------------------------|
    | ``trajectory``      | ``"random"``    | family name, a Reference/ReferenceDistribution, or a CSV path (``t, x, y``) |
    | ``conditions``      | ``"realistic"`` | ``"ideal"``, ``"realistic"``, ``"harsh"``, a dict or ``Conditions`` |
    | ``robot``           | ``"pioneer3dx"``| ``"pioneer3dx"``, ``"turtlebot3_burger"``, a dict or ``RobotProfile`` |
    | ``dt``              | ``0.05``        | control period [s]                                        |
    | ``v_max``           | profile         | override of the driving-velocity limit [m/s]              |
    | ``omega_max``       | profile         | override of the steering-velocity limit [rad/s]           |
    | ``action_mode``     | ``"absolute"``  | ``"absolute"`` or ``"residual"``                          |
    | ``render_mode``     | ``None``        | ``"rgb_array"`` or ``"human"``                            |
    | ``initial_error``   | ``"small"``     | ``"none"``, ``"small"``, ``"large"``, a dict or ``InitialError`` |
    | ``observation``     | ``None``        | dict/``ObservationConfig``: ``preview_steps``, ``preview_stride``, ``previous_action`` |
    | ``reward``          | ``None``        | dict/``RewardConfig``                                     |
    | ``trajectory_kwargs``| ``None``       | constructor arguments of the family (``speed``, ``radius``, ``start``, ``reverse``, ``duration`` ...) |
    | ``residual_scale``  | ``0.5``         | share of the limits a residual action of 1 adds           |
    | ``max_position_error``| ``5.0``       | termination bound [m]                                     |
    | ``warn_infeasible`` | ``True``        | warn when a fixed reference exceeds the robot's limits    |

    Unknown arguments and invalid values raise ``ValueError`` naming the field.

    ## Version History

    * v0: initial version.
    """
