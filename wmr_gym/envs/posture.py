"""The posture-regulation envs: drive the unicycle to a goal pose, no trajectory."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from wmr_gym.envs.env import UnicycleEnv
from wmr_gym.envs.vector_env import UnicycleVectorEnv
from wmr_gym.tasks.posture.config import POSTURE_OPTIONS, make_posture_config
from wmr_gym.tasks.posture.simulator import PostureSimulator

__all__ = ["POSTURE_RESET_OPTIONS", "UnicyclePostureEnv", "UnicyclePostureVectorEnv",
           "posture_observation_space"]

#: Keys of the posture envs' ``reset(options=...)``.
POSTURE_RESET_OPTIONS = ("initial_pose", "goal_pose")


def posture_observation_space(sim: PostureSimulator) -> spaces.Box:
    """The flat ``float32`` observation Box of a posture simulator (see the env docstring)."""
    layout, bound = sim.layout, sim.error_bound
    low = np.zeros(layout.size)
    high = np.zeros(layout.size)
    low[layout.error], high[layout.error] = (-bound, -bound, -np.pi), (bound, bound, np.pi)
    low[layout.polar], high[layout.polar] = (0.0, -np.pi, -np.pi), (bound, np.pi, np.pi)
    low[layout.trig], high[layout.trig] = -1.0, 1.0
    if layout.has_near_field:
        tol = sim.config.tolerance
        turn = np.log1p(np.pi / tol.heading)
        low[layout.near], high[layout.near] = (0.0, -turn), (np.log1p(bound / tol.position),
                                                             turn)
    low[layout.previous_action], high[layout.previous_action] = -1.0, 1.0
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class _PostureTask:
    """What the posture envs tell the shared env classes: options, config,
    simulator and observation space."""

    env_options = POSTURE_OPTIONS
    reset_options = POSTURE_RESET_OPTIONS
    config_factory = staticmethod(make_posture_config)
    simulator_class = PostureSimulator
    observation_space_of = staticmethod(posture_observation_space)


class UnicyclePostureEnv(_PostureTask, UnicycleEnv):
    r"""Drive a kinematic unicycle to a goal pose ``(x_g, y_g, theta_g)``.

    ## Description

    Posture regulation, the second problem of motion control: no trajectory,
    only a goal pose. By Brockett's condition no smooth time-invariant
    feedback of the state stabilizes a posture of the unicycle, so the
    tracking laws do not solve it; dedicated laws (Cartesian, polar,
    move-to-pose: :mod:`wmr_gym.controllers.posture`) do. The robot, its
    limits and the conditions (lag, delay, slip, noise) are those of
    ``wmr_gym/UnicycleTracking-v0``: the same simulator and kernel run both.
    Math: ``docs/math.md``, posture regulation.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: ``v = a0 v_max`` [m/s], ``omega = a1 omega_max``
    [rad/s]; out-of-range values are clipped, then the command is scaled,
    curvature kept, into the box and (with ``wheel_limits``) the wheel diamond.

    ## Observation Space

    ``Box(float32)`` of :attr:`layout` (a :class:`~wmr_gym.tasks.posture.PostureLayout`),
    from the *measured* pose:

    | Index | Observation                                                    | Min     | Max    |
    |-------|----------------------------------------------------------------|---------|--------|
    | 0     | ``e1``: goal position along the heading [m]                    | ``-B``  | ``B``  |
    | 1     | ``e2``: goal position to the left [m]                          | ``-B``  | ``B``  |
    | 2     | ``e3 = theta_g - theta`` wrapped [rad]                         | ``-pi`` | ``pi`` |
    | 3     | ``rho = hypot(e1, e2)`` [m]                                    | ``0``   | ``B``  |
    | 4     | ``gamma = atan2(e2, e1)``: bearing of the goal [rad]           | ``-pi`` | ``pi`` |
    | 5     | ``delta = wrap(gamma - e3)``: bearing in the goal frame [rad]  | ``-pi`` | ``pi`` |
    | 6–11  | ``cos, sin`` of ``gamma``, ``delta``, ``e3``                   | ``-1``  | ``1``  |
    | 12–13 | ``observation={"near_field": True}``: ``ln(1 + rho / tol_xy)``, ``sign(e3) ln(1 + |e3| / tol_theta)`` | ``0``, ``-L`` | ``ln(1 + B / tol_xy)``, ``L`` |
    | next 2 | previous normalized action (``observation={"previous_action": True}``) | ``-1`` | ``1`` |

    ``B = 2 max_distance + 1``, ``L = ln(1 + pi / tol_theta)``; ``tol``: the goal
    tolerance. ``info["error"]`` holds the true ``e``.

    ## Rewards

    ``r = progress - time_cost - w_e effort - w_s smoothness + success_bonus [success]``,
    ``progress = Phi(after) - Phi(before)``, ``Phi = -(rho / progress_scale +
    heading_weight |e3| + precision_weight (ln(1 + rho / tol_xy) + ln(1 + |e3| /
    tol_theta)))`` from the *true* error. The progress is a potential
    difference, so driving back and forth near the goal or spinning in
    place earns nothing and every period costs ``time_cost``: only reaching
    the goal pays. Terms in ``info["reward_terms"]``.

    ## Starting State

    The goal is drawn relative to the start (``goals``: distance, bearing
    and heading ranges, presets ``"any"``, ``"ahead"``, ``"behind"``,
    ``"lateral"``, ``"rotation"``). The start is the origin, or with a fixed
    ``goal`` it is drawn around the goal. ``reset(options={"initial_pose":
    ..., "goal_pose": ...})`` sets either or both. The robot starts at rest.

    ## Episode End

    * Termination, success: ``rho <= tolerance.position`` (0.02 m) and
      ``|e3| <= tolerance.heading`` (0.05 rad) on the true pose, held for
      ``tolerance.dwell`` (0.5 s); ``info["is_success"]`` is then ``True``.
    * Termination, lost: ``rho > max_distance``.
    * Truncation: ``duration`` seconds.

    ## Arguments

    | Argument       | Default          | Meaning                                                  |
    |----------------|------------------|----------------------------------------------------------|
    | ``goals``      | ``"any"``        | preset name, dict of ``GoalDistribution`` fields (``distance``, ``bearing``, ``heading`` ranges) |
    | ``goal``       | ``None``         | fixed goal pose ``(x, y, theta)`` [m, m, rad]            |
    | ``conditions`` | ``"realistic"``  | ``"ideal"``, ``"realistic"``, ``"harsh"``, a dict or ``Conditions`` |
    | ``robot``      | ``"pioneer3dx"`` | profile name, dict or ``RobotProfile``                   |
    | ``dt``         | ``0.05``         | control period [s]                                       |
    | ``v_max``, ``omega_max`` | profile | limits [m/s], [rad/s]                                   |
    | ``duration``   | ``20.0``         | time limit [s]                                           |
    | ``tolerance``  | ``None``         | dict/``GoalTolerance``: ``position`` [m], ``heading`` [rad], ``dwell`` [s] |
    | ``reward``     | ``None``         | dict/``PostureReward``                                   |
    | ``observation``| ``None``         | dict: ``previous_action``, ``near_field``                |
    | ``max_distance``| ``10.0``        | lost bound [m]                                           |
    | ``render_mode``| ``None``         | ``"rgb_array"`` or ``"human"``                           |

    Unknown arguments and invalid values raise ``ValueError`` naming the field.

    ## Version History

    * v0: initial version.
    """

    def goal_pose(self) -> np.ndarray:
        """This episode's goal pose ``(x, y, theta)`` [m, m, rad]."""
        return self.sim.goal_poses(slice(0, 1))[0]


class UnicyclePostureVectorEnv(_PostureTask, UnicycleVectorEnv):
    """``num_envs`` copies of :class:`UnicyclePostureEnv`, batched.

    The same kernel as the single env: with ``reset(seed=s)``, row ``i``
    follows a single env reset with ``seed=s + i``. ``autoreset_mode``:
    ``"next_step"`` or ``"same_step"``; ``reset(options=...)`` takes
    ``initial_pose`` and ``goal_pose`` as ``(3,)`` or ``(num_envs, 3)``.
    See :class:`~wmr_gym.envs.vector_env.UnicycleTrackingVectorEnv` for the rest.
    """

    def goal_poses(self) -> np.ndarray:
        """Every row's goal pose ``(num_envs, 3)`` [m, m, rad]."""
        return self.sim.goal_poses()
