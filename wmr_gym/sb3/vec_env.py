"""An SB3 ``VecEnv`` over the native vector env: many robots, one process, no loop.

Stable-Baselines3 expects its own vector API: ``reset()`` returns only the
observations, ``step`` returns ``dones`` and a *list* of info dicts, a
finished row is reset at once (same-step autoreset) and its last observation
is kept in ``info["terminal_observation"]``, with
``info["TimeLimit.truncated"]`` telling a time-out from a failure.
:class:`SB3VecEnv` provides exactly that on top of one or more
:class:`~wmr_gym.envs.vector_env.UnicycleTrackingVectorEnv` groups, so that PPO,
SAC or TD3 can step thousands of robots through one compiled kernel.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from wmr_gym.envs.front import check_action
from wmr_gym.envs.vector_env import UnicycleVectorEnv
from wmr_gym.robot.conditions import mixture

try:  # the rl extra
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError("wmr_gym.sb3 needs the 'rl' extra: pip install 'wmr-gym[rl]' "
                      "-c constraints.txt") from exc

__all__ = ["SB3VecEnv", "make_sb3_vec_env", "vector_env_class"]


def vector_env_class(env_id: str) -> type[UnicycleVectorEnv]:
    """The native vector env class registered for ``env_id`` (a wmr_gym task).

    Raises
    ------
    ValueError
        If ``env_id`` is not registered or its vector entry point is no wmr_gym vector env.
    """
    import gymnasium as gym
    from gymnasium.envs.registration import load_env_creator

    try:
        entry = gym.spec(env_id).vector_entry_point
    except gym.error.Error as exc:
        raise ValueError(f"env_id: {exc}") from None
    cls = load_env_creator(entry) if isinstance(entry, str) else entry
    if not (isinstance(cls, type) and issubclass(cls, UnicycleVectorEnv)):
        raise ValueError(f"env_id: {env_id!r} has no wmr_gym native vector env")
    return cls


class SB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` of one or more native vector envs, concatenated row-wise.

    Parameters
    ----------
    venvs : UnicycleVectorEnv or sequence of them
        (tracking or posture)
        Groups of robots (e.g. one per conditions preset for a mixture); each
        must use ``autoreset_mode="same_step"`` and all must share the
        observation and action spaces. Row ``j`` of group ``g`` is row
        ``offset_g + j`` here.
    info_keys : sequence of str, optional
        Keys of the native ``info`` (e.g. ``"error"``, ``"command"``) copied
        into every row's info dict at every step. Empty by default: building
        thousands of dicts per step costs more than the physics.

    Notes
    -----
    Every row's info holds ``"TimeLimit.truncated"`` (``truncated and not
    terminated``, as in SB3's ``DummyVecEnv``); a finished row also holds
    ``"terminal_observation"`` and its returned observation is the first of
    its next episode. ``seed(s)`` gives row ``i`` the seed ``s + i``, so
    the rows follow single envs reset with those seeds. ``get_attr``,
    ``set_attr`` and ``env_method`` act on the group that holds each row.
    """

    def __init__(self, venvs: UnicycleVectorEnv | Sequence[UnicycleVectorEnv],
                 info_keys: Sequence[str] = ()) -> None:
        groups = [venvs] if isinstance(venvs, UnicycleVectorEnv) else list(venvs)
        if not groups:
            raise ValueError("venvs: need at least one vector env")
        first = groups[0]
        for g in groups:
            if g.autoreset_mode != AutoresetMode.SAME_STEP:
                raise ValueError("venvs: SB3 needs autoreset_mode='same_step', got "
                                 f"{g.autoreset_mode}")
            if (g.single_observation_space != first.single_observation_space
                    or g.single_action_space != first.single_action_space):
                raise ValueError("venvs: all groups must share the observation and action "
                                 "spaces (same observation options, robot limits, bounds)")
        self.groups = groups
        self.info_keys = tuple(info_keys)
        bounds = np.cumsum([0, *(g.num_envs for g in groups)])
        self._bounds = bounds
        #: Rows of each group in the concatenation.
        self._slices = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:],
                                                              strict=True)]
        super().__init__(int(bounds[-1]), first.single_observation_space,
                         first.single_action_space)
        self._actions: NDArray[np.float32] | None = None

    # -- helpers ----------------------------------------------------------------------------
    def _group_of(self, indices: VecEnvIndices) -> list[tuple[int, UnicycleVectorEnv]]:
        rows = list(self._get_indices(indices))
        return [(i, self.groups[int(np.searchsorted(self._bounds, i, side="right")) - 1])
                for i in rows]

    # -- VecEnv API -------------------------------------------------------------------------
    def reset(self) -> NDArray[np.float32]:
        """Reset every row (with the seeds and options given since the last reset)."""
        seeds, options = self._seeds, self._options
        obs, infos = [], []
        for g, rows in zip(self.groups, self._slices, strict=True):
            group_seeds = seeds[rows]
            seed = None if all(s is None for s in group_seeds) else [
                s if s is not None else int(np.random.SeedSequence().generate_state(1)[0])
                for s in group_seeds]
            poses = [o.get("initial_pose") for o in options[rows]]
            opts = None
            if any(p is not None for p in poses):
                if not all(p is not None for p in poses):
                    raise ValueError("set_options: give 'initial_pose' for all rows or none")
                opts = {"initial_pose": np.asarray(poses, dtype=np.float64)}
            o, info = g.reset(seed=seed, options=opts)
            obs.append(o)
            infos.append(info)
        self.reset_infos = self._row_infos(infos)
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(obs)

    def step_async(self, actions: NDArray[Any]) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.bool_],
                                 list[dict[str, Any]]]:
        """Step all rows; finished rows are reset in the same call."""
        if self._actions is None:
            raise RuntimeError("step_wait called before step_async")
        # every group's actions are checked before any group steps: a bad row leaves all as is
        actions, self._actions = self._actions, None
        acts = check_action(actions, (self.num_envs,))
        results = [g.step(acts[rows]) for g, rows in zip(self.groups, self._slices, strict=True)]
        obs = np.concatenate([r[0] for r in results])
        rewards = np.concatenate([r[1] for r in results]).astype(np.float32)
        term = np.concatenate([r[2] for r in results])
        trunc = np.concatenate([r[3] for r in results])
        dones = term | trunc
        timeout = (trunc & ~term).tolist()
        if self.info_keys:
            infos = self._row_infos([r[4] for r in results])
            for d, t in zip(infos, timeout, strict=True):
                d["TimeLimit.truncated"] = t
        else:
            infos = [{"TimeLimit.truncated": t} for t in timeout]
        for rows, (*_, info) in zip(self._slices, results, strict=True):
            if "final_obs" in info:
                for j in np.flatnonzero(info["_final_obs"]):
                    infos[rows.start + j]["terminal_observation"] = info["final_obs"][j]
        return obs, rewards, dones, infos

    def _row_infos(self, infos: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
        """Per-row dicts of the ``info_keys`` of each group's batched info."""
        out: list[dict[str, Any]] = []
        for g, info in zip(self.groups, infos, strict=True):
            n = g.num_envs
            rows: list[dict[str, Any]] = [{} for _ in range(n)]
            for key in self.info_keys:
                if key not in info:
                    raise ValueError(f"info_keys: unknown key {key!r}; valid keys are "
                                     f"{sorted(k for k in info if not k.startswith('_'))}")
                value = info[key]
                for j in range(n):
                    rows[j][key] = ({k: v[j] for k, v in value.items() if not k.startswith("_")}
                                    if isinstance(value, dict) else value[j])
            out.extend(rows)
        return out

    def close(self) -> None:
        for g in self.groups:
            g.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute of the vector env that holds each row."""
        return [getattr(g, attr_name) for _, g in self._group_of(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set an attribute on the vector env(s) holding the rows (shared by their rows)."""
        for g in {id(g): g for _, g in self._group_of(indices)}.values():
            setattr(g, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of each row's vector env (once per group, result repeated per row)."""
        results: dict[int, Any] = {}
        out = []
        for _, g in self._group_of(indices):
            if id(g) not in results:
                results[id(g)] = getattr(g, method_name)(*method_args, **method_kwargs)
            out.append(results[id(g)])
        return out

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """Rows are not Gymnasium envs, so no row is wrapped."""
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """One frame per group (its row 0), when created with ``render_mode="rgb_array"``."""
        return [g.render() for g in self.groups]


def make_sb3_vec_env(n_envs: int, conditions: Any = "realistic",
                     info_keys: Sequence[str] = (), seed: int | None = None,
                     env_id: str = "wmr_gym/UnicycleTracking-v0", **env_kwargs: Any
                     ) -> SB3VecEnv:
    """Build an :class:`SB3VecEnv` of ``n_envs`` robots.

    Parameters
    ----------
    n_envs : int
        Total number of robots.
    conditions : preset, config, or list of them
        A list makes a mixture: the robots are split into equal groups, one
        per entry (e.g. ``["realistic", "harsh"]``).
    info_keys : sequence of str
        See :class:`SB3VecEnv`.
    seed : int, optional
        Seed of the first reset (row ``i`` gets ``seed + i``).
    env_id : str
        The registered task (``wmr_gym/UnicycleTracking-v0`` or
        ``wmr_gym/UnicyclePosture-v0``); its native vector env is used.
    **env_kwargs
        The env's other arguments (``trajectory``, ``action_mode``, ...).
    """
    mix = mixture(conditions)
    if not (isinstance(n_envs, int) and n_envs >= len(mix)):
        raise ValueError(f"n_envs: must be an integer >= {len(mix)} (one robot per "
                         f"conditions group), got {n_envs!r}")
    sizes = [n_envs // len(mix) + (1 if g < n_envs % len(mix) else 0) for g in range(len(mix))]
    vector_env = vector_env_class(env_id)
    venvs = [vector_env(size, autoreset_mode="same_step", conditions=c, **env_kwargs)
             for size, c in zip(sizes, mix, strict=True)]
    env = SB3VecEnv(venvs, info_keys=info_keys)
    if seed is not None:
        env.seed(seed)
    return env
