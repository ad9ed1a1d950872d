"""Differential-drive robot profiles with published specification values.

A profile gives the geometry (wheel radius ``r``, track width ``d``) and the
limits that shape the feasible velocity set: wheel-speed limits make the
(v, omega) set a diamond (docs/math.md §1), and the vendor's
velocity limits cut it to a box.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from wmr_gym.core.validation import check_positive, coerce, normalize_numbers, require

__all__ = ["RobotProfile", "ROBOTS", "TURTLEBOT3_BURGER", "PIONEER_3DX", "PHYSICAL_FIELDS",
           "get_robot"]

#: Fields of a profile that a robot given as a mapping must name (or take from a preset).
PHYSICAL_FIELDS = ("wheel_radius", "track_width", "wheel_speed_max", "v_max", "omega_max",
                   "accel_max", "alpha_max")


@dataclasses.dataclass(frozen=True)
class RobotProfile:
    """Kinematic limits of a differential-drive robot (SI units).

    Parameters
    ----------
    name
        Short identifier.
    wheel_radius
        Wheel radius ``r`` [m].
    track_width
        Distance ``d`` between the wheels [m].
    wheel_speed_max
        Largest wheel angular speed ``|omega_R|, |omega_L|`` [rad/s].
    v_max
        Largest driving velocity ``|v|`` [m/s] (vendor limit).
    omega_max
        Largest steering velocity ``|omega|`` [rad/s] (vendor limit).
    accel_max
        Largest driving acceleration ``|dv/dt|`` [m/s^2].
    alpha_max
        Largest steering acceleration ``|domega/dt|`` [rad/s^2].
    source
        Where the numbers come from.
    """

    name: str = "pioneer3dx"
    wheel_radius: float = 0.0975
    track_width: float = 0.33
    wheel_speed_max: float = 1.2 / 0.0975
    v_max: float = 1.2
    omega_max: float = math.radians(300.0)
    accel_max: float = 1.0
    alpha_max: float = math.radians(300.0)
    source: str = ""

    def __post_init__(self) -> None:
        for field in (
            "wheel_radius",
            "track_width",
            "wheel_speed_max",
            "v_max",
            "omega_max",
        ):
            check_positive("RobotProfile", field, getattr(self, field))
        for field in ("accel_max", "alpha_max"):
            check_positive("RobotProfile", field, getattr(self, field), allow_inf=True)
        require(isinstance(self.name, str) and bool(self.name), "RobotProfile", "name",
                "must be a non-empty string")
        normalize_numbers(self, PHYSICAL_FIELDS)

    @property
    def wheel_linear_speed_max(self) -> float:
        """Largest rim speed ``r * wheel_speed_max`` [m/s]."""
        return self.wheel_radius * self.wheel_speed_max

    @property
    def wheel_diamond(self) -> tuple[float, float]:
        """``(d / 2 [m], r phi_max [m/s])``: the wheel-speed limit is
        ``|v| + (d / 2) |omega| <= r phi_max``."""
        return 0.5 * self.track_width, self.wheel_linear_speed_max

    def with_limits(self, v_max: float | None = None, omega_max: float | None = None
                    ) -> RobotProfile:
        """Return a copy whose box limits are overridden (``None`` keeps the value)."""
        changes: dict[str, float] = {}
        if v_max is not None:
            changes["v_max"] = v_max
        if omega_max is not None:
            changes["omega_max"] = omega_max
        return dataclasses.replace(self, **changes) if changes else self


#: ROBOTIS TurtleBot3 Burger, e-Manual "Specifications" (max translational
#: velocity 0.22 m/s, max rotational velocity 2.84 rad/s, wheel diameter 66 mm,
#: wheel separation 160 mm); acceleration limits from the turtlebot3_navigation
#: DWA parameters (acc_lim_x 2.5 m/s^2, acc_lim_theta 3.2 rad/s^2).
TURTLEBOT3_BURGER = RobotProfile(
    name="turtlebot3_burger",
    wheel_radius=0.033,
    track_width=0.160,
    wheel_speed_max=0.22 / 0.033,
    v_max=0.22,
    omega_max=2.84,
    accel_max=2.5,
    alpha_max=3.2,
    source="ROBOTIS TurtleBot3 e-Manual, Burger specifications; turtlebot3 DWA params",
)

#: Adept MobileRobots Pioneer 3-DX datasheet (max forward speed 1.2 m/s,
#: rotation 300 deg/s, 195 mm wheels); track width 0.33 m as used throughout
#: the literature (the datasheet's 381 mm is the body width). Acceleration
#: limits are set to 1 m/s^2 and 300 deg/s^2 (the firmware values are
#: user-configurable; ARIA's defaults are lower).
PIONEER_3DX = RobotProfile(
    name="pioneer3dx",
    wheel_radius=0.0975,
    track_width=0.33,
    wheel_speed_max=1.2 / 0.0975,
    v_max=1.2,
    omega_max=math.radians(300.0),
    accel_max=1.0,
    alpha_max=math.radians(300.0),
    source="Adept MobileRobots Pioneer 3-DX datasheet",
)

#: Profiles selectable by name (``robot="turtlebot3_burger"``).
ROBOTS: Mapping[str, RobotProfile] = {
    "pioneer3dx": PIONEER_3DX,
    "turtlebot3_burger": TURTLEBOT3_BURGER,
}


def get_robot(robot: str | Mapping[str, Any] | RobotProfile) -> RobotProfile:
    """Resolve a profile name, a mapping of fields or a :class:`RobotProfile`.

    A mapping gives every field of :data:`PHYSICAL_FIELDS`, or names a profile
    under ``"preset"`` whose values fill the fields it leaves out: nothing is
    taken silently from another robot.
    """
    if isinstance(robot, Mapping) and "preset" not in robot:
        known = {f.name for f in dataclasses.fields(RobotProfile)}
        unknown = sorted(map(str, set(robot) - known))
        if unknown:
            raise ValueError(f"robot: unknown field(s) {unknown}; fields are {sorted(known)} "
                             "and 'preset'")
        missing = [f for f in PHYSICAL_FIELDS if f not in robot]
        if missing:
            # a bad value among the given fields is named first
            dataclasses.replace(PIONEER_3DX, **{str(k): v for k, v in robot.items()})
            raise ValueError(f"robot: missing field(s) {missing}; give them all or start from "
                             f"a profile with 'preset' (one of {sorted(ROBOTS)})")
    return coerce(RobotProfile, robot, ROBOTS, "robot")
