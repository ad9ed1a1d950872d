"""Common interface of the analytical trackers: observation in, action out."""

from __future__ import annotations

import abc
import inspect
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.robot.actions import ActionMap
from wmr_gym.tasks.tracking.observation import ObservationLayout

__all__ = ["Controller", "wmr_env"]


#: Env options a policy may set for its env (its observation, action mode, reward);
#: the evaluation's scenario owns all others.
POLICY_ENV_KEYS = ("observation", "action_mode", "residual_scale", "reward",
                   "max_position_error")


def wmr_env(owner: str, env: Any, attrs: tuple[str, ...] = ("layout", "action_map")) -> Any:
    """The wmr_gym env under ``env``'s wrappers (single or vector), checked to have
    ``attrs``; ``owner`` names the caller in the error."""
    base = getattr(env, "unwrapped", env)
    for attr in attrs:
        if not hasattr(base, attr):
            raise ValueError(f"{owner}: {type(base).__name__} has no '{attr}'; "
                             "pass a wmr_gym env")
    return base


class Controller(abc.ABC):
    """A tracking law used as a policy.

    It reads only the observation: ``e = (e1, e2, e3)`` and the feedforward
    ``(v_d, omega_d)`` at the slices given by ``layout``. :meth:`command`
    returns the SI command; :meth:`predict` (SB3's signature) the normalized
    action for the env's ``action_map``. Both broadcast over leading axes.

    Parameters
    ----------
    layout : ObservationLayout
        Where ``e`` and the feedforward sit in the observation.
    action_map : ActionMap
        Limits and action mode of the env it drives.
    """

    #: Offset [m] ahead of the axle of the point this law makes track ``p_d``
    #: (0: the axle midpoint). Metrics measure the position error there.
    tracked_point_offset: float = 0.0
    #: The law's name in the reports and the tuned-gains file (None: not a baseline).
    name: str | None = None
    #: Whether it predicts over a horizon (MPC): the reports show it as the upper
    #: reference row, apart from the laws that agents are measured against.
    predictive: bool = False

    def __init__(self, layout: ObservationLayout, action_map: ActionMap) -> None:
        self.layout = layout
        self.action_map = action_map

    @classmethod
    def for_env(cls, env: Any, gains: str | None = None, conditions: str | None = None,
                **values: Any) -> Controller:
        """Build the controller for an env (single, wrapped or vector).

        Parameters
        ----------
        env
            A wmr_gym env.
        gains : {None, "tuned"}
            ``"tuned"``: start from the committed tuned gains of this law for
            ``conditions`` (:func:`wmr_gym.controllers.gains.tuned_gains`);
            ``None``: from the defaults.
        conditions : str, optional
            The preset whose tuned gains to use.
        **values
            Gains by name; they override the tuned ones.
        """
        base = wmr_env(f"{cls.__name__}.for_env", env)
        if gains is not None:
            if gains != "tuned":
                raise ValueError(f"{cls.__name__}.for_env: gains must be 'tuned' or None, "
                                 f"got {gains!r}")
            if conditions is None:
                raise ValueError(f"{cls.__name__}.for_env: gains='tuned' needs conditions=, "
                                 "the preset the gains were tuned for")
            from wmr_gym.controllers.gains import tuned_gains

            if cls.name is None:
                raise ValueError(f"{cls.__name__}.for_env: no tuned gains for this class")
            values = {**tuned_gains(cls.name, conditions), **values}
        elif conditions is not None:
            raise ValueError(f"{cls.__name__}.for_env: conditions= only goes with "
                             "gains='tuned'")
        return cls(base.layout, base.action_map, **values)

    @classmethod
    def gain_defaults(cls) -> dict[str, Any]:
        """Every gain the constructor takes, by name, with its default: the keyword
        arguments of each ``__init__`` along the class's bases (a subclass's default
        wins; ``NMPCAwareTracker`` takes its base's through ``**options``)."""
        out: dict[str, Any] = {}
        for klass in reversed(cls.__mro__):
            init = klass.__dict__.get("__init__")
            if init is None or klass is object:
                continue
            for name, p in inspect.signature(init).parameters.items():
                if p.default is not inspect.Parameter.empty:
                    out[name] = p.default
        return out

    @classmethod
    def policy_env_kwargs(cls) -> dict[str, Any]:
        """The env options this law needs (the harness builds its env with them, see
        :data:`POLICY_ENV_KEYS`): none; a predictive law asks for a preview."""
        return {}

    def observations(self, observation: ArrayLike) -> NDArray[np.float64]:
        """Observations ``(..., obs_dim)`` as float64, checked against the layout."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.shape[-1] != self.layout.size:
            raise ValueError(f"{type(self).__name__}: observation has {obs.shape[-1]} entries, "
                             f"the layout expects {self.layout.size}")
        return obs

    def split(self, observation: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """``(e1, e2, e3, v_d, omega_d)`` from observations ``(..., obs_dim)``."""
        obs = self.observations(observation)
        e = obs[..., self.layout.error]
        ff = self.feedforward(obs)
        return e[..., 0], e[..., 1], e[..., 2], ff[..., 0], ff[..., 1]

    def feedforward(self, obs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(v_d, omega_d)`` ``(..., 2)`` of observations; zeros for a layout without
        a feedforward (the posture task: its reference, the goal, is at rest)."""
        columns = getattr(self.layout, "feedforward", None)
        if columns is None:
            return np.zeros((*obs.shape[:-1], 2))
        return obs[..., columns]

    @abc.abstractmethod
    def command(self, observation: ArrayLike) -> NDArray[np.float64]:
        """SI command ``(v [m/s], omega [rad/s])``, shape ``(..., 2)``."""

    def predict(self, observation: ArrayLike, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[NDArray[np.float32], None]:
        """SB3-style ``predict``: normalized actions ``(..., 2)`` and no state."""
        obs = np.asarray(observation, dtype=np.float64)
        return self.action_map.to_action(self.command(obs), self.feedforward(obs)), None

    def __repr__(self) -> str:
        gains = ", ".join(f"{k}={v!r}" for k, v in self.gains.items())
        return f"{type(self).__name__}({gains})"

    @property
    def gains(self) -> dict[str, Any]:
        """The gains, named as in the math."""
        return {}
