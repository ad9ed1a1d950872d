"""Residual learning on a tracking law: the agent's action corrects the law's.

With a prior, the action applied to the env is

``a = clip(a_law(obs) + scale * a_agent, -1, 1)``

where ``a_law`` is the normalized action of one of the analytical trackers
(:data:`~wmr_gym.controllers.BASELINES`, MPC excluded) for the same
observation. An agent whose network outputs zero is the law itself, so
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

__all__ = ["LawPrior", "combine_actions"]


def _prior_laws() -> dict[str, type[Controller]]:
    """The laws a prior may name: every baseline but MPC (a prior is evaluated at
    each step of training; the laws are a few array operations)."""
    from wmr_gym.controllers import BASELINES

    return {name: law for name, law in BASELINES.items() if not law.predictive}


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
        A tracking law of :data:`~wmr_gym.controllers.BASELINES` (not MPC).
    gains : str or None
        The conditions preset whose committed tuned gains the law uses
        (``"ideal"``, ``"realistic"``, ``"harsh"``); ``None``: its default gains.
        One set for every episode: the agent is not told the preset.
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
        require(self.gains is None or self.gains in CONDITIONS, "LawPrior", "gains",
                f"must be None or one of {sorted(CONDITIONS)}, got {self.gains!r}")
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
        law = _prior_laws()[self.law]
        if self.gains is None:
            return law.for_env(env)
        return law.for_env(env, gains="tuned", conditions=self.gains)

    @property
    def label(self) -> str:
        """How reports name it: ``kanayama_tuned[realistic] + 0.3 x agent``."""
        gains = f"_tuned[{self.gains}]" if self.gains else ""
        return f"{self.law}{gains} + {self.scale:g} x agent"
