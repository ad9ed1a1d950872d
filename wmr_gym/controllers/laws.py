"""The tracking laws of docs/math.md §4–6, plus open loop and Kanayama.

Every law maps ``(e1, e2, e3, v_d, omega_d)`` to ``(v, omega)`` and returns
exactly the feedforward ``(v_d, omega_d)`` at ``e = 0``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller
from wmr_gym.core.validation import check_positives
from wmr_gym.robot.actions import ActionMap
from wmr_gym.tasks.tracking.observation import ObservationLayout

__all__ = [
    "FeedforwardController",
    "LinearizedController",
    "NonlinearController",
    "PointBController",
    "KanayamaController",
    "sinc",
]


def sinc(x: ArrayLike) -> NDArray[np.float64]:
    """``sin(x) / x`` with the value 1 at 0 (numpy's ``np.sinc`` is normalized)."""
    return np.sinc(np.asarray(x, dtype=np.float64) / np.pi)


class FeedforwardController(Controller):
    """Open loop: apply the nominal inputs ``(v_d, omega_d)`` and ignore ``e``."""

    #: The law's name in the reports and the tuned-gains file.
    name = "feedforward"

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        _, _, _, v_d, w_d = self.split(observation)
        return np.stack([v_d, w_d], axis=-1)


class LinearizedController(Controller):
    """Approximate linearization (§4).

    ``v = v_d cos e3 + k1 e1``, ``omega = omega_d + k2 e2 + k3 e3`` with
    ``k1 = k3 = 2 zeta a`` and ``k2 = (a^2 - omega_d^2) / v_d``: closed-loop poles
    ``-2 zeta a`` and ``-zeta a +- j a sqrt(1 - zeta^2)`` on lines and circles.

    Singularity: ``k2`` blows up as ``v_d -> 0``. The law uses
    ``v_d`` bounded away from zero, ``sign(v_d) max(|v_d|, v_min)``, so
    ``|k2| <= a^2 / v_min``. With ``scheduled=True`` it uses the De Luca et
    al. schedule instead: ``a = sqrt(omega_d^2 + b v_d^2)``,
    ``k2 = b |v_d|``, ``omega = omega_d + k2 sign(v_d) e2 + k3 e3`` (no singularity).

    Parameters
    ----------
    zeta : float
        Damping, ``0 < zeta < 1``.
    a : float
        Natural frequency [rad/s] (fixed design).
    scheduled : bool
        Use the gain schedule.
    b : float
        Schedule gain [rad^2/m^2] (``scheduled=True``).
    v_min : float
        Speed floor [m/s] in ``k2``'s denominator.
    """

    #: The law's name in the reports and the tuned-gains file.
    name = "linearized"

    def __init__(self, layout: ObservationLayout, action_map: ActionMap, zeta: float = 0.7,
                 a: float = 2.0, scheduled: bool = False, b: float = 2.0,
                 v_min: float = 0.05) -> None:
        super().__init__(layout, action_map)
        check_positives("LinearizedController", a=a, b=b, v_min=v_min)
        if not 0 < zeta < 1:
            raise ValueError(f"LinearizedController.zeta: must be in (0, 1), got {zeta!r}")
        self.zeta, self.a, self.scheduled, self.b, self.v_min = zeta, a, scheduled, b, v_min

    @property
    def gains(self) -> dict[str, Any]:
        return {"zeta": self.zeta, "a": self.a, "scheduled": self.scheduled, "b": self.b,
                "v_min": self.v_min}

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        e1, e2, e3, v_d, w_d = self.split(observation)
        sign = np.where(v_d < 0, -1.0, 1.0)
        if self.scheduled:
            a = np.sqrt(w_d**2 + self.b * v_d**2)
            k1 = k3 = 2 * self.zeta * a
            k2e2 = self.b * np.abs(v_d) * sign * e2
        else:
            k1 = k3 = 2 * self.zeta * self.a
            v_safe = sign * np.maximum(np.abs(v_d), self.v_min)
            k2e2 = (self.a**2 - w_d**2) / v_safe * e2
        v = v_d * np.cos(e3) + k1 * e1
        w = w_d + k2e2 + k3 * e3
        return np.stack([v, w], axis=-1)


class NonlinearController(Controller):
    """The globally asymptotically stable nonlinear law (§5).

    ``v = v_d cos e3 + k1 e1``,
    ``omega = omega_d + k2 v_d (sin e3 / e3) e2 + k3 e3``,
    ``k1 = k3 = 2 zeta sqrt(omega_d^2 + b v_d^2)``, ``k2 = b``. Lyapunov function
    ``V = (k2/2)(e1^2 + e2^2) + e3^2/2`` with ``dV/dt = -k1 k2 e1^2 - k3 e3^2``.
    Works in reverse (``v_d < 0``). Defaults are WPILib's Ramsete values.

    Parameters
    ----------
    zeta : float
        Damping, ``0 < zeta < 1``.
    b : float
        Gain ``> 0`` [rad^2/m^2].
    """

    #: The law's name in the reports and the tuned-gains file.
    name = "nonlinear"

    def __init__(self, layout: ObservationLayout, action_map: ActionMap, zeta: float = 0.7,
                 b: float = 2.0) -> None:
        super().__init__(layout, action_map)
        check_positives("NonlinearController", b=b)
        if not 0 < zeta < 1:
            raise ValueError(f"NonlinearController.zeta: must be in (0, 1), got {zeta!r}")
        self.zeta, self.b = zeta, b

    @property
    def gains(self) -> dict[str, Any]:
        return {"zeta": self.zeta, "b": self.b}

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        e1, e2, e3, v_d, w_d = self.split(observation)
        k1 = k3 = 2 * self.zeta * np.sqrt(w_d**2 + self.b * v_d**2)
        v = v_d * np.cos(e3) + k1 * e1
        w = w_d + self.b * v_d * sinc(e3) * e2 + k3 * e3
        return np.stack([v, w], axis=-1)


class PointBController(Controller):
    """Input-output linearization at point B, ``b`` ahead of the axle (§6).

    In the robot frame (the observation has no absolute pose), with ``u`` the
    desired B velocity plus feedback on the B error: ``v = u_1``,
    ``omega = u_2 / b``. Then ``de_B/dt = -K e_B``: each component decays as
    ``exp(-k t)`` when ``k1 = k2 = k`` (with ``k1 != k2`` the gains act along
    and across the heading and ``||e_B||`` decays at least as ``exp(-min k t)``).

    Parameters
    ----------
    b : float
        Offset of B [m], ``!= 0``; ``b < 0`` for reverse driving.
    k1, k2 : float
        Gains [1/s] along and across the heading.
    reference : {"shifted", "point"}
        ``"shifted"``: B follows the B point of the reference unicycle,
        ``p_d + b (cos theta_d, sin theta_d)``, so the axle converges to
        ``p_d``. ``"point"``: B itself follows ``p_d`` (a path for point B,
        square corners included); the axle then trails by ``b``.
    """

    #: The law's name in the reports and the tuned-gains file.
    name = "point_b"

    def __init__(self, layout: ObservationLayout, action_map: ActionMap, b: float = 0.3,
                 k1: float = 2.0, k2: float = 2.0, reference: str = "shifted") -> None:
        super().__init__(layout, action_map)
        if not (np.isfinite(b) and b != 0):
            raise ValueError(f"PointBController.b: must be a nonzero number, got {b!r}")
        check_positives("PointBController", k1=k1, k2=k2)
        if reference not in ("shifted", "point"):
            raise ValueError(f"PointBController.reference: 'shifted' or 'point', got "
                             f"{reference!r}")
        self.b, self.k1, self.k2, self.reference = float(b), k1, k2, reference
        self.tracked_point_offset = self.b if reference == "point" else 0.0

    @property
    def gains(self) -> dict[str, Any]:
        return {"b": self.b, "k1": self.k1, "k2": self.k2, "reference": self.reference}

    def b_error(self, observation: ArrayLike) -> NDArray[np.float64]:
        """B error ``y_B,d - y_B`` in the robot frame [m], ``(..., 2)``."""
        e1, e2, e3, _, _ = self.split(observation)
        if self.reference == "point":
            return np.stack([e1 - self.b, e2], axis=-1)
        return np.stack([e1 + self.b * (np.cos(e3) - 1), e2 + self.b * np.sin(e3)], axis=-1)

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        e1, e2, e3, v_d, w_d = self.split(observation)
        c, s = np.cos(e3), np.sin(e3)
        if self.reference == "point":
            ff1, ff2 = v_d * c, v_d * s
        else:
            ff1, ff2 = v_d * c - self.b * w_d * s, v_d * s + self.b * w_d * c
        err = self.b_error(observation)
        u1 = ff1 + self.k1 * err[..., 0]
        u2 = ff2 + self.k2 * err[..., 1]
        return np.stack([u1, u2 / self.b], axis=-1)


class KanayamaController(Controller):
    """Kanayama et al. (1990): ``v = v_d cos e3 + kx e1``,
    ``omega = omega_d + v_d (ky e2 + ktheta sin e3)``; needs ``v_d > 0``.

    Parameters
    ----------
    kx : float
        [1/s]
    ky : float
        [1/m^2]
    ktheta : float
        [1/m]; ``ky = ktheta^2 / 4`` is critically damped.
    """

    #: The law's name in the reports and the tuned-gains file.
    name = "kanayama"

    def __init__(self, layout: ObservationLayout, action_map: ActionMap, kx: float = 2.0,
                 ky: float = 4.0, ktheta: float = 4.0) -> None:
        super().__init__(layout, action_map)
        check_positives("KanayamaController", kx=kx, ky=ky, ktheta=ktheta)
        self.kx, self.ky, self.ktheta = kx, ky, ktheta

    @property
    def gains(self) -> dict[str, Any]:
        return {"kx": self.kx, "ky": self.ky, "ktheta": self.ktheta}

    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        e1, e2, e3, v_d, w_d = self.split(observation)
        v = v_d * np.cos(e3) + self.kx * e1
        w = w_d + v_d * (self.ky * e2 + self.ktheta * np.sin(e3))
        return np.stack([v, w], axis=-1)
