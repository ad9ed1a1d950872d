"""Posture-regulation laws (docs/math.md, posture regulation): goal error in, action out.

Every law reads the posture observation (:class:`~wmr_gym.tasks.posture.PostureLayout`):
the goal error ``e = (e1, e2, e3)`` in the robot frame and its polar
coordinates ``rho = hypot(e1, e2)``, ``gamma = atan2(e2, e1)`` (bearing of
the goal from the heading) and ``delta = wrap(gamma - e3)``. The polar and
move-to-pose laws are undefined at ``rho = 0`` (Brockett's condition: no
smooth time-invariant feedback stabilizes a posture); below ``rho_min`` they
stop driving and turn in place, ``v = 0``, ``omega = k_turn e3``. The
default guard, 0.02 m, is the default success tolerance: below it a
localization noise of 1 cm already turns ``gamma`` at random, and a guard of
1e-6 m (enough without noise) would let the noise spin the robot.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.laws import sinc
from wmr_gym.core.validation import check_positives
from wmr_gym.robot.actions import ActionMap
from wmr_gym.robot.kinematics import wrap_angle

__all__ = ["PostureController", "CartesianRegulator", "PolarRegulator", "MoveToPoseController"]


def _flag(owner: str, name: str, value: Any) -> None:
    if not isinstance(value, bool):
        raise ValueError(f"{owner}.{name}: must be True or False, got {value!r}")


class PostureController(Controller):
    """A posture law used as a policy: ``(e, rho, gamma, delta)`` in, ``(v, omega)`` out.

    Parameters
    ----------
    layout : PostureLayout
        Where ``e`` and the polar coordinates sit in the observation.
    action_map : ActionMap
        Limits of the env it drives (absolute actions).
    rho_min : float
        Distance [m] below which the law turns in place (the singularity
        guard; 0.02 m, the default success tolerance).
    k_turn : float
        Gain [1/s] of the turn in place, ``omega = k_turn e3``.
    """

    def __init__(self, layout: Any, action_map: ActionMap, rho_min: float = 0.02,
                 k_turn: float = 2.0) -> None:
        super().__init__(layout, action_map)
        if not hasattr(layout, "polar"):
            raise ValueError(f"{type(self).__name__}: needs the posture observation "
                             f"(wmr_gym/UnicyclePosture-v0), got a {type(layout).__name__}")
        check_positives(type(self).__name__, rho_min=rho_min, k_turn=k_turn)
        self.rho_min, self.k_turn = float(rho_min), float(k_turn)

    def polar(self, observation: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """``(e1, e2, e3, rho, gamma, delta)`` from observations ``(..., obs_dim)``."""
        obs = self.observations(observation)
        e, p = obs[..., self.layout.error], obs[..., self.layout.polar]
        return e[..., 0], e[..., 1], e[..., 2], p[..., 0], p[..., 1], p[..., 2]

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        return np.stack(self.regulate(*self.polar(observation)), axis=-1)

    def regulate(self, e1: NDArray[np.float64], e2: NDArray[np.float64],
                 e3: NDArray[np.float64], rho: NDArray[np.float64],
                 gamma: NDArray[np.float64], delta: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(v [m/s], omega [rad/s])`` of the goal error and its polar coordinates:
        :meth:`law`, and below ``rho_min`` the turn in place."""
        v, w = self.law(e1, e2, e3, rho, gamma, delta)
        near = rho < self.rho_min
        return np.where(near, 0.0, v), np.where(near, self.turn_in_place(e3), w)

    def turn_in_place(self, e3: NDArray[np.float64]) -> NDArray[np.float64]:
        """``omega`` [rad/s] below ``rho_min``: ``k_turn e3`` (heading-free laws: 0)."""
        return self.k_turn * e3

    def law(self, e1: NDArray[np.float64], e2: NDArray[np.float64], e3: NDArray[np.float64],
            rho: NDArray[np.float64], gamma: NDArray[np.float64], delta: NDArray[np.float64]
            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(v [m/s], omega [rad/s])`` away from the singularity."""
        raise NotImplementedError

    @property
    def gains(self) -> dict[str, Any]:
        return {"rho_min": self.rho_min, "k_turn": self.k_turn}


class CartesianRegulator(PostureController):
    """Cartesian regulation of the position (the final heading is free).

    ``v = k1 e1``, ``omega = k2 gamma``: with ``V = rho^2 / 2``,
    ``dV/dt = -k1 e1^2 <= 0``, so ``rho`` never increases. A goal behind the
    robot makes it back up while it turns round (a cusp). With
    ``both_directions=True`` it points its rear at such a goal instead,
    ``omega = k2 (gamma - pi sign gamma)`` when ``e1 < 0``, and backs up
    straight to it (no needless reversal).

    Parameters
    ----------
    k1 : float
        [1/s]
    k2 : float
        [1/s]
    both_directions : bool
        Approach a goal behind the robot backwards.
    """

    def __init__(self, layout: Any, action_map: ActionMap, k1: float = 1.0, k2: float = 3.0,
                 both_directions: bool = False, rho_min: float = 0.02) -> None:
        super().__init__(layout, action_map, rho_min=rho_min)
        check_positives("CartesianRegulator", k1=k1, k2=k2)
        _flag("CartesianRegulator", "both_directions", both_directions)
        self.k1, self.k2, self.both_directions = float(k1), float(k2), both_directions

    def turn_in_place(self, e3: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros_like(e3)  # position only: the heading is left as it is

    def law(self, e1, e2, e3, rho, gamma, delta):  # noqa: D102
        bearing = gamma
        if self.both_directions:
            bearing = np.where(e1 < 0, gamma - np.pi * np.where(gamma < 0, -1.0, 1.0), gamma)
        return self.k1 * e1, self.k2 * bearing

    @property
    def gains(self) -> dict[str, Any]:
        return {"k1": self.k1, "k2": self.k2, "both_directions": self.both_directions,
                "rho_min": self.rho_min}


class PolarRegulator(PostureController):
    """Polar-coordinate regulation of the full posture (Aicardi et al., 1995).

    ``v = k1 rho cos gamma``,
    ``omega = k2 gamma + k1 cos(gamma) sinc(gamma) (gamma + k3 delta)``
    (``sin gamma cos gamma / gamma`` written with the unnormalized sinc, safe
    at ``gamma = 0``). ``V = (rho^2 + gamma^2 + k3 delta^2) / 2`` has
    ``dV/dt = -k1 rho^2 cos^2 gamma - k2 gamma^2 <= 0``.

    With ``both_directions=True`` a goal behind the robot (``|gamma| > pi/2``)
    is approached backwards: the law runs on the reversed robot
    (``gamma + pi``, ``delta + pi``, wrapped) and ``v`` changes sign.

    Parameters
    ----------
    k1 : float
        [1/s]
    k2 : float
        [1/s]
    k3 : float
        Weight of ``delta`` (dimensionless).
    both_directions : bool
        Approach goals behind the robot backwards.
    rho_min, k_turn : float
        Singularity guard (see :class:`PostureController`).
    """

    def __init__(self, layout: Any, action_map: ActionMap, k1: float = 1.0, k2: float = 3.0,
                 k3: float = 2.0, both_directions: bool = False, rho_min: float = 0.02,
                 k_turn: float = 2.0) -> None:
        super().__init__(layout, action_map, rho_min=rho_min, k_turn=k_turn)
        check_positives("PolarRegulator", k1=k1, k2=k2, k3=k3)
        _flag("PolarRegulator", "both_directions", both_directions)
        self.k1, self.k2, self.k3 = float(k1), float(k2), float(k3)
        self.both_directions = both_directions

    def law(self, e1, e2, e3, rho, gamma, delta):  # noqa: D102
        back = np.abs(gamma) > np.pi / 2 if self.both_directions else np.zeros_like(gamma, bool)
        g = np.where(back, wrap_angle(gamma + np.pi), gamma)
        d = np.where(back, wrap_angle(delta + np.pi), delta)
        v = self.k1 * rho * np.cos(g)
        w = self.k2 * g + self.k1 * np.cos(g) * sinc(g) * (g + self.k3 * d)
        return np.where(back, -v, v), w

    @property
    def gains(self) -> dict[str, Any]:
        return {"k1": self.k1, "k2": self.k2, "k3": self.k3,
                "both_directions": self.both_directions, "rho_min": self.rho_min,
                "k_turn": self.k_turn}


class MoveToPoseController(PostureController):
    """Move to pose, after Corke, *Robotics, Vision and Control*, §4.2, as
    PythonRobotics' ``move_to_pose`` implements it (its gains are the defaults).

    ``alpha = gamma`` (bearing of the goal), ``beta = wrap(e3 - alpha)``,
    ``v = k_rho rho``, ``omega = k_alpha alpha - k_beta beta``; when
    ``|alpha| > pi/2`` it drives backwards: ``alpha = wrap(gamma + pi)``,
    ``beta = wrap(e3 - alpha)``, ``v = -k_rho rho``. Locally stable for
    ``k_rho > 0``, ``k_beta > 0``, ``k_alpha - k_rho > 0``.

    Parameters
    ----------
    k_rho, k_alpha, k_beta : float
        [1/s]
    rho_min, k_turn : float
        Singularity guard (see :class:`PostureController`).
    """

    def __init__(self, layout: Any, action_map: ActionMap, k_rho: float = 9.0,
                 k_alpha: float = 15.0, k_beta: float = 3.0, rho_min: float = 0.02,
                 k_turn: float = 2.0) -> None:
        super().__init__(layout, action_map, rho_min=rho_min, k_turn=k_turn)
        check_positives("MoveToPoseController", k_rho=k_rho, k_alpha=k_alpha, k_beta=k_beta)
        if not k_alpha > k_rho:
            raise ValueError(f"MoveToPoseController.k_alpha: must exceed k_rho = {k_rho} for "
                             f"stability, got {k_alpha!r}")
        self.k_rho, self.k_alpha, self.k_beta = float(k_rho), float(k_alpha), float(k_beta)

    def law(self, e1, e2, e3, rho, gamma, delta):  # noqa: D102
        back = np.abs(gamma) > np.pi / 2
        alpha = np.where(back, wrap_angle(gamma + np.pi), gamma)
        beta = wrap_angle(e3 - alpha)
        v = self.k_rho * rho
        return np.where(back, -v, v), self.k_alpha * alpha - self.k_beta * beta

    @property
    def gains(self) -> dict[str, Any]:
        return {"k_rho": self.k_rho, "k_alpha": self.k_alpha, "k_beta": self.k_beta,
                "rho_min": self.rho_min, "k_turn": self.k_turn}
