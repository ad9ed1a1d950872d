"""Goal poses of the posture task: a distribution relative to the start, and pose algebra.

A goal is drawn *relative to the robot's start pose*: at a distance ``d`` and
a bearing ``beta`` (measured from the start heading, counter-clockwise), with
a heading ``psi`` relative to the start heading. Bearings beyond ``pi/2`` put
the goal behind the robot; ``d = 0`` is a pure rotation in place.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.validation import coerce, is_real, require

__all__ = ["GoalDistribution", "GOALS", "get_goals", "compose", "invert", "relative_pose"]


def compose(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The pose ``b``, given in the frame of pose ``a``, in ``a``'s frame's parent:
    ``a (+) b``. Poses ``(..., 3)``: ``(x [m], y [m], theta [rad])``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([a[..., 0] + c * b[..., 0] - s * b[..., 1],
                     a[..., 1] + s * b[..., 0] + c * b[..., 1], a[..., 2] + b[..., 2]], -1)


def invert(a: ArrayLike) -> NDArray[np.float64]:
    """The inverse pose: ``a (+) invert(a) = 0``. Poses ``(..., 3)``."""
    a = np.asarray(a, dtype=np.float64)
    c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
    return np.stack([-c * a[..., 0] - s * a[..., 1], s * a[..., 0] - c * a[..., 1], -a[..., 2]],
                    -1)


def relative_pose(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Pose ``b`` in the frame of pose ``a``: ``invert(a) (+) b``, ``(..., 3)``."""
    return compose(invert(a), b)


def _range(owner: str, field: str, value: Any, high: float) -> tuple[float, float]:
    ok = (isinstance(value, (tuple, list)) and len(value) == 2
          and all(is_real(v) and math.isfinite(v) for v in value))
    require(ok, owner, field, f"must be a pair (low, high) of finite numbers, got {value!r}")
    low, top = float(value[0]), float(value[1])
    require(0 <= low <= top <= high, owner, field,
            f"must satisfy 0 <= low <= high <= {high:g}, got {value!r}")
    return low, top


@dataclasses.dataclass(frozen=True)
class GoalDistribution:
    """Goal poses relative to the start, drawn per episode.

    Each magnitude is uniform in its range; bearing and heading get a random
    sign each (left or right, counter-clockwise or clockwise).

    Parameters
    ----------
    distance : (float, float)
        Range of the goal's distance ``d`` [m]; ``(0, 0)``: pure rotations.
    bearing : (float, float)
        Range of ``|beta|`` [rad] in ``[0, pi]``: the goal's direction seen
        from the start heading (``> pi/2``: behind the robot).
    heading : (float, float)
        Range of ``|psi|`` [rad] in ``[0, pi]``: goal heading minus start heading.
    """

    distance: tuple[float, float] = (0.5, 2.0)
    bearing: tuple[float, float] = (0.0, math.pi)
    heading: tuple[float, float] = (0.0, math.pi)

    #: Uniforms drawn per episode: distance, |bearing|, its sign, |heading|, its sign.
    n_uniforms = 5

    def __post_init__(self) -> None:
        _range("GoalDistribution", "distance", self.distance, 1e6)
        for field in ("bearing", "heading"):
            _range("GoalDistribution", field, getattr(self, field), math.pi)
        for field in ("distance", "bearing", "heading"):
            object.__setattr__(self, field, tuple(float(v) for v in getattr(self, field)))

    @property
    def max_distance(self) -> float:
        """The farthest goal [m]."""
        return self.distance[1]

    def relative(self, u: ArrayLike) -> NDArray[np.float64]:
        """Goal poses ``(m, 3)`` relative to the start from uniforms ``u`` ``(m, 5)``."""
        u = np.asarray(u, dtype=np.float64)
        d0, d1 = self.distance
        b0, b1 = self.bearing
        h0, h1 = self.heading
        d = d0 + (d1 - d0) * u[:, 0]
        beta = np.where(u[:, 2] < 0.5, -1.0, 1.0) * (b0 + (b1 - b0) * u[:, 1])
        psi = np.where(u[:, 4] < 0.5, -1.0, 1.0) * (h0 + (h1 - h0) * u[:, 3])
        return np.stack([d * np.cos(beta), d * np.sin(beta), psi], axis=-1)


#: Goal distributions selectable by name (``goals="behind"``).
GOALS: Mapping[str, GoalDistribution] = {
    # anywhere within 0.5-2 m, any heading: the default and the training distribution
    "any": GoalDistribution(),
    # in front (|beta| <= 90 deg), heading within 90 deg
    "ahead": GoalDistribution((0.5, 2.0), (0.0, math.pi / 2), (0.0, math.pi / 2)),
    # behind the robot (|beta| >= 90 deg), heading within 90 deg
    "behind": GoalDistribution((0.5, 2.0), (math.pi / 2, math.pi), (0.0, math.pi / 2)),
    # parallel parking: straight to the side, same heading
    "lateral": GoalDistribution((0.5, 1.5), (math.pi / 2, math.pi / 2), (0.0, 0.0)),
    # a pure rotation in place of 45 to 180 degrees
    "rotation": GoalDistribution((0.0, 0.0), (0.0, 0.0), (math.pi / 4, math.pi)),
}


def get_goals(goals: Any) -> GoalDistribution:
    """Resolve a preset name of :data:`GOALS`, a mapping of
    :class:`GoalDistribution` fields (may hold ``"preset"``) or an instance."""
    return coerce(GoalDistribution, goals, GOALS, "env.goals")
