"""Native vector version of the tracking env: N robots as numpy arrays, one process."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.rng import GeneratorBank
from wmr_gym.envs.env import TrackingTask
from wmr_gym.envs.front import (
    action_space,
    check_action,
    check_env_options,
    check_open,
    check_seed,
    parse_pose_options,
)
from wmr_gym.robot.actions import ActionMap
from wmr_gym.sim.simulator import Simulator
from wmr_gym.tasks.tracking.observation import ObservationLayout

__all__ = ["UnicycleVectorEnv", "UnicycleTrackingVectorEnv"]


class UnicycleVectorEnv(VectorEnv):
    """``num_envs`` robots of a task's simulator: the methods that every task's
    vector env shares (:class:`UnicycleTrackingVectorEnv`,
    :class:`~wmr_gym.tasks.posture.UnicyclePostureVectorEnv`)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    #: The task's env options and ``reset`` options, configuration, simulator and
    #: observation space: set by the task's mixin, the same as its single env's
    #: (:class:`~wmr_gym.envs.env.TrackingTask`, ``wmr_gym.envs.posture._PostureTask``).
    env_options: tuple[str, ...]
    reset_options: tuple[str, ...]
    config_factory: Callable[..., Any]
    simulator_class: type[Simulator]
    observation_space_of: Callable[[Any], Any]

    def __init__(self, num_envs: int = 1, autoreset_mode: AutoresetMode | str =
                 AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 **options: Any) -> None:
        check_env_options(type(self).__name__, options, self.env_options)
        names = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP,
                 "disabled": AutoresetMode.DISABLED}
        mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else names.get(
            str(autoreset_mode).lower())
        if mode is None:
            raise ValueError(f"autoreset_mode: must be 'next_step' or 'same_step', got "
                             f"{autoreset_mode!r}")
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode: 'disabled' is not supported")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: must be 'rgb_array' or None, got {render_mode!r}")
        self.config: Any = self.config_factory(**options)
        self.sim = self.simulator_class(self.config, num_envs)  # checks num_envs
        self.num_envs = num_envs = self.sim.num_envs
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "autoreset_mode": mode,
                         "render_fps": round(1.0 / self.config.dt)}
        self.autoreset_mode = mode
        self.single_observation_space = self.observation_space_of(self.sim)
        self.single_action_space = action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._bank = GeneratorBank([seeding.np_random()[0] for _ in range(num_envs)])
        self._needs_reset = np.zeros(num_envs, dtype=bool)
        self._started = False  # reset() has been called
        self._renderer: Any = None

    @property
    def layout(self) -> ObservationLayout:
        """Named slices of each row's observation."""
        return self.sim.layout

    @property
    def action_map(self) -> ActionMap:
        return self.config.action_map

    @property
    def dt(self) -> float:
        return self.config.dt

    @property
    def np_random_generators(self) -> tuple[np.random.Generator, ...]:
        """The per-row generators (row ``i`` is seeded with ``seed + i``)."""
        return self._bank.generators

    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None
              ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every row.

        ``seed`` may be an int (row ``i`` gets ``seed + i``) or one seed per
        row. ``options={"initial_pose": poses}`` takes a ``(3,)`` pose for all
        rows or ``(num_envs, 3)`` poses.
        """
        check_open(self.closed, "reset")
        n = self.num_envs
        seeds = check_seed(seed, n)  # everything is checked before a generator changes
        poses = parse_pose_options(options, n, self.reset_options)
        self.sim.check_reset(**poses)
        if seeds is not None:
            seeds = [seeds + i for i in range(n)] if isinstance(seeds, int) else seeds
            self._bank = GeneratorBank([seeding.np_random(s)[0] for s in seeds])
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        self.sim.new_outputs()
        self.sim.reset(self.sim.all_rows, self._bank, **poses)
        self._needs_reset[:] = False
        self._started = True
        return self.sim.obs, self._infos()

    def _infos(self) -> dict[str, Any]:
        """Gymnasium's batched info (each key with its ``_key`` mask) of the outputs."""
        info = self.sim.batch_info()
        mask = np.ones(self.num_envs, dtype=bool)
        for key, value in list(info.items()):
            if isinstance(value, dict):
                value.update(dict.fromkeys([f"_{k}" for k in value], mask))
            info[f"_{key}"] = mask
        return info

    def step(self, actions: ArrayLike) -> tuple[NDArray[np.float32], NDArray[np.float64],
                                                 NDArray[np.bool_], NDArray[np.bool_],
                                                 dict[str, Any]]:
        """Step every row; finished rows are reset as ``autoreset_mode`` says.

        Raises
        ------
        ValueError
            If ``actions`` is not ``(num_envs, 2)`` finite real numbers (nothing is stepped).
        gymnasium.error.ResetNeeded
            Before the first :meth:`reset`.
        gymnasium.error.ClosedEnvironmentError
            After :meth:`close`.
        """
        check_open(self.closed, "step")
        acts = check_action(actions, (self.num_envs,))
        if not self._started:
            raise ResetNeeded("step: call reset() before step()")
        sim = self.sim
        sim.new_outputs()  # the arrays returned below are not written again
        # every row steps (the kernel's blocks stay whole runs of rows); a finished row
        # under next-step autoreset then starts anew, which overwrites all that its step wrote
        sim.step(acts)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            sim.reset_where(self._needs_reset, self._bank)
        obs, rewards, terminated, truncated = sim.obs, sim.reward, sim.terminated, sim.truncated
        done = terminated | truncated
        infos = self._infos()
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in rows:
                final_obs[i] = obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"] = {k: v for k, v in infos.items() if not k.startswith(
                ("final", "_final"))}
            infos["_final_info"] = done.copy()
            sim.new_outputs()  # the reset must not write into the infos above
            sim.reset_where(done, self._bank)
            obs[rows] = sim.obs[rows]  # obs is no output of the simulator any more
        self._needs_reset = done
        return obs, rewards, terminated, truncated, infos

    def render(self) -> NDArray[np.uint8] | None:
        """Frame of row 0 (reference, robot and current reference point).

        Raises ``ResetNeeded`` before the first :meth:`reset` and
        ``ClosedEnvironmentError`` after :meth:`close`.
        """
        check_open(self.closed, "render")
        if self.render_mode is None:
            return None
        if not self._started:
            raise ResetNeeded("render: call reset() before render()")
        from wmr_gym.envs.rendering import TrackingRenderer

        if self._renderer is None:
            self._renderer = TrackingRenderer()
        sim = self.sim
        return self._renderer.draw(sim.reference_path(0), [], sim.pose[0],
                                   sim.reference_rows(slice(0, 1))[0])

    def close_extras(self, **kwargs: Any) -> None:
        self._renderer = None


class UnicycleTrackingVectorEnv(TrackingTask, UnicycleVectorEnv):
    """``num_envs`` copies of :class:`~wmr_gym.envs.env.UnicycleTrackingEnv`, batched.

    It runs the same :class:`~wmr_gym.tasks.tracking.simulator.TrackingSimulator` kernel as
    the single env: with ``reset(seed=s)``, row ``i`` follows exactly the
    trajectory of a single env reset with ``seed=s + i`` and given the same
    actions. The arrays that ``reset`` and ``step`` return (observations,
    rewards, flags, every info array) are the ones the kernel wrote, not
    copies; later steps never write them again.

    Parameters
    ----------
    num_envs : int
        Number of robots.
    autoreset_mode : AutoresetMode or str
        ``"next_step"`` (Gymnasium's default) or ``"same_step"`` (what SB3
        needs: the returned observation of a finished row is already the
        first of its next episode; the last one is in ``info["final_obs"]``
        and its info in ``info["final_info"]``).
    render_mode : str, optional
        ``"rgb_array"`` renders row 0.
    **options
        The single env's arguments (``trajectory``, ``conditions``, ...).
    """
