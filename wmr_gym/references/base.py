"""Reference trajectories and differential flatness (docs/math.md §2).

A :class:`Reference` gives the flat outputs ``p_d(t)`` and their first two
time derivatives analytically. :meth:`Reference.sample` turns them into the
reference state: ``theta_d`` (continuous in time), ``v_d`` and ``omega_d``.
Parameters may carry leading batch axes (one reference per environment).
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numba import prange
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import TABLE_PARALLEL_ROWS, batched, jit, lane_jit
from wmr_gym.robot.kinematics import wrap_angle_scalar

__all__ = ["Reference", "ReferenceDistribution", "StreamedDistribution", "StreamEmitter",
           "StreamStarter",
           "flatness", "STOP_SPEED", "TABLE_COLUMNS", "REF_COLUMNS", "EMIT_TIME", "EMIT_GO",
           "EMIT_SAMPLE", "EMIT_SCRATCH", "EMIT_SCRATCH_COLUMNS"]

#: Speeds below this [m/s] count as a stop: heading is held from the last motion.
STOP_SPEED = 1e-9

#: Columns of the table returned by :meth:`Reference.sample`.
TABLE_COLUMNS = ("x_d", "y_d", "theta_d", "v_d", "omega_d")


@lane_jit
def flat_sample_scalar(px, py, dx, dy, ddx, ddy, x0, y0, c, s, reverse):
    """One sample of a table from local flat outputs (§2): the position
    ``(px, py)`` placed by ``(x0, y0)`` and ``(c, s) = (cos h0, sin h0)``, and
    ``v_d``, ``omega_d`` from the local derivatives (the placement does not
    change them). Returns ``(x_d, y_d, v_d, omega_d)``; ``omega_d = 0`` at stops."""
    speed2 = dx * dx + dy * dy
    speed = math.sqrt(speed2)
    return (x0 + c * px - s * py, y0 + s * px + c * py, -speed if reverse else speed,
            (ddy * dx - ddx * dy) / speed2 if speed > STOP_SPEED else 0.0)


@jit
def _place_row(p, dp, ddp, x0, y0, h0, reverse, out):  # pragma: no cover - compiled
    """First pass of one reference's table ``out`` ``(L, 5)``: columns 0, 1, 3, 4
    by :func:`flat_sample_scalar` for the local flat outputs ``(L, 2)``."""
    c, s = math.cos(h0), math.sin(h0)
    for n in range(p.shape[0]):
        out[n, 0], out[n, 1], out[n, 3], out[n, 4] = flat_sample_scalar(
            p[n, 0], p[n, 1], dp[n, 0], dp[n, 1], ddp[n, 0], ddp[n, 1], x0, y0, c, s, reverse)


@jit
def _heading_row(raw, h0, reverse, out):  # pragma: no cover - compiled
    """Second pass: ``theta_d`` into column 2 of ``out`` from ``raw`` ``(L,)``,
    the angles ``atan2`` of the local velocity, turned by ``h0`` (and by ``pi``
    in reverse). It is unwrapped along the grid and held through stops
    (back-filled before the first motion); the first moving heading lies in
    ``(-pi, pi]`` (plus ``pi`` in reverse)."""
    flip = math.pi if reverse else 0.0
    theta = h0 + flip
    for n in range(raw.shape[0]):
        if abs(out[n, 3]) > STOP_SPEED:
            theta = wrap_angle_scalar(raw[n] + h0) + flip
            break
    for n in range(raw.shape[0]):
        if abs(out[n, 3]) > STOP_SPEED:
            theta += wrap_angle_scalar(raw[n] + h0 + flip - theta)
        out[n, 2] = theta


@batched.at_least(TABLE_PARALLEL_ROWS)
def _place_rows(p, dp, ddp, start, reverse, out):  # pragma: no cover - compiled
    """:func:`_place_row` for each of ``B`` references: inputs ``(B, L, 2)``."""
    for b in prange(p.shape[0]):
        _place_row(p[b], dp[b], ddp[b], start[b, 0], start[b, 1], start[b, 2], reverse[b], out[b])


@batched.at_least(TABLE_PARALLEL_ROWS)
def _heading_rows(raw, h0, reverse, out):  # pragma: no cover - compiled
    """:func:`_heading_row` for each of ``B`` references (``raw`` ``(B, L)``, ``h0``
    ``(B,)``) into the tables ``out[b]``."""
    for b in prange(raw.shape[0]):
        _heading_row(raw[b], h0[b], reverse[b], out[b])


def _local_headings(dp: NDArray[np.float64]) -> NDArray[np.float64]:
    """``atan2(ydot, xdot)`` of local velocities ``(B, L, 2)``, shape ``(B, L)``.

    numpy's ``arctan2`` runs in SIMD lanes, several times faster than a
    compiled scalar loop.
    """
    return np.arctan2(dp[..., 1], dp[..., 0])


def _table(p: NDArray[np.float64], dp: NDArray[np.float64], ddp: NDArray[np.float64],
           start: ArrayLike, reverse: ArrayLike) -> NDArray[np.float64]:
    """Tables ``(*batch, L, 5)`` from local flat outputs ``(*batch, L, 2)``."""
    start = np.asarray(start, np.float64)
    reverse = np.asarray(reverse, bool)
    batch = np.broadcast_shapes(p.shape[:-2], dp.shape[:-2], ddp.shape[:-2], start.shape[:-1],
                                reverse.shape)
    length = np.broadcast_shapes(p.shape[-2:-1], dp.shape[-2:-1], ddp.shape[-2:-1])[0]

    def flat(a: NDArray[Any], tail: tuple[int, ...]) -> NDArray[Any]:
        if a.shape != batch + tail:  # broadcast into a writable copy (numba dispatches
            a = np.broadcast_to(a, batch + tail).copy()  # read-only arrays more slowly)
        return np.ascontiguousarray(a).reshape((-1,) + tail)

    out = np.empty((int(np.prod(batch, dtype=np.int64)), length, 5))
    dp, start, reverse = flat(dp, (length, 2)), flat(start, (3,)), flat(reverse, ())
    _place_rows(out.shape[0], flat(p, (length, 2)), dp, flat(ddp, (length, 2)), start, reverse,
                out)
    _heading_rows(out.shape[0], _local_headings(dp), start[:, 2].copy(), reverse, out)
    return out.reshape(batch + (length, 5))


def flatness(dp: ArrayLike, ddp: ArrayLike, reverse: ArrayLike = False
             ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Reference heading and inputs from the flat outputs' derivatives (§2).

    ``v_d = +-sqrt(xdot^2 + ydot^2)``, ``theta_d = atan2(ydot, xdot) + k pi``,
    ``omega_d = (yddot xdot - xddot ydot) / (xdot^2 + ydot^2)``.

    Parameters
    ----------
    dp, ddp : array_like, shape (..., L, 2)
        ``(xdot_d, ydot_d)`` [m/s] and ``(xddot_d, yddot_d)`` [m/s^2] on an
        increasing time grid of ``L`` samples.
    reverse : array_like of bool, shape (...)
        Drive backwards (``k = 1``: ``v_d < 0``, ``theta_d`` turned by pi).

    Returns
    -------
    theta_d : ndarray, shape (..., L)
        Heading [rad], unwrapped along the grid (continuous); held through
        stops (speed below :data:`STOP_SPEED`).
    v_d : ndarray, shape (..., L)
        Driving velocity [m/s], negative in reverse.
    omega_d : ndarray, shape (..., L)
        Steering velocity [rad/s]; 0 at stops.
    """
    dp = np.asarray(dp, np.float64)
    tab = _table(np.zeros_like(dp), dp, np.asarray(ddp, np.float64), np.zeros(3), reverse)
    return tab[..., 2], tab[..., 3], tab[..., 4]


class Reference(abc.ABC):
    """A twice-differentiable Cartesian reference ``p_d(t)`` for the axle midpoint.

    Subclasses implement :meth:`local_flat_outputs` in a local frame whose
    origin and axes are then placed by ``start``.

    Parameters
    ----------
    duration : float
        Length of the reference [s]; the episode is truncated there.
    start : array_like, shape (..., 3)
        Pose ``(x0 [m], y0 [m], heading0 [rad])`` of the local frame.
    reverse : array_like of bool, shape (...)
        Drive the path backwards (``v_d < 0``).
    """

    #: ``True`` when ``|v_d|`` stays bounded away from zero.
    persistent: bool = True

    def __init__(self, duration: float, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: ArrayLike = False) -> None:
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"{type(self).__name__}.duration: must be > 0 s, got {duration!r}")
        start = np.asarray(start, dtype=np.float64)
        if start.shape[-1:] != (3,) or not np.all(np.isfinite(start)):
            raise ValueError(f"{type(self).__name__}.start: must be finite (x, y, heading), "
                             f"got {start!r}")
        self.duration = float(duration)
        self.start = start
        self.reverse = np.asarray(reverse, dtype=bool)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch axes of the parameters (``()`` for one reference)."""
        return np.broadcast_shapes(self.start.shape[:-1], self.reverse.shape,
                                   self._param_batch_shape())

    def _param_batch_shape(self) -> tuple[int, ...]:
        return ()

    @abc.abstractmethod
    def local_flat_outputs(self, t: NDArray[np.float64]
                           ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                      NDArray[np.float64]]:
        """``p, dp, ddp`` in the local frame, each ``(*batch, L, 2)`` for ``t`` ``(L,)``."""

    def flat_outputs(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                  NDArray[np.float64]]:
        """Flat outputs in the world frame.

        Parameters
        ----------
        t : array_like, shape (L,)
            Times [s].

        Returns
        -------
        p, dp, ddp : ndarray, shape (*batch, L, 2)
            Position [m], velocity [m/s] and acceleration [m/s^2] of ``p_d``.
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        p, dp, ddp = self.local_flat_outputs(t)
        h = self.start[..., None, 2]
        c, s = np.cos(h), np.sin(h)

        def rot(u: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.stack([c * u[..., 0] - s * u[..., 1], s * u[..., 0] + c * u[..., 1]],
                            axis=-1)

        return rot(p) + self.start[..., None, :2], rot(dp), rot(ddp)

    def sample(self, t: ArrayLike) -> NDArray[np.float64]:
        """Reference state on an increasing time grid.

        Parameters
        ----------
        t : array_like, shape (L,)
            Increasing times [s], fine enough that ``theta_d`` moves less than
            pi between samples (it is unwrapped along the grid).

        Returns
        -------
        ndarray, shape (*batch, L, 5)
            Columns :data:`TABLE_COLUMNS`: ``x_d, y_d`` [m], ``theta_d`` [rad],
            ``v_d`` [m/s], ``omega_d`` [rad/s].
        """
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        p, dp, ddp = self.local_flat_outputs(t)
        return _table(p, dp, ddp, self.start, self.reverse)

    def time_grid(self, dt: float, extra_steps: int = 0) -> NDArray[np.float64]:
        """Control-period grid ``k dt`` for ``k = 0 .. n_steps + extra_steps``."""
        return dt * np.arange(self.n_steps(dt) + 1 + extra_steps)

    def n_steps(self, dt: float) -> int:
        """Number of control periods of length ``dt`` in the reference."""
        return int(np.floor(self.duration / dt + 1e-9))


class ReferenceDistribution(abc.ABC):
    """A family that draws one reference per episode from the env's ``np_random``.

    A draw takes :attr:`n_uniforms` numbers ``rng.random(n_uniforms)`` from
    each generator and maps them with :meth:`from_uniforms`.
    """

    duration: float

    @property
    @abc.abstractmethod
    def n_uniforms(self) -> int:
        """Uniform numbers that one reference takes."""

    @abc.abstractmethod
    def from_uniforms(self, u: NDArray[np.float64]) -> Reference:
        """References (batch axis first) from uniforms ``(B, n_uniforms)``."""

    def table(self, u: NDArray[np.float64], t: NDArray[np.float64],
              out: NDArray[np.float64] | None = None,
              rows: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Reference tables ``(B, L, 5)`` of :meth:`from_uniforms` ``(u)`` on the grid ``t``.

        The same as ``self.from_uniforms(u).sample(t)``; families may override
        it with a faster fused path (the env calls it at every reset of a
        distribution that it does not stream). With
        ``out`` ``(N, L, 5)`` and ``rows`` ``(B,)``, table ``b`` is written to
        ``out[rows[b]]`` and ``out`` is returned.
        """
        tables = self.from_uniforms(u).sample(t)
        if out is None:
            return tables
        out, rows = self._table_target(tables.shape[0], tables.shape[1], out, rows)
        out[rows] = tables
        return out

    @staticmethod
    def _table_target(n: int, length: int, out: NDArray[np.float64] | None,
                      rows: ArrayLike | None) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Where :meth:`table` writes ``n`` tables of ``length`` samples: a new
        ``(n, length, 5)`` array, or ``out[rows]`` after checking the shapes."""
        if out is None:
            return np.empty((n, length, 5)), np.arange(n)
        rows = np.asarray(rows, dtype=np.int64)
        if out.shape[1:] != (length, 5) or rows.shape != (n,):
            raise ValueError(f"table: out must be (N, {length}, 5) and rows ({n},), got "
                             f"{out.shape} and {rows.shape}")
        return out, rows

    def draw(self, rngs: Sequence[np.random.Generator]) -> Reference:
        """Draw ``len(rngs)`` references (batch axis first), one per generator."""
        return self.from_uniforms(np.stack([rng.random(self.n_uniforms) for rng in rngs])
                                  if len(rngs) else np.zeros((0, self.n_uniforms)))


#: Columns of the step kernel's reference samples (its tables and rings): the table's,
#: then the cosine and sine of ``theta_d`` (the reward's ``cos e3`` is a dot product
#: with them).
REF_COLUMNS = (*TABLE_COLUMNS, "cos_theta_d", "sin_theta_d")

# Columns of the step kernel's slab that a block emitter (StreamEmitter.rows) reads and
# writes: the rows' times and go flags, their samples, then columns of its own.
#: Slab column of each row's sample time [s] (in).
EMIT_TIME = 0
#: Slab column of each row's go flag: 1.0 emits and advances the stream, 0.0 leaves it (in).
EMIT_GO = 1
#: First of the slab columns of each row's sample, one per :data:`REF_COLUMNS` (out).
EMIT_SAMPLE = 2
#: First slab column that a block emitter may use as scratch.
EMIT_SCRATCH = EMIT_SAMPLE + len(REF_COLUMNS)
#: Scratch columns a block emitter may use, from :data:`EMIT_SCRATCH` on.
EMIT_SCRATCH_COLUMNS = 12


class StreamEmitter(NamedTuple):
    """The compiled emitters of a streamed family (``numba`` functions with
    ``_nrt=False`` semantics: no allocation), which the step kernel binds.

    Attributes
    ----------
    sample : compiled ``(state, i, t, out, r, n, first)``
        Write the reference at time ``t`` [s] (columns :data:`TABLE_COLUMNS`
        and then ``cos theta_d, sin theta_d``) into ``out[r, n]`` from stream
        ``state[:, i]``, and advance that stream by one grid step; ``first``
        starts the heading.
    rows : compiled ``(state, i0, m, w)``
        The same for the run of streams ``i = i0 + j``, ``j < m``, through the
        slab ``w`` ``(columns, >= m)``: the time of row ``j`` is
        ``w[EMIT_TIME, j]``; only rows with ``w[EMIT_GO, j] > 0`` advance, and
        every row's sample goes to ``w[EMIT_SAMPLE + c, j]`` (column ``c`` of
        :data:`REF_COLUMNS`; the samples of the others are not used). The
        numbers are the ones ``sample`` gives, bit for bit; the run is what lets
        a loop over the rows vectorize.
    start : compiled ``(u, rows, args)``
        Start the streams ``rows`` from the uniforms ``u`` ``(m, n_uniforms)``
        on the calling thread, as the family's starter
        (:meth:`StreamedDistribution.stream_starter`) does when called with
        ``(u, rows)``; ``args`` is that starter's :attr:`StreamStarter.args`.
        The simulator's compiled autoreset calls it (see
        :meth:`~wmr_gym.sim.simulator.Simulator.reset_where`).
    """

    sample: Any
    rows: Any
    start: Any


class StreamStarter(abc.ABC):
    """What :meth:`StreamedDistribution.stream_starter` returns: a callable
    ``start(u, rows)`` with the simulator's arrays bound, and those bound
    arguments as :attr:`args` for the family's compiled
    :attr:`StreamEmitter.start` (which does the same with no Python call)."""

    #: The fixed arguments of the family's compiled ``StreamEmitter.start`` (a tuple).
    args: tuple[Any, ...]

    @abc.abstractmethod
    def __call__(self, u: NDArray[np.float64], rows: NDArray[np.int64]) -> None:
        """Start the streams ``rows`` from the uniforms ``u`` ``(m, n_uniforms)``."""


class StreamedDistribution(ReferenceDistribution):
    """A distribution whose references the kernel emits sample by sample.

    Instead of a table of the whole episode per row, the simulator keeps
    :attr:`stream_state_size` numbers per row and a ring of the few samples
    the observation looks ahead; each step calls :attr:`stream_emitter` to
    write the next sample. A family opts in by implementing this interface;
    the simulator and the kernel know no particular family.
    """

    @property
    @abc.abstractmethod
    def stream_state_size(self) -> int:
        """Numbers in one stream's state: a column of the state ``(size, N)``, by
        column so that a run of rows is a run of memory."""

    @property
    @abc.abstractmethod
    def stream_emitter(self) -> StreamEmitter:
        """The family's compiled emitters (see :class:`StreamEmitter`)."""

    @abc.abstractmethod
    def stream_starter(self, t: NDArray[np.float64], n_samples: int,
                       state: NDArray[np.float64], out: NDArray[np.float64],
                       keep: NDArray[np.float64] | None = None
                       ) -> StreamStarter:
        """A callable ``start(u, rows)`` that draws the references of ``u``
        ``(m, n_uniforms)``, starts their streams in ``state[:, rows]`` and emits
        the samples ``n < n_samples`` of the uniform grid ``t`` into
        ``out[rows, n & (W - 1)]`` (a ring of ``W`` samples); ``u`` is kept in
        ``keep[rows]`` when given. Its :attr:`~StreamStarter.args` are what the
        emitter's compiled ``start`` takes to do the same."""
