"""The trajectory-tracking task on the shared simulator: its stage and parameters."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from wmr_gym.sim.simulator import Simulator
from wmr_gym.sim.state import make_params
from wmr_gym.tasks.tracking.stage import TRACKING, TRACKING_STAGE

__all__ = ["TrackingSimulator"]


class TrackingSimulator(Simulator):
    """State and physics of ``num_envs`` robots tracking a reference trajectory.

    Parameters
    ----------
    config : TrackingConfig
        The task.
    num_envs : int
        Number of robots (rows).
    """

    task = TRACKING
    stage = TRACKING_STAGE

    def kernel_params(self) -> NDArray[np.float64]:
        """The kernel's parameter vector of this task: every field of
        :class:`~wmr_gym.sim.state.KernelParams`, by name (the robot's, from
        :meth:`robot_params`, and the task's)."""
        c = self.config
        rw, ob, layout = c.reward, c.observation, self.layout
        return make_params({
            **self.robot_params(),
            "residual": c.action_mode == "residual",
            "residual_scale": c.residual_scale,
            "max_position_error": c.max_position_error,
            "reward_scale": rw.position_scale,
            "reward_heading": rw.heading_weight,
            "reward_effort": rw.effort_weight,
            "reward_smooth": rw.smoothness_weight,
            "reward_smooth_gain": 1.0 / rw.smoothness_scale**2,
            "preview_steps": ob.preview_steps,
            "preview_stride": ob.preview_stride,
            "previous_action": ob.previous_action,
            "obs_error": layout.error.start,
            "obs_feedforward": layout.feedforward.start,
            "obs_preview": layout.preview.start,
            "obs_previous_action": layout.previous_action.start,
            "error_bound": self.error_bound,
            **dict(zip(("v_d_bound", "omega_d_bound", "preview_bound"), self.observation_bounds,
                       strict=True)),
            "start_position_min": c.initial_error.position_min,
            "start_position_max": c.initial_error.position_max,
            "start_heading_max": c.initial_error.heading_max,
            "ref_last": self._grid.size - 1,
            "ref_mask": self.ref_mask,
        }, TRACKING)

    @property
    def error_bound(self) -> float:
        """Bound [m] on the observed ``|e1|, |e2|``: ``2 max_position_error + 1``."""
        return 2.0 * self.config.max_position_error + 1.0

    @property
    def observation_bounds(self) -> tuple[float, float, float]:
        """Bounds on the observed ``|v_d|`` [m/s], ``|omega_d|`` [rad/s] (10x the
        limits) and preview ``|dx|, |dy|`` [m]; values beyond are clipped."""
        c = self.config
        horizon = c.observation.preview_steps * c.observation.preview_stride * c.dt
        return (10.0 * c.robot.v_max, 10.0 * c.robot.omega_max,
                self.error_bound + 10.0 * c.robot.v_max * horizon)

    def check_reset(self, initial_poses: NDArray[np.float64] | None = None) -> None:
        """Raise ``ValueError`` where :meth:`reset` would refuse these poses (an
        env calls it before it touches its generators); tracking refuses none
        that :func:`~wmr_gym.envs.front.parse_pose_options` accepts."""

