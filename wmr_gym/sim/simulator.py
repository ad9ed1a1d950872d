"""Batched simulation state: the one engine behind the single and the vector env.

:class:`Simulator` owns the state of ``num_envs`` robots as arrays,
draws each episode's randomness from the generator of the env that owns the
row, and advances rows with the compiled kernel of :mod:`wmr_gym.sim.kernel`.
"""

from __future__ import annotations

import math
import numbers
import sys
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from wmr_gym.core.jit import PARALLEL_MIN_ROWS
from wmr_gym.core.rng import NEXT_DOUBLE, GeneratorBank, uniforms
from wmr_gym.core.validation import check_poses, require
from wmr_gym.references.base import Reference, StreamedDistribution
from wmr_gym.sim import kernel as _kernel
from wmr_gym.sim.state import (
    OUTPUT_SPECS,
    STATE_SPECS,
    ArraySpec,
    Outputs,
    State,
    TaskSpec,
    allocate,
    batch_info,
    info_plan,
    row_info,
)

__all__ = ["Simulator", "MAX_STEPS", "check_episode_steps", "MAX_ENVS", "MAX_TABLE_BYTES",
           "COMPILED_RESET_ROWS"]

#: Most control periods in one episode (a week at 20 Hz is 1.2e7).
MAX_STEPS = 10**7


def check_episode_steps(field: str, duration: float, dt: float) -> None:
    """``ValueError`` naming ``env.<field>`` unless an episode of ``duration`` [s] at
    the control period ``dt`` [s] has between 1 and :data:`MAX_STEPS` periods."""
    require(duration >= dt, "env", field, f"an episode of {duration} s is shorter than the "
            f"control period dt = {dt} s")
    require(duration / dt <= MAX_STEPS, "env", field,
            f"an episode of {duration} s at dt = {dt} s has {duration / dt:.3g} control "
            f"periods, more than {MAX_STEPS:.0e}")


#: Most rows of one simulator (a bound with a sane use: 2^24 robots need GBs).
MAX_ENVS = 1 << 24

#: Most memory [bytes] for the reference tables of a distribution that is not streamed.
MAX_TABLE_BYTES = 4 << 30

#: Most rows that :meth:`Simulator.reset_where` starts in one compiled call on
#: the calling thread (more go through :meth:`~Simulator.reset`'s threaded builds).
COMPILED_RESET_ROWS = PARALLEL_MIN_ROWS

#: ``sys.getrefcount`` of an output that only the simulator holds, in the loop
#: of ``new_outputs``: its tuple of outputs, the loop's variable and the call's
#: own argument.
_OWN_REFS = 3


class Simulator:
    """State and physics of ``num_envs`` robots, for the task its subclass declares.

    A task's simulator (:class:`wmr_gym.tasks.tracking.Simulator`,
    :class:`wmr_gym.tasks.posture.PostureSimulator`) sets :attr:`task` and
    :attr:`stage` and builds its kernel parameters (:meth:`kernel_params`); the
    arrays, the robot, the reference tables or streams and the kernel are this
    class's.

    The arrays are declared once in :mod:`wmr_gym.sim.state`: :attr:`st` holds
    the per-row state (:data:`~wmr_gym.sim.state.STATE_SPECS`), :attr:`out` the
    outputs of the last step or reset (:data:`~wmr_gym.sim.state.OUTPUT_SPECS`),
    and each array is also an attribute of the simulator (``sim.pose``,
    ``sim.obs``, ...).

    Parameters
    ----------
    config
        The task's config (:class:`~wmr_gym.tasks.tracking.config.TrackingConfig`,
        :class:`~wmr_gym.tasks.posture.config.PostureConfig`).
    num_envs : int
        Number of robots (rows).
    """

    #: The task's declaration (reward terms, parameters, info keys).
    task: TaskSpec
    #: The task's compiled stage of the kernel.
    stage: _kernel.TaskStage

    def __init__(self, config: Any, num_envs: int = 1) -> None:
        if not (isinstance(num_envs, numbers.Integral) and not isinstance(num_envs, bool)
                and num_envs >= 1):
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        n = int(num_envs)
        if n > MAX_ENVS:
            raise ValueError(f"num_envs: at most {MAX_ENVS}, got {n}")
        self.config = config
        self.num_envs = n
        self.layout = config.layout
        self.n_steps = config.n_steps
        self._init_reference(n)
        self._step_kernel = _kernel.step_kernel(self.emitter, self.stage)
        self._work = _kernel.work_slabs(n)
        self._plan = info_plan(self.task)
        self._sizes = {"delay_steps": config.conditions.delay_steps,
                       "obs_size": self.layout.size, "n_terms": len(self.task.terms)}
        # the kernel's arguments are plain tuples (they dispatch faster than named ones)
        self._st = tuple(allocate(State, STATE_SPECS, n, self._sizes, task=self.task.name))
        self.slip[:] = 1.0
        self.new_outputs(zeros=True)
        self.all_rows = np.arange(n, dtype=np.int64)
        self._reset_scratch: tuple[NDArray[Any], ...] | None = None  # of reset_where
        self.params = self.kernel_params()

    def _init_reference(self, n: int) -> None:
        """The reference tables (or streams) of ``n`` rows and their emitter."""
        config = self.config
        obs_cfg = config.observation
        self._horizon = obs_cfg.preview_steps * obs_cfg.preview_stride
        self._grid = config.dt * np.arange(self.n_steps + 1 + self._horizon)
        ref = config.reference
        #: Whether each row streams its reference (a ring of samples).
        self.streamed = isinstance(ref, StreamedDistribution)
        self.ref_mask = -1
        width = len(_kernel.REF_COLUMNS)
        if not isinstance(ref, (Reference, StreamedDistribution)):  # a table per row
            size = n * self._grid.size * width * 8
            if size > MAX_TABLE_BYTES:
                raise ValueError(
                    f"num_envs: {n} rows of {type(ref).__name__} tables of {self._grid.size} "
                    f"samples (duration / dt) need {size / 2**30:.1f} GiB, more than "
                    f"{MAX_TABLE_BYTES / 2**30:.0f} GiB; use fewer rows or shorter episodes")
        if isinstance(ref, Reference):
            self.ref_table = _kernel.kernel_table(ref.sample(self._grid).reshape(1, -1, 5))
        elif self.streamed:  # the smallest power of two that holds k .. k + 1 + horizon
            self.ref_mask = (1 << (self._horizon + 1).bit_length()) - 1
            self.ref_table = np.zeros((n, self.ref_mask + 1, width))
        else:
            self.ref_table = np.zeros((n, self._grid.size, width))
        self.emitter = ref.stream_emitter if self.streamed else _kernel.NO_STREAM
        self.streams = np.zeros((ref.stream_state_size, n) if self.streamed else (0, 1))
        self.ref_u = np.zeros((n, 0 if isinstance(ref, Reference) else ref.n_uniforms))
        #: The stream starter's arguments for the compiled autoreset (``None``: a
        #: table per row, which only Python draws; see :meth:`reset_where`).
        self._reset_args: tuple[Any, ...] | None = () if isinstance(ref, Reference) else None
        if self.streamed:
            self._start_streams = ref.stream_starter(self._grid, self._horizon + 1, self.streams,
                                                     self.ref_table, self.ref_u)
            self._reset_args = self._start_streams.args

    def new_outputs(self, zeros: bool = False) -> None:
        """Give the next steps and resets new output arrays to write.

        The outputs (:data:`~wmr_gym.sim.state.OUTPUT_SPECS`) are overwritten by
        every step and reset, for the rows that it steps or resets. After this
        call the arrays handed out before are never written again, so they can
        be returned without copies; rows that are neither stepped nor reset
        hold arbitrary values (zeros with ``zeros=True``) until they are.
        Arrays that nothing but the simulator refers to any more (no returned
        array, view or info holds them) are kept instead of new ones.
        """
        if not zeros and self._nobody_holds_outputs():
            return  # nobody else holds the current ones: writing them again is invisible
        self._out = tuple(allocate(Outputs, OUTPUT_SPECS, self.num_envs, self._sizes,
                                   np.zeros if zeros else np.empty))
        self._kept_info: _KeptInfo | None = None  # batch_info's entries: made anew for these

    def __getstate__(self) -> dict[str, Any]:
        """A copy or pickle leaves :meth:`batch_info`'s kept entries behind: copied, its
        views would no longer look into the copy's outputs."""
        return {**self.__dict__, "_kept_info": None}

    def _nobody_holds_outputs(self) -> bool:
        """Whether only the simulator, and :meth:`batch_info`'s own entries, refer to
        the current outputs and to those entries' views of them."""
        kept = self._kept_info
        holds = (0,) * len(self._out) if kept is None else kept.holds
        counts = [sys.getrefcount(a) for a in self._out]  # (no zip: its tuple holds one more)
        return (all(c <= _OWN_REFS + held for c, held in zip(counts, holds, strict=True))
                and (kept is None
                     or all(sys.getrefcount(v) <= _OWN_REFS + 1 for v in kept.views)))

    @property
    def st(self) -> State:
        """The per-row state arrays (:data:`~wmr_gym.sim.state.STATE_SPECS`)."""
        return State(*self._st)

    @property
    def out(self) -> Outputs:
        """The outputs of the last step or reset (:data:`~wmr_gym.sim.state.OUTPUT_SPECS`)."""
        return Outputs(*self._out)

    def kernel_params(self) -> NDArray[np.float64]:
        """The kernel's parameter vector of this task (:func:`~wmr_gym.sim.state.make_params`
        of :meth:`robot_params` and the task's own)."""
        raise NotImplementedError(f"{type(self).__name__} declares no kernel parameters")

    def robot_params(self) -> dict[str, Any]:
        """The kernel parameters of the robot, its actuators and the conditions
        (the same for every task)."""
        c = self.config
        cond, robot = c.conditions, c.robot
        h = c.dt / cond.substeps
        return {
            "dt": c.dt,
            "substeps": cond.substeps,
            "lag_alpha": 1.0 - math.exp(-h / cond.lag_tau) if cond.lag_tau > 0 else 1.0,
            "dv_max": robot.accel_max * h if cond.accel_limits else math.inf,
            "dw_max": robot.alpha_max * h if cond.accel_limits else math.inf,
            "rim_speed_max": robot.wheel_linear_speed_max if cond.wheel_limits else 0.0,
            "track_width": robot.track_width,
            "v_max": robot.v_max,
            "omega_max": robot.omega_max,
            "noise_v": cond.process_noise_v,
            "noise_omega": cond.process_noise_omega,
            "noise_xy": cond.loc_noise_xy,
            "noise_theta": cond.loc_noise_theta,
            "odometry_scale": cond.odometry_scale,
            "odometry_drift": cond.odometry_drift,
            "slip_v": cond.slip_v,
            "slip_omega": cond.slip_omega,
        }

    @property
    def error_bound(self) -> float:
        """Bound [m] on the observed ``|e1|, |e2|`` (the task's)."""
        raise NotImplementedError(f"{type(self).__name__} declares no error bound")

    def check_reset(self, initial_poses: NDArray[np.float64] | None = None) -> None:
        """Raise ``ValueError`` where :meth:`reset` would refuse these poses (an
        env calls it before it touches its generators); the base refuses none that
        :func:`~wmr_gym.envs.front.parse_pose_options` accepts."""

    def reset(self, rows: NDArray[np.int64], rngs: Sequence[np.random.Generator] | GeneratorBank,
              initial_poses: NDArray[np.float64] | None = None) -> None:
        """Start new episodes in ``rows``, one generator per row (``rngs[j]`` for
        ``rows[j]``, or a :class:`~wmr_gym.core.rng.GeneratorBank` indexed by row).

        Each generator draws what one call ``rng.random(RESET_UNIFORMS + m)``
        would (:meth:`episode_uniforms`, the same numbers): initial offset
        radius, direction and heading; slip on v and omega; the 53-bit noise
        key; then the ``m`` uniforms of the reference when it is a
        distribution (``m = 0`` otherwise).

        Parameters
        ----------
        rows : ndarray of int, shape (m,)
        rngs : sequence of m generators, or GeneratorBank
        initial_poses : ndarray, shape (m, 3), optional
            Start poses ``(x, y, theta)`` that replace the random offset.
        """
        rows = np.asarray(rows, dtype=np.int64)
        given = initial_poses is not None
        if given:  # checked before anything is drawn or written
            poses = check_poses("initial_pose", np.asarray(initial_poses).reshape(rows.size, 3),
                                ((rows.size, 3),))
        else:
            poses = np.zeros((rows.size, 3))
        ref = self.config.reference
        n_ref = 0 if isinstance(ref, Reference) else ref.n_uniforms
        own = _kernel.RESET_UNIFORMS
        u = self.episode_uniforms(rows, rngs, n_ref)
        if self.streamed:
            self._start_streams(u[:, own:], rows)
        elif not isinstance(ref, Reference):
            self.ref_table[rows] = _kernel.kernel_table(ref.table(u[:, own:], self._grid))
            self.ref_u[rows] = u[:, own:]
        self._step_kernel.reset_rows(rows, u, poses, given, self._st, self.ref_table,
                                     self.params, self._out)

    @staticmethod
    def episode_uniforms(rows: NDArray[np.int64],
                         rngs: Sequence[np.random.Generator] | GeneratorBank, n_ref: int
                         ) -> NDArray[np.float64]:
        """The uniforms ``(m, RESET_UNIFORMS + n_ref)`` that a reset of ``rows``
        draws (:data:`~wmr_gym.sim.kernel.RESET_UNIFORMS` of its own, then ``n_ref``
        of the task's reference), from ``rngs[j]`` for ``rows[j]`` or a
        :class:`~wmr_gym.core.rng.GeneratorBank` indexed by row."""
        n = _kernel.RESET_UNIFORMS + n_ref
        return rngs.uniforms(rows, n) if isinstance(rngs, GeneratorBank) else uniforms(rngs, n)

    def reset_where(self, done: NDArray[np.bool_], rngs: GeneratorBank) -> None:
        """Start new episodes in the rows where ``done``: what
        ``reset(np.flatnonzero(done), rngs)`` does, with the same numbers.

        For up to :data:`COMPILED_RESET_ROWS` rows, of a reference that is
        streamed or fixed and generators on PCG64, it is one compiled call
        (:mod:`wmr_gym.sim.autoreset`; the Python calls it saves took about a sixth
        of a vector env's step at 4096 rows); otherwise it is that call.

        Parameters
        ----------
        done : ndarray of bool, shape (num_envs,)
        rngs : GeneratorBank
            The rows' generators, indexed by row.

        Raises
        ------
        ValueError
            If ``done`` or ``rngs`` does not match the rows (nothing is drawn).
        """
        n = self.num_envs
        if not (type(done) is np.ndarray and done.dtype == np.bool_ and done.shape == (n,)):
            raise ValueError(f"reset_where: done must be a bool array of shape ({n},), got "
                             f"{type(done).__name__} of dtype {getattr(done, 'dtype', None)} "
                             f"and shape {getattr(done, 'shape', None)}")
        if not (isinstance(rngs, GeneratorBank) and len(rngs) == n):
            raise ValueError(f"reset_where: rngs must be a GeneratorBank of {n} generators, "
                             f"got {type(rngs).__name__}")
        addresses = rngs.addresses
        if self._reset_args is not None and addresses is not None:
            if self._reset_scratch is None:
                k = min(n, COMPILED_RESET_ROWS)
                self._reset_scratch = (np.zeros(k, dtype=np.int64),
                                       np.zeros((k, _kernel.RESET_UNIFORMS)),
                                       np.zeros((k, self.ref_u.shape[1])), np.zeros((k, 3)))
            m = self._step_kernel.reset_where(
                np.ascontiguousarray(done), COMPILED_RESET_ROWS, NEXT_DOUBLE, addresses, False,
                *self._reset_scratch, self._reset_args, self._st, self.ref_table, self.params,
                self._out)
            if m <= COMPILED_RESET_ROWS:
                return
        rows = np.flatnonzero(done)
        if rows.size:
            self.reset(rows, rngs)

    def step(self, actions: NDArray[Any], rows: NDArray[np.int64] | None = None) -> None:
        """Advance ``rows`` (all by default) by one control period.

        ``actions`` is ``(num_envs, 2)``; rows not stepped keep their state.
        Results are left in ``obs``, ``reward``, ``terminated``, ``truncated``,
        ``command``, ``executed``, ``error`` and ``terms``.
        """
        rows = self.all_rows if rows is None else rows
        self._step_kernel(rows.size, rows, *self.kernel_arguments(actions))

    def kernel_arguments(self, actions: NDArray[Any]) -> tuple[Any, ...]:
        """The arguments of the :class:`~wmr_gym.sim.kernel.StepKernel` after ``rows``."""
        return (actions, self._st, self.ref_table, self.streams, self.n_steps, self.params,
                self._work, self._out)

    def reference_path(self, i: int = 0) -> NDArray[np.float64]:
        """Positions ``(n_steps + 1, 2)`` [m] of row ``i``'s reference over its episode."""
        if self.streamed:
            grid = self._grid[: self.n_steps + 1]
            return self.config.reference.table(self.ref_u[i : i + 1], grid)[0, :, :2]
        return self.ref_table[0 if self.ref_table.shape[0] == 1 else i, : self.n_steps + 1, :2]

    def reference_rows(self, rows: NDArray[np.int64] | slice) -> NDArray[np.float64]:
        """Reference state ``(num_rows, 5)`` (:data:`~wmr_gym.references.base.TABLE_COLUMNS`)
        of ``rows`` at their current step (a copy)."""
        k = np.minimum(self.k[rows], self._grid.size - 1) & self.ref_mask
        r = 0 if self.ref_table.shape[0] == 1 else self.all_rows[rows]
        return self.ref_table[r, k, :5]

    def row_result(self, i: int) -> tuple[NDArray[np.float32], float, bool, bool,
                                          dict[str, Any]]:
        """Row ``i``'s ``(obs, reward, terminated, truncated, info)`` after its last
        step, as Gymnasium's ``step`` returns them (copies)."""
        out = self._out
        return (out[_OBS][i].copy(), float(out[_REWARD][i]), bool(out[_TERMINATED][i]),
                bool(out[_TRUNCATED][i]), row_info(out, i, self._plan))

    def info(self, i: int) -> dict[str, Any]:
        """The ``info`` dict of row ``i`` after its last step or reset: row ``i``
        of :meth:`batch_info` (copies)."""
        return row_info(self._out, i, self._plan)

    def batch_info(self) -> dict[str, Any]:
        """The ``info`` arrays of all rows (:data:`~wmr_gym.sim.state.INFO_SPECS`): the
        current outputs themselves and views of them, not copies (see
        :meth:`new_outputs`).

        A new dict at each call (its nested dicts too), whose arrays and views
        are the same objects until :meth:`new_outputs` gives new arrays: the
        simulator keeps them (making them anew took about a twentieth of a
        vector env's step at 4096 rows), and counts them when it checks
        whether anyone else holds the outputs.
        """
        if self._kept_info is None:
            info = batch_info(self._out, self._plan)
            values = [v for value in info.values()
                      for v in (value.values() if isinstance(value, dict) else (value,))]
            # a view is held by its dict, the views' tuple and the check's loop and call
            # (one more than an output: _OWN_REFS + 1)
            self._kept_info = _KeptInfo(
                info, tuple(sum(v is a or v.base is a for v in values) for a in self._out),
                tuple(v for v in values if v.base is not None))
        return {key: dict(value) if isinstance(value, dict) else value
                for key, value in self._kept_info.info.items()}


class _KeptInfo(NamedTuple):
    """:meth:`Simulator.batch_info`'s entries for the current outputs."""

    info: dict[str, Any]  # the entries (nested dicts too), copied into each call's dict
    holds: tuple[int, ...]  # how many of them refer to each output (itself or a view's base)
    views: tuple[NDArray[Any], ...]  # the entries that are views


_OBS, _REWARD, _TERMINATED, _TRUNCATED = (Outputs._fields.index(name) for name in
                                          ("obs", "reward", "terminated", "truncated"))


def _array_property(group: str, index: int, spec: ArraySpec) -> property:
    if group == "st":
        def get(self: Simulator) -> NDArray[Any]:
            return self._st[index]
    else:
        def get(self: Simulator) -> NDArray[Any]:
            return self._out[index]

    return property(get, doc=f"``{group}.{spec.name}``: {spec.doc}.")


# each declared state and output array is an attribute too: sim.pose, sim.obs, ...
for _group, _specs in (("st", STATE_SPECS), ("out", OUTPUT_SPECS)):
    for _index, _spec in enumerate(_specs):
        setattr(Simulator, _spec.name, _array_property(_group, _index, _spec))
