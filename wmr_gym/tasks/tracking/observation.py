"""The observation vector and its named layout."""

from __future__ import annotations

import dataclasses

from wmr_gym.core.validation import check_integer, normalize_numbers, require

__all__ = ["ObservationConfig", "ObservationLayout", "MAX_PREVIEW_STEPS", "MAX_PREVIEW_STRIDE"]

#: Bounds with a sane use: 1000 preview poses (3000 numbers), 1000 periods apart.
MAX_PREVIEW_STEPS = 1000
MAX_PREVIEW_STRIDE = 1000


@dataclasses.dataclass(frozen=True)
class ObservationConfig:
    """What the observation holds beyond ``e`` and the feedforward.

    Parameters
    ----------
    preview_steps
        Number ``H`` of future reference poses, each ``(dx, dy, dtheta)`` in
        the measured robot frame [m, m, rad].
    preview_stride
        Control periods between preview samples.
    previous_action
        Append the previous normalized action (2 values).
    """

    preview_steps: int = 0
    preview_stride: int = 5
    previous_action: bool = False

    def __post_init__(self) -> None:
        for field, low, high in (("preview_steps", 0, MAX_PREVIEW_STEPS),
                                 ("preview_stride", 1, MAX_PREVIEW_STRIDE)):
            check_integer("ObservationConfig", field, getattr(self, field), low, high)
        normalize_numbers(self, ints=("preview_steps", "preview_stride"))
        require(isinstance(self.previous_action, bool), "ObservationConfig", "previous_action",
                f"must be True or False, got {self.previous_action!r}")


@dataclasses.dataclass(frozen=True)
class ObservationLayout:
    """Which slice of the flat observation is what.

    Attributes
    ----------
    error : slice
        ``(e1 [m], e2 [m], e3 [rad])`` from the measured pose, ``e3`` in (-pi, pi].
    feedforward : slice
        ``(v_d [m/s], omega_d [rad/s])`` at the current time.
    preview : slice
        ``H`` triples ``(dx, dy, dtheta)``: future reference poses in the robot frame.
    previous_action : slice
        The previous normalized action (empty when disabled).
    """

    preview_steps: int = 0
    has_previous_action: bool = False

    @classmethod
    def from_config(cls, config: ObservationConfig) -> ObservationLayout:
        """Layout for an :class:`ObservationConfig`."""
        return cls(config.preview_steps, config.previous_action)

    @property
    def error(self) -> slice:
        return slice(0, 3)

    @property
    def feedforward(self) -> slice:
        return slice(3, 5)

    @property
    def preview(self) -> slice:
        return slice(5, 5 + 3 * self.preview_steps)

    @property
    def previous_action(self) -> slice:
        start = 5 + 3 * self.preview_steps
        return slice(start, start + 2 * int(self.has_previous_action))

    @property
    def size(self) -> int:
        """Length of the observation vector."""
        return self.previous_action.stop

    @property
    def names(self) -> tuple[str, ...]:
        """One name per entry, e.g. ``("e1", "e2", "e3", "v_d", "omega_d", ...)``."""
        names = ["e1", "e2", "e3", "v_d", "omega_d"]
        for j in range(1, self.preview_steps + 1):
            names += [f"preview{j}_dx", f"preview{j}_dy", f"preview{j}_dtheta"]
        if self.has_previous_action:
            names += ["prev_action_v", "prev_action_omega"]
        return tuple(names)
