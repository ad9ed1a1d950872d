"""Does the robot have what a reference asks for? Speed, turn rate, wheels, stops."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from wmr_gym.core.validation import check_positive
from wmr_gym.references.base import Reference
from wmr_gym.references.families import make_reference
from wmr_gym.robot.profiles import RobotProfile, get_robot

__all__ = ["FeasibilityIssue", "FeasibilityReport", "check_feasibility"]


@dataclasses.dataclass(frozen=True)
class FeasibilityIssue:
    """One violated limit: what, when, how much."""

    quantity: str
    time: float
    value: float
    limit: float
    unit: str

    def __str__(self) -> str:
        if self.quantity == "stop":
            return (f"the reference stops (|v_d| = {self.value:.3g} m/s < {self.limit:.3g}) "
                    f"at t = {self.time:.2f} s: non-persistent, theta_d and the linearized "
                    f"gain k2 are undefined there")
        excess = 100.0 * (self.value / self.limit - 1.0)
        return (f"{self.quantity} reaches {self.value:.3g} {self.unit} at t = {self.time:.2f} s, "
                f"{excess:.0f}% above the limit {self.limit:.3g} {self.unit}")


@dataclasses.dataclass(frozen=True)
class FeasibilityReport:
    """Result of :func:`check_feasibility`; ``bool(report)`` is ``ok``."""

    issues: tuple[FeasibilityIssue, ...]

    @property
    def ok(self) -> bool:
        return not self.issues

    @property
    def stops(self) -> bool:
        """``True`` when the reference is non-persistent."""
        return any(i.quantity == "stop" for i in self.issues)

    @property
    def exceeds_limits(self) -> bool:
        """``True`` when a speed, turn-rate or wheel limit is exceeded."""
        return any(i.quantity != "stop" for i in self.issues)

    def __bool__(self) -> bool:
        return self.ok

    def __str__(self) -> str:
        if self.ok:
            return "feasible"
        return "infeasible reference: " + "; ".join(str(i) for i in self.issues)


def check_feasibility(reference: Reference | str, robot: RobotProfile | str | Any,
                      dt: float = 0.01, stop_speed: float = 1e-3,
                      trajectory_kwargs: Any = None) -> FeasibilityReport:
    """Check a reference against a robot's limits, on a grid of step ``dt`` [s].

    Reports, for each quantity, the worst violation: ``|v_d| > v_max``,
    ``|omega_d| > omega_max``, a wheel speed above ``wheel_speed_max`` (the
    diamond), and ``|v_d| < stop_speed`` [m/s] (a stop). Batched references
    are checked over every member.

    ``reference`` and ``robot`` take what the env takes: a family name or CSV
    path (with ``trajectory_kwargs``) and a profile name or dict, e.g.
    ``check_feasibility("figure_eight", "pioneer3dx")``.
    """
    check_positive("check_feasibility", "dt", dt)
    check_positive("check_feasibility", "stop_speed", stop_speed)
    robot = get_robot(robot)
    if not isinstance(reference, Reference):
        reference = make_reference(reference, robot, trajectory_kwargs)
        if not isinstance(reference, Reference):
            raise ValueError(f"reference: {type(reference).__name__} draws a reference per "
                             f"episode; check one of its draws (a Reference)")
    elif trajectory_kwargs:
        raise ValueError("trajectory_kwargs: only applies to a family name")
    t = reference.time_grid(dt)
    tab = reference.sample(t).reshape(-1, t.size, 5)
    v, w = tab[..., 3], tab[..., 4]
    wheel = (np.abs(v) + 0.5 * robot.track_width * np.abs(w)) / robot.wheel_radius
    issues: list[FeasibilityIssue] = []
    for name, values, limit, unit in (
        ("|v_d|", np.abs(v), robot.v_max, "m/s"),
        ("|omega_d|", np.abs(w), robot.omega_max, "rad/s"),
        ("wheel speed", wheel, robot.wheel_speed_max, "rad/s"),
    ):
        j = np.unravel_index(np.argmax(values), values.shape)
        if values[j] > limit * (1 + 1e-9):
            issues.append(FeasibilityIssue(name, float(t[j[-1]]), float(values[j]), limit, unit))
    speed = np.abs(v)
    j = np.unravel_index(np.argmin(speed), speed.shape)
    if speed[j] < stop_speed:
        issues.append(FeasibilityIssue("stop", float(t[j[-1]]), float(speed[j]), stop_speed,
                                       "m/s"))
    return FeasibilityReport(tuple(issues))
