"""The reference families by name, and the resolver of an env's ``trajectory`` argument."""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from wmr_gym.core.validation import require
from wmr_gym.references.analytic import (
    CircleReference,
    FigureEightReference,
    LineReference,
    LissajousReference,
    RandomSmoothFamily,
    SinusoidReference,
    SpiralReference,
    SquareReference,
    StopAndGoReference,
)
from wmr_gym.references.base import Reference, ReferenceDistribution
from wmr_gym.references.splines import SplineReference
from wmr_gym.robot.profiles import get_robot

__all__ = ["FAMILIES", "DEFAULT_WAYPOINTS", "make_reference"]

#: Reference families selectable by name; ``"random"`` draws a new one per episode.
FAMILIES: Mapping[str, type] = {
    "line": LineReference,
    "circle": CircleReference,
    "figure_eight": FigureEightReference,
    "sinusoid": SinusoidReference,
    "square": SquareReference,
    "stop_and_go": StopAndGoReference,
    "spline": SplineReference,
    "lissajous": LissajousReference,
    "spiral": SpiralReference,
    "random": RandomSmoothFamily,
}

#: Waypoints of the default ``"spline"`` family [m].
DEFAULT_WAYPOINTS = ((0.0, 0.0), (2.0, 1.0), (4.0, -0.5), (6.0, 1.5), (7.0, 4.0), (5.0, 5.5),
                     (2.5, 4.5), (1.0, 6.0))


def make_reference(trajectory: Any, robot: Any = "pioneer3dx",
                   trajectory_kwargs: Mapping[str, Any] | None = None
                   ) -> Reference | ReferenceDistribution:
    """Resolve the env's ``trajectory`` argument.

    Parameters
    ----------
    trajectory
        A family name of :data:`FAMILIES`, a :class:`Reference` or
        :class:`ReferenceDistribution`, or the path of a CSV file ``t, x, y``.
    robot
        A profile name, dict or :class:`RobotProfile`; sets the default speed
        of named families: ``min(0.5, 0.45 v_max)`` m/s (``"random"``:
        uniform in ``[0.2, 0.45] v_max``).
    trajectory_kwargs
        Keyword arguments of the family's constructor (``speed``, ``radius``,
        ``start``, ``reverse``, ``duration``, ...).
    """
    robot = get_robot(robot)
    require(trajectory_kwargs is None or isinstance(trajectory_kwargs, Mapping), "env",
            "trajectory_kwargs", f"must be a dict of the family's arguments, got "
            f"{type(trajectory_kwargs).__name__} {trajectory_kwargs!r}")
    kwargs = dict(trajectory_kwargs or {})
    require(all(isinstance(k, str) for k in kwargs), "env", "trajectory_kwargs",
            f"keys must be argument names (str), got {sorted(map(repr, kwargs))}")
    if isinstance(trajectory, (Reference, ReferenceDistribution)):
        require(not kwargs, "env", "trajectory_kwargs",
                "only applies to a family name, not to a reference object")
        return trajectory
    if isinstance(trajectory, os.PathLike) or (
        isinstance(trajectory, str) and (trajectory.endswith(".csv") or os.sep in trajectory)
    ):
        if not os.path.isfile(trajectory):
            raise ValueError(f"env.trajectory: no CSV file at {os.fspath(trajectory)!r}")
        return SplineReference.from_csv(trajectory, **kwargs)
    if not isinstance(trajectory, str) or trajectory not in FAMILIES:
        raise ValueError(f"env.trajectory: unknown reference {trajectory!r}; choose a family "
                         f"from {sorted(FAMILIES)}, a Reference or a CSV path")
    speed = min(0.5, 0.45 * robot.v_max)
    try:
        if trajectory == "random":
            kwargs.setdefault("speed_range", (0.2 * robot.v_max, 0.45 * robot.v_max))
            return RandomSmoothFamily(**kwargs)
        if trajectory == "spline":
            kwargs.setdefault("speed", speed)
            kwargs.setdefault("waypoints", DEFAULT_WAYPOINTS)
            return SplineReference.from_waypoints(**kwargs)
        if trajectory == "stop_and_go":
            kwargs.setdefault("speed", 0.5 * speed)
        else:
            kwargs.setdefault("speed", speed)
        return FAMILIES[trajectory](**kwargs)
    except TypeError as exc:
        raise ValueError(f"env.trajectory_kwargs: {exc}") from exc
