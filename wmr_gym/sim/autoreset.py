"""The vector env's autoreset in one compiled call.

Between two steps, the vector env starts new episodes in the rows that ended
(about 14 of 4096 per step in the default config). :func:`reset_where` finds
the rows, draws their uniforms, starts their reference streams and runs the reset
kernel in one compiled call instead of a sequence of Python calls, with the
same numbers: the uniforms are drawn by numpy's own PCG64 ``next_double``
(:func:`wmr_gym.core.rng.draw_rows`), the streams started by the family's
compiled starter (:attr:`~wmr_gym.references.base.StreamEmitter.start`) and the
rows reset by the kernel's :func:`~wmr_gym.sim.kernel._reset_rows`.
:class:`~wmr_gym.sim.kernel.StepKernel` binds the last two per family and task.
"""

from __future__ import annotations

from wmr_gym.core.rng import draw_rows

__all__ = ["reset_where"]


def _bound_per_build(*args: object) -> None:
    """A name of :func:`reset_where`'s source that :class:`~wmr_gym.sim.kernel.StepKernel`
    binds anew for each family and task: never called as it is."""
    raise NotImplementedError("bound by StepKernel for each stream emitter and task stage")


#: The family's compiled stream starter and the task's reset kernel, bound per build.
stream_start = reset_rows = _bound_per_build


def reset_where(done, max_rows, next_double, addresses, given, rows, u, u_ref, poses, args,
                st, ref, par, out):  # pragma: no cover - compiled per family and task
    """Start new episodes in the rows ``i`` with ``done[i]``, as the simulator's
    ``reset(np.flatnonzero(done), bank)`` does; returns how many rows that is.

    With more than ``max_rows`` such rows (or none) nothing is drawn and no state written:
    the caller resets them itself (the threaded builds serve many rows).
    ``rows``, ``u`` ``(>= max_rows, RESET_UNIFORMS)``, ``u_ref`` ``(>= max_rows, n_uniforms)``
    and ``poses`` ``(>= max_rows, 3)`` are scratch; ``addresses`` are the rows'
    PCG64 states (:attr:`~wmr_gym.core.rng.GeneratorBank.addresses`), ``args``
    the stream starter's (:attr:`~wmr_gym.references.base.StreamStarter.args`);
    ``given`` is False (it types the reset kernel's flag as the Python path does).
    """
    m = 0
    for i in range(done.size):  # the rows, counted beyond what the scratch holds
        if done[i]:
            if m < max_rows:
                rows[m] = i
            m += 1
    if m == 0 or m > max_rows:
        return m
    draw_rows(next_double, addresses, rows[:m], u[:m], u_ref[:m])
    stream_start(u_ref[:m], rows[:m], args)
    reset_rows(rows[:m], u[:m], poses[:m], given, st, ref, par, out)
    return m
