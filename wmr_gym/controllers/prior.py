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

import copy
import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.controllers.base import Controller, wmr_env
from wmr_gym.core.validation import check_positive, from_mapping, require

__all__ = ["BoundPrior", "LawPrior", "PER_PRESET", "bind_policy", "combine_actions",
           "extra_features", "require_bound"]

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
    """Whether ``law`` has tuned gains: a gain space
    (:data:`~wmr_gym.controllers.gains.GAIN_SPACES`), tracking or posture."""
    from wmr_gym.controllers.gains import GAIN_SPACES

    return law in GAIN_SPACES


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
    gains : str, mapping or None
        The conditions preset whose committed tuned gains the law uses
        (``"ideal"``, ``"realistic"``, ``"harsh"``): one set for every episode, the
        agent is not told the preset. :data:`PER_PRESET` (``"per_preset"``): the tuned
        gains of the preset each robot runs under, in training and in evaluation, as
        the report's ``<law>_tuned`` rows get them (``"realistic"``'s under
        conditions that are no preset). A mapping of every preset to a preset or
        ``None``: a robot under the key's preset uses the value's tuned gains, or the
        default gains for ``None`` (``{"ideal": "ideal", "realistic": "realistic",
        "harsh": None}``: the default gains under harsh conditions only; conditions
        that are no preset take ``"realistic"``'s entry). ``None``: its default gains
        (the only choice for a law without tuned gains, such as ``feedforward``).
    scale : float
        The share of the normalized action range that an agent action of 1
        adds (``0 < scale <= 2``).
    observe_preset : bool
        The network also sees which preset's gains its law has: the observation it is
        given ends with the one-hot of that preset over
        :data:`~wmr_gym.robot.conditions.CONDITIONS` (``"realistic"`` under conditions
        that are no preset), as a tuned law is tuned for its preset. The env's
        observation is unchanged; the law sees that.
    gain_values : mapping or None
        The tuned gains themselves, ``{preset: {gain: value}}`` in the gains' units:
        every preset for :data:`PER_PRESET`, the named one otherwise. Training writes
        them into the run's ``config.json`` (:meth:`with_gain_values`), so a trained
        agent keeps the law it was trained on when the committed gains are tuned
        again. ``None``: the committed gains
        (:func:`~wmr_gym.controllers.gains.tuned_gains`), read when it is bound.
    """

    law: str
    gains: str | Mapping[str, str | None] | None = dataclasses.field(default=None,
                                                                     hash=False)
    scale: float = 0.3
    observe_preset: bool = False
    gain_values: Mapping[str, Mapping[str, float]] | None = dataclasses.field(
        default=None, hash=False)

    def __post_init__(self) -> None:
        from wmr_gym.robot.conditions import CONDITIONS

        laws = _prior_laws()
        require(self.law in laws, "LawPrior", "law",
                f"must be one of {sorted(laws)}, got {self.law!r}")
        if isinstance(self.gains, Mapping):
            object.__setattr__(self, "gains", self._checked_gains_by_preset())
        else:
            choices = [*sorted(CONDITIONS), PER_PRESET]
            require(self.gains is None or self.gains in choices, "LawPrior", "gains",
                    f"must be None, a mapping or one of {choices}, got {self.gains!r}")
        require(not self._presets() or _tuned(self.law), "LawPrior", "gains",
                f"must be None for {self.law!r} (it has no tuned gains), got {self.gains!r}")
        check_positive("LawPrior", "scale", self.scale, high=2.0)
        object.__setattr__(self, "scale", float(self.scale))
        require(isinstance(self.observe_preset, bool), "LawPrior", "observe_preset",
                f"must be True or False, got {self.observe_preset!r}")
        if self.gain_values is not None:
            object.__setattr__(self, "gain_values", self._checked_gain_values())

    def _checked_gains_by_preset(self) -> dict[str, str | None]:
        """``gains`` given as a mapping, checked: every preset to a preset or ``None``."""
        from wmr_gym.robot.conditions import CONDITIONS

        gains = dict(self.gains)  # type: ignore[arg-type]
        require(set(gains) == set(CONDITIONS), "LawPrior", "gains",
                f"a mapping must give each of {sorted(CONDITIONS)} a preset or None, "
                f"got the keys {sorted(map(str, gains))}")
        for preset, value in gains.items():
            require(value is None or value in CONDITIONS, "LawPrior", "gains",
                    f"{preset}: must be None or one of {sorted(CONDITIONS)}, got {value!r}")
        return {preset: gains[preset] for preset in CONDITIONS}

    def _gains_by_preset(self) -> dict[str, str | None]:
        """``gains`` in its one general form: each preset to the preset whose tuned gains
        the law has under it, ``None`` for its default gains."""
        from wmr_gym.robot.conditions import CONDITIONS

        if isinstance(self.gains, Mapping):
            return dict(self.gains)
        return {preset: preset if self.gains == PER_PRESET else self.gains
                for preset in CONDITIONS}

    def gains_for(self, conditions: Any) -> str | None:
        """The preset whose tuned gains the law has under ``conditions`` (a preset name or
        a :class:`~wmr_gym.robot.conditions.Conditions`), ``None`` for its defaults."""
        from wmr_gym.robot.conditions import gains_preset

        return self._gains_by_preset()[gains_preset(conditions)]

    def _presets(self) -> list[str]:
        """The presets whose tuned gains the law may use (none with its default gains)."""
        return sorted({g for g in self._gains_by_preset().values() if g is not None})

    def _checked_gain_values(self) -> dict[str, dict[str, float]]:
        """``gain_values`` checked (the presets of ``gains``, every gain of the law, each
        a positive number), as plain floats."""
        from wmr_gym.controllers.gains import GAIN_SPACES, check_preset_gains

        values = self.gain_values
        require(bool(self._presets()), "LawPrior", "gain_values",
                "must be None when gains is None or names no preset (the default gains)")
        require(isinstance(values, Mapping) and sorted(values) == self._presets(),
                "LawPrior", "gain_values",
                f"must map each of {self._presets()} to its gains, got {values!r}")
        for preset, gains in values.items():  # type: ignore[union-attr]
            check_preset_gains("LawPrior.gain_values", preset, {self.law: gains})
            require(sorted(gains) == sorted(GAIN_SPACES[self.law]), "LawPrior",
                    "gain_values", f"{preset}: must give every gain of {self.law} "
                    f"{sorted(GAIN_SPACES[self.law])}, got {sorted(gains)}")
        return {preset: {g: float(v) for g, v in gains.items()}
                for preset, gains in values.items()}  # type: ignore[union-attr]

    def with_gain_values(self) -> LawPrior:
        """This prior holding the committed tuned gains it uses in ``gain_values`` (itself
        with default gains or gains already held): what a training run records."""
        from wmr_gym.controllers.gains import tuned_gains

        if not self._presets() or self.gain_values is not None:
            return self
        return dataclasses.replace(self, gain_values={
            preset: tuned_gains(self.law, preset) for preset in self._presets()})

    @classmethod
    def from_value(cls, value: Any) -> LawPrior | None:
        """``None``, a :class:`LawPrior` or a mapping of its fields (unknown keys and bad
        values raise ``ValueError`` naming the field)."""
        if value is None or isinstance(value, LawPrior):
            return value
        if not isinstance(value, Mapping):
            fields = ", ".join(repr(f.name) for f in dataclasses.fields(cls))
            raise ValueError(f"prior: expected a mapping with {fields}, got {value!r}")
        return from_mapping(cls, value)

    def as_dict(self) -> dict[str, Any]:
        """The fields, for ``config.json``."""
        return dataclasses.asdict(self)

    @property
    def extra_features(self) -> int:
        """How many values the network's observation has beyond the env's."""
        from wmr_gym.robot.conditions import CONDITIONS

        return len(CONDITIONS) if self.observe_preset else 0

    def controller(self, env: Any) -> Controller:
        """The law built for ``env`` (a wmr_gym env, single or vector)."""
        return self.bind_env(env).law

    def bind_env(self, env: Any) -> BoundPrior:
        """The prior built for the robots of ``env`` (a wmr_gym env, single or vector)."""
        base = wmr_env("LawPrior.bind_env", env, ("layout", "action_map", "config"))
        return self.bind(base.layout, base.action_map, base.config.conditions)

    def bind(self, layout: Any, action_map: Any, conditions: Any = "realistic") -> BoundPrior:
        """The prior for an observation ``layout``, an ``action_map`` and ``conditions``
        (a preset name or a :class:`~wmr_gym.robot.conditions.Conditions`: the gains of
        :data:`PER_PRESET` and the features of ``observe_preset``): what a robot's loop
        builds, without an env."""
        from wmr_gym.robot.conditions import CONDITIONS, gains_preset

        law, fixed = _prior_laws()[self.law]
        preset = gains_preset(conditions)
        gains = self._gains(self.gains_for(preset))
        features = np.array([name == preset for name in CONDITIONS] if self.observe_preset
                            else [], dtype=np.float32)
        return BoundPrior(self, law(layout, action_map, **fixed, **gains), features)

    def _gains(self, preset: str | None) -> dict[str, float]:
        """The law's gains for ``preset`` (``None``: its defaults, ``{}``)."""
        from wmr_gym.controllers.gains import tuned_gains

        if preset is None:
            return {}
        if self.gain_values is not None:
            return dict(self.gain_values[preset])
        return tuned_gains(self.law, preset)

    @property
    def label(self) -> str:
        """How reports name it: ``kanayama_tuned[realistic] + 0.3 x agent``
        (``kanayama_tuned[per_preset] + ...`` with :data:`PER_PRESET`,
        ``nonlinear_tuned[ideal: ideal, realistic: realistic, harsh: default] + ...``
        with a mapping)."""
        gains = self.gains
        if isinstance(gains, Mapping):
            gains = ", ".join(f"{p}: {g or 'default'}" for p, g in gains.items())
        gains = f"_tuned[{gains}]" if gains else ""
        return f"{self.law}{gains} + {self.scale:g} x agent"


@dataclasses.dataclass(frozen=True)
class BoundPrior:
    """A :class:`LawPrior` built for robots under one set of conditions.

    Attributes
    ----------
    prior : LawPrior
    law : Controller
        The law, with the gains for those conditions.
    features : ndarray
        ``(prior.extra_features,)``: what the network's observation adds to the env's.
    """

    prior: LawPrior
    law: Controller
    features: NDArray[np.float32]

    def network_input(self, observation: ArrayLike) -> NDArray[np.float32]:
        """The env's observations ``(..., n_obs)`` as the network sees them."""
        obs = np.asarray(observation, dtype=np.float32)
        if not self.features.size:
            return obs
        extra = np.broadcast_to(self.features, (*obs.shape[:-1], self.features.size))
        return np.concatenate([obs, extra], axis=-1)

    def correct(self, observation: ArrayLike, action: ArrayLike) -> NDArray[np.float32]:
        """The action applied: the law's for the env's ``observation`` corrected by the
        network's ``action`` (:func:`combine_actions`)."""
        return combine_actions(self.law.predict(observation)[0], action, self.prior.scale)


def extra_features(prior: LawPrior | None) -> int:
    """How many values the network's observation has beyond the env's, for a policy
    with ``prior`` (``None``: no prior, none)."""
    return 0 if prior is None else prior.extra_features


def require_bound(bound: BoundPrior | None, who: str) -> BoundPrior:
    """``bound``, or the error that says how to build it (``who`` names the policy)."""
    if bound is None:
        raise RuntimeError(f"{who}: its prior law is built for an env; call it with the "
                           "env first (the harness does), or give it the law with "
                           "with_law(layout, action_map, conditions)")
    return bound


_Policy = TypeVar("_Policy")


def bind_policy(policy: _Policy, build: Callable[[LawPrior], BoundPrior]) -> _Policy:
    """``policy`` (an agent or an exported one, with ``prior`` and ``bound``) ready to
    act: itself without a prior, else a shallow copy holding ``build(prior)`` (the
    harness builds one per env)."""
    prior = policy.prior  # type: ignore[attr-defined]
    if prior is None:
        return policy
    bound = copy.copy(policy)
    bound.bound = build(prior)  # type: ignore[attr-defined]
    return bound
