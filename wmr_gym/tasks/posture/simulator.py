"""The posture task on the shared simulator: the goal is a reference at rest."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wmr_gym.core.rng import GeneratorBank
from wmr_gym.core.validation import check_poses
from wmr_gym.sim import kernel as _kernel
from wmr_gym.sim.simulator import Simulator
from wmr_gym.sim.state import make_params
from wmr_gym.tasks.posture.config import PostureConfig
from wmr_gym.tasks.posture.goals import compose, invert
from wmr_gym.tasks.posture.stage import POSTURE, POSTURE_STAGE

__all__ = ["PostureSimulator"]

class PostureSimulator(Simulator):
    """State and physics of ``num_envs`` robots regulated to goal poses.

    The same arrays, robot, conditions and compiled kernel as tracking
    (:class:`~wmr_gym.sim.simulator.Simulator`); each row's reference is
    its goal pose with ``v_d = omega_d = 0`` (a table of one sample), and the
    kernel runs the posture stage (:mod:`wmr_gym.tasks.posture.stage`).

    Parameters
    ----------
    config : PostureConfig
    num_envs : int
    """

    task = POSTURE
    stage = POSTURE_STAGE

    def _init_reference(self, n: int) -> None:
        self._horizon = 0
        self._grid = np.zeros(1)  # one sample: the goal
        self.streamed = False
        self.ref_mask = -1
        self.ref_table = np.zeros((n, 1, len(_kernel.REF_COLUMNS)))
        self.ref_table[:, 0, 5] = 1.0  # cos theta_g of the goal (0, 0, 0)
        self.emitter = _kernel.NO_STREAM
        self.streams = np.zeros((0, 1))
        self.ref_u = np.zeros((n, self.config.goals.n_uniforms))
        self._reset_args = None  # the goals are drawn in Python: reset_where calls reset

    def kernel_params(self) -> NDArray[np.float64]:
        """Every field of :class:`~wmr_gym.sim.state.KernelParams` that the posture stage reads."""
        c: PostureConfig = self.config  # type: ignore[assignment]
        rw, layout = c.reward, self.layout
        values: dict[str, Any] = {
            **self.robot_params(),
            "residual": False,
            "residual_scale": 0.5,
            "max_distance": c.max_distance,
            "progress_scale": rw.progress_scale,
            "goal_heading_weight": rw.heading_weight,
            "goal_effort_weight": rw.effort_weight,
            "goal_smooth_weight": rw.smoothness_weight,
            "time_cost": rw.time_cost,
            "success_bonus": rw.success_bonus,
            "precision_weight": rw.precision_weight,
            "preview_steps": 0,
            "preview_stride": 1,
            "previous_action": c.observation.previous_action,
            "obs_error": layout.error.start,
            "obs_polar": layout.polar.start,
            "obs_trig": layout.trig.start,
            "obs_near": layout.near.start if layout.has_near_field else -1,
            "obs_previous_action": layout.previous_action.start,
            "error_bound": self.error_bound,
            "goal_tolerance_xy": c.tolerance.position,
            "goal_tolerance_theta": c.tolerance.heading,
            "dwell_steps": c.dwell_steps,
            "ref_last": 0,
            "ref_mask": -1,
        }
        return make_params(values, POSTURE)

    @property
    def error_bound(self) -> float:
        """Bound [m] on the observed ``|e1|, |e2|, rho``: ``2 max_distance + 1``."""
        return 2.0 * self.config.max_distance + 1.0

    @property
    def observation_bounds(self) -> tuple[float, float, float]:
        raise AttributeError("the posture task has no feedforward or preview to bound")

    def check_reset(self, initial_poses: NDArray[np.float64] | None = None,
                    goal_poses: NDArray[np.float64] | None = None) -> None:
        """Raise ``ValueError`` where :meth:`reset` would refuse these poses (before
        an env touches its generators)."""
        c: PostureConfig = self.config  # type: ignore[assignment]
        if initial_poses is None:
            return
        goal = goal_poses if goal_poses is not None else c.goal
        if goal is None:
            return
        goal = np.broadcast_to(np.asarray(goal, dtype=np.float64), np.shape(initial_poses))
        far = np.hypot(*(goal[..., :2] - initial_poses[..., :2]).reshape(-1, 2).T)
        if np.any(far > c.max_distance):
            raise ValueError(f"goal_pose: farther than max_distance = {c.max_distance} m from "
                             f"the start (distance {far.max():.3g} m)")

    def reset(self, rows: NDArray[np.int64], rngs: Sequence[np.random.Generator] | GeneratorBank,
              initial_poses: NDArray[np.float64] | None = None,
              goal_poses: NDArray[np.float64] | None = None) -> None:
        """Start new episodes in ``rows``, one generator per row.

        Each generator draws what ``rng.random(11)`` would: 6 uniforms as in
        tracking (the start-offset ones unused), then the 5 of the goal
        distribution. With neither pose given, the start is the origin, or
        (with ``config.goal``) the goal is fixed and the start is drawn
        around it. A given start gets a drawn goal relative to it (or the
        fixed one); a given goal gets a drawn start; both are used as given.

        Parameters
        ----------
        rows : ndarray of int, shape (m,)
        rngs : sequence of m generators, or GeneratorBank
        initial_poses, goal_poses : ndarray, shape (m, 3), optional
            World poses ``(x, y, theta)`` [m, m, rad], finite.

        Raises
        ------
        ValueError
            If a given pose is not finite, or a start and a goal given
            together lie farther apart than ``max_distance`` (nothing is drawn).
        """
        rows = np.asarray(rows, dtype=np.int64)
        c: PostureConfig = self.config  # type: ignore[assignment]
        given = {}
        for name, poses in (("initial_pose", initial_poses), ("goal_pose", goal_poses)):
            if poses is not None:  # checked before anything is drawn or written
                given[name] = check_poses(name, np.asarray(poses).reshape(rows.size, 3),
                                          ((rows.size, 3),))
        fixed = None if c.goal is None else np.broadcast_to(np.asarray(c.goal), (rows.size, 3))
        start, goal = given.get("initial_pose"), given.get("goal_pose", fixed)
        self.check_reset(start, given.get("goal_pose"))
        own = _kernel.RESET_UNIFORMS
        u = self.episode_uniforms(rows, rngs, c.goals.n_uniforms)
        relative = c.goals.relative(u[:, own:])
        if start is None and goal is None:
            start = np.zeros((rows.size, 3))
        if goal is None:
            goal = compose(start, relative)
        elif start is None:
            start = compose(goal, invert(relative))
        self.ref_u[rows] = u[:, own:]
        table = np.zeros((rows.size, 5))
        table[:, :3] = goal
        self.ref_table[rows, 0] = _kernel.kernel_table(table)
        self._step_kernel.reset_rows(rows, u, np.ascontiguousarray(start), True, self._st,
                                     self.ref_table, self.params, self._out)

    def reference_path(self, i: int = 0) -> NDArray[np.float64]:
        """The goal position ``(1, 2)`` [m] of row ``i``."""
        return self.ref_table[i, :1, :2].copy()

    def goal_poses(self, rows: NDArray[np.int64] | slice = slice(None)) -> NDArray[np.float64]:
        """Goal poses ``(m, 3)`` of ``rows`` [m, m, rad] (a copy)."""
        return self.ref_table[rows, 0, :3].copy()
