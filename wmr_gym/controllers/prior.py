"""Residual learning on a law: the agent's action corrects the law's.

With a prior, the action applied to the env is

``a = clip(a_law(obs) + scale * a_agent, -1, 1)``

where ``a_law`` is the normalized action of one of the analytical trackers
(:data:`~wmr_gym.controllers.BASELINES`) or, on the posture task, of one of the
posture laws (:data:`~wmr_gym.controllers.POSTURE_BASELINES`), MPC excluded, for the
same observation. An agent whose network outputs zero is the law itself, so
training starts from the law's score and learns only what the law misses
(the delay, the saturation, the slip). The same :class:`LawPrior` is applied in
training (:class:`wmr_gym.sb3.prior.PriorVecEnv`) and in evaluation
(:class:`~wmr_gym.controllers.agent.Agent`), so the two cannot disagree.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller
from wmr_gym.core.validation import check_positive, from_mapping, require

__all__ = ["LawPrior", "PER_PRESET", "combine_actions"]

#: ``LawPrior.gains`` for the tuned gains of whichever preset the robot runs under, as
#: the report's tuned laws are given them (:func:`~wmr_gym.robot.conditions.gains_preset`).
PER_PRESET = "per_preset"


def _prior_laws() -> dict[str, tuple[type[Controller], dict[str, Any]]]:
    """The laws a prior may name, ``{name: (class, fixed gains)}``: every tracking and
    posture baseline but MPC (a prior is evaluated at each step of training; the laws
    are a few array operations)."""
    from wmr_gym.controllers import BASELINES, POSTURE_BASELINES

    laws = {name: (law, {}) for name, law in BASELINES.items()}
    laws.update(POSTURE_BASELINES)
    return {name: (law, fixed) for name, (law, fixed) in laws.items() if not law.predictive}


def _tuned(law: str) -> bool:
    """Whether ``law`` has committed tuned gains (the tracking laws; no posture law)."""
    from wmr_gym.controllers import BASELINES

    return law in BASELINES


def combine_actions(law_action: ArrayLike, agent_action: ArrayLike, scale: float
                    ) -> NDArray[np.float32]:
    """``clip(law_action + scale * agent_action, -1, 1)``, both ``(..., 2)`` normalized
    actions."""
    total = np.asarray(law_action, dtype=np.float64) + scale * np.asarray(agent_action,
                                                                          dtype=np.float64)
    return np.clip(total, -1.0, 1.0).astype(np.float32)


@dataclasses.dataclass(frozen=True)
class LawPrior:
    """The law an agent's residual corrects.

    Attributes
    ----------
    law : str
        A tracking law of :data:`~wmr_gym.controllers.BASELINES`, or a posture law of
        :data:`~wmr_gym.controllers.POSTURE_BASELINES` for the posture task (not MPC).
    gains : str or None
        The conditions preset whose committed tuned gains the law uses
        (``"ideal"``, ``"realistic"``, ``"harsh"``): one set for every episode, the
        agent is not told the preset. :data:`PER_PRESET` (``"per_preset"``): the tuned
        gains of the preset each robot runs under, in training and in evaluation, as
        the report's ``<law>_tuned`` rows get them (``"realistic"``'s under
        conditions that are no preset). ``None``: its default gains (the only choice
        for a posture law, which has no tuned gains).
    scale : float
        The share of the normalized action range that an agent action of 1
        adds (``0 < scale <= 2``).
    """

    law: str
    gains: str | None = None
    scale: float = 0.3

    def __post_init__(self) -> None:
        from wmr_gym.robot.conditions import CONDITIONS

        laws = _prior_laws()
        require(self.law in laws, "LawPrior", "law",
                f"must be one of {sorted(laws)}, got {self.law!r}")
        choices = [*sorted(CONDITIONS), PER_PRESET]
        require(self.gains is None or self.gains in choices, "LawPrior", "gains",
                f"must be None or one of {choices}, got {self.gains!r}")
        require(self.gains is None or _tuned(self.law), "LawPrior", "gains",
                f"must be None for the posture law {self.law!r} (it has no tuned gains), "
                f"got {self.gains!r}")
        check_positive("LawPrior", "scale", self.scale, high=2.0)
        object.__setattr__(self, "scale", float(self.scale))

    @classmethod
    def from_value(cls, value: Any) -> LawPrior | None:
        """``None``, a :class:`LawPrior` or a mapping of its fields (unknown keys and bad
        values raise ``ValueError`` naming the field)."""
        if value is None or isinstance(value, LawPrior):
            return value
        if not isinstance(value, Mapping):
            raise ValueError(f"prior: expected a mapping with 'law', 'gains', 'scale', got "
                             f"{value!r}")
        return from_mapping(cls, value)

    def as_dict(self) -> dict[str, Any]:
        """The fields, for ``config.json``."""
        return dataclasses.asdict(self)

    def controller(self, env: Any) -> Controller:
        """The law built for ``env`` (a wmr_gym tracking env, single or vector)."""
        base = getattr(env, "unwrapped", env)
        for attr in ("layout", "action_map", "config"):
            if not hasattr(base, attr):
                raise ValueError(f"LawPrior.controller: {type(base).__name__} has no "
                                 f"'{attr}'; pass a wmr_gym tracking env")
        return self.build(base.layout, base.action_map, base.config.conditions)

    def build(self, layout: Any, action_map: Any, conditions: Any = "realistic") -> Controller:
        """The law for an observation ``layout`` and an ``action_map``, with the gains for
        ``conditions`` (a preset name or a :class:`~wmr_gym.robot.conditions.Conditions`;
        used by :data:`PER_PRESET` only): what a robot's loop builds, without an env."""
        from wmr_gym.controllers.gains import tuned_gains
        from wmr_gym.robot.conditions import gains_preset

        law, fixed = _prior_laws()[self.law]
        if self.gains is None:
            return law(layout, action_map, **fixed)
        preset = gains_preset(conditions) if self.gains == PER_PRESET else self.gains
        return law(layout, action_map, **fixed, **tuned_gains(self.law, preset))

    def correct(self, law: Controller | None, observation: ArrayLike, action: ArrayLike,
                who: str) -> NDArray[np.float32]:
        """The action applied: ``law``'s for ``observation`` corrected by the network's
        ``action`` (:func:`combine_actions`); ``who`` names the policy when ``law`` is
        not built yet."""
        if law is None:
            raise RuntimeError(f"{who}: its prior law is built for an env; call it with the "
                               "env first (the harness does), or give it the law with "
                               "with_law(layout, action_map, conditions)")
        return combine_actions(law.predict(observation)[0], action, self.scale)

    @property
    def label(self) -> str:
        """How reports name it: ``kanayama_tuned[realistic] + 0.3 x agent``
        (``kanayama_tuned[per_preset] + ...`` with :data:`PER_PRESET`)."""
        gains = f"_tuned[{self.gains}]" if self.gains else ""
        return f"{self.law}{gains} + {self.scale:g} x agent"
