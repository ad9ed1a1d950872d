"""The posture task's observation vector: goal error, polar coordinates and their trig."""

from __future__ import annotations

import dataclasses

from wmr_gym.core.validation import require

__all__ = ["PostureObservationConfig", "PostureLayout", "COLUMNS"]

#: The observation's columns, in order (the previous action may follow), each
#: once: ``(group, name, meaning)``. Slices and names are derived from it.
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("error", "e1", "goal position along the robot heading [m]"),
    ("error", "e2", "goal position to the robot's left [m]"),
    ("error", "e3", "goal heading minus robot heading, wrapped [rad]"),
    ("polar", "rho", "distance to the goal [m]"),
    ("polar", "gamma", "bearing of the goal from the heading, atan2(e2, e1) [rad]"),
    ("polar", "delta", "bearing of the robot-to-goal line in the goal frame, "
     "wrap(gamma - e3) [rad]"),
    ("trig", "cos_gamma", "cos gamma"), ("trig", "sin_gamma", "sin gamma"),
    ("trig", "cos_delta", "cos delta"), ("trig", "sin_delta", "sin delta"),
    ("trig", "cos_e3", "cos e3"), ("trig", "sin_e3", "sin e3"),
)


def _group(name: str) -> slice:
    rows = [j for j, (g, _, _) in enumerate(COLUMNS) if g == name]
    return slice(rows[0], rows[-1] + 1)


@dataclasses.dataclass(frozen=True)
class PostureObservationConfig:
    """What the posture observation holds beyond :data:`COLUMNS`.

    Parameters
    ----------
    previous_action
        Append the previous normalized action (2 values).
    near_field
        Append ``ln(1 + rho / tol_xy)`` and ``sign(e3) ln(1 + |e3| / tol_theta)``
        (``tol``: the goal tolerance): the last centimetres and degrees on a
        scale a network resolves.
    """

    previous_action: bool = False
    near_field: bool = False

    def __post_init__(self) -> None:
        for field in ("previous_action", "near_field"):
            value = getattr(self, field)
            require(isinstance(value, bool), "PostureObservationConfig", field,
                    f"must be True or False, got {value!r}")


@dataclasses.dataclass(frozen=True)
class PostureLayout:
    """Which slice of the posture observation is what (see :data:`COLUMNS`).

    Everything is computed from the *measured* pose; ``e1, e2`` and ``rho``
    are clipped to the env's bound.
    """

    has_previous_action: bool = False
    has_near_field: bool = False

    @classmethod
    def from_config(cls, config: PostureObservationConfig) -> PostureLayout:
        return cls(config.previous_action, config.near_field)

    @property
    def error(self) -> slice:
        """``(e1 [m], e2 [m], e3 [rad])``: the goal error in the robot frame."""
        return _group("error")

    @property
    def polar(self) -> slice:
        """``(rho [m], gamma [rad], delta [rad])``."""
        return _group("polar")

    @property
    def trig(self) -> slice:
        """Cosine and sine of ``gamma``, ``delta`` and ``e3``."""
        return _group("trig")

    @property
    def near(self) -> slice:
        """``(ln(1 + rho / tol_xy), sign(e3) ln(1 + |e3| / tol_theta))`` (empty when off)."""
        start = len(COLUMNS)
        return slice(start, start + 2 * int(self.has_near_field))

    @property
    def previous_action(self) -> slice:
        start = self.near.stop
        return slice(start, start + 2 * int(self.has_previous_action))

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return self.previous_action.stop

    @property
    def names(self) -> tuple[str, ...]:
        """One name per entry: ``("e1", "e2", "e3", "rho", "gamma", ...)``."""
        near = ("near_rho", "near_e3") if self.has_near_field else ()
        extra = ("prev_action_v", "prev_action_omega") if self.has_previous_action else ()
        return (*(name for _, name, _ in COLUMNS), *near, *extra)
