"""The randomized smooth reference family: the default training distribution.

A :class:`RandomSmoothReference` is ``x = v t + sum_k a_k sin(wx_k t + phx_k)``,
``y = sum_k b_k sin(wy_k t + phy_k)``, shifted to start at the origin and then
placed at a start heading; :class:`RandomSmoothFamily` draws them.

Streaming
---------
The env does not tabulate a drawn reference at reset. Each row of the kernel
keeps its reference as a *stream*: :data:`STATE_SIZE` numbers (the harmonics'
amplitudes, their sines and cosines at the next sample, the rotation that
advances them by one grid step, the running heading and the last velocity).
The heading turns from sample to sample by the small angle between successive
velocities, so it is continuous with no unwrapping. :func:`emit_sample`
writes one reference sample from it and advances it, once per control period,
into a ring of the few samples that the observation looks ahead;
:func:`emit_rows` does the same for a run of streams in vectorized passes
(the state is stored by column, ``(STATE_SIZE, N)``, so a run of rows is a
run of memory).
:meth:`RandomSmoothFamily.table` runs the same emitter over a whole grid, so its
tables are, bit for bit, what the env sees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import prange
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.jit import TABLE_PARALLEL_ROWS, batched, borrowing_jit, jit
from wmr_gym.core.trig import (
    atan2_in_series_range,
    atan2_series_scalar,
    atan2_small_scalar,
    sinc_cos_scalar,
)
from wmr_gym.references.base import (
    EMIT_GO,
    EMIT_SAMPLE,
    EMIT_SCRATCH,
    EMIT_TIME,
    STOP_SPEED,
    Reference,
    StreamedDistribution,
    StreamEmitter,
    StreamStarter,
    flat_sample_scalar,
)
from wmr_gym.robot.kinematics import wrap_angle_scalar

__all__ = ["RandomSmoothReference", "RandomSmoothFamily", "STATE_SIZE", "emit_sample", "emit_rows",
           "start_rows"]

Arr = NDArray[np.float64]

#: Harmonics per axis.
N_HARMONICS = 3
_M = 2 * N_HARMONICS  # harmonics of x, then of y

# one stream's state (a column of the state array): scalars, then blocks of _M per
# harmonic quantity
_V, _X0, _Y0, _C0, _S0, _H0, _REV, _TH, _DXP, _DYP = range(10)
_AMP = 10
_AW, _AWW, _CD, _SD, _SN, _CS = (_AMP + _M * q for q in range(1, 7))
#: Numbers in one stream's state (a column of the ``(STATE_SIZE, N)`` state).
STATE_SIZE = _CS + _M


@borrowing_jit
def _draw_row(u, b, speed_lo, speed_hi, freq_lo, freq_hi, reverse_prob, amp, w, ph):
    """Reference ``b`` of :class:`RandomSmoothFamily` from its uniforms ``u[b]``
    ``(3 + 6K)``: the harmonics' amplitudes, frequencies and phases into
    ``amp[b], w[b], ph[b]`` ``(2K,)`` (those of x, then of y); returns
    ``(speed, heading, reverse)``. See the family's docstring for the law."""
    k = N_HARMONICS
    speed = speed_lo + (speed_hi - speed_lo) * u[b, 0]
    heading = np.pi * (2 * u[b, 1] - 1)
    for j in range(_M):
        w[b, j] = freq_lo + (freq_hi - freq_lo) * u[b, 2 + j]
        ph[b, j] = 2 * np.pi * u[b, 2 + 2 * k + j]
    # amplitudes with sum(a * w) equal to the budget fraction of the speed
    sx = 0.0
    sy = 0.0
    for j in range(k):
        sx += u[b, 2 + 4 * k + j] * w[b, j]
        sy += u[b, 2 + 5 * k + j] * w[b, k + j]
    for j in range(k):
        amp[b, j] = u[b, 2 + 4 * k + j] / max(sx, 1e-12) * 0.3 * speed
        amp[b, k + j] = u[b, 2 + 5 * k + j] / max(sy, 1e-12) * 0.8 * speed
    return speed, heading, u[b, u.shape[1] - 1] < reverse_prob


@borrowing_jit
def _stream_init(state, i, speed, heading, amp, w, ph, b, reverse, t0, step):
    """Set ``state[:, i]`` to the reference with harmonics ``amp[b], w[b], ph[b]``
    at its sample at ``t0`` [s], on a grid of ``step`` [s]; ``x(0) = y(0) = 0``."""
    state[_V, i], state[_H0, i] = speed, heading
    state[_C0, i], state[_S0, i] = math.cos(heading), math.sin(heading)
    state[_REV, i] = 1.0 if reverse else 0.0
    state[_TH, i] = 0.0
    x0 = 0.0
    y0 = 0.0
    for j in range(_M):
        a, wj, pj = amp[b, j], w[b, j], ph[b, j]
        state[_AMP + j, i] = a
        state[_AW + j, i] = a * wj
        state[_AWW + j, i] = a * wj * wj
        sinc, cos = sinc_cos_scalar(wj * step)  # a small angle: no libm call
        state[_CD + j, i], state[_SD + j, i] = cos, wj * step * sinc
        sn = math.sin(wj * t0 + pj)
        state[_SN + j, i], state[_CS + j, i] = sn, math.cos(wj * t0 + pj)
        offset = a * (sn if t0 == 0.0 else math.sin(pj))  # the value at t = 0
        if j < N_HARMONICS:
            x0 -= offset
        else:
            y0 -= offset
    state[_X0, i], state[_Y0, i] = x0, y0


@borrowing_jit(inline="always")
def _axis_outputs(state, i, p, dp, first):
    """One axis of the local flat outputs: ``(p, pdot, pddot)`` from the harmonics
    ``first .. first + N_HARMONICS - 1`` of ``state[:, i]`` added to ``(p, dp, 0)``."""
    ddp = 0.0
    for h in range(first, first + N_HARMONICS):
        sn, cs = state[_SN + h, i], state[_CS + h, i]
        p += state[_AMP + h, i] * sn
        dp += state[_AW + h, i] * cs
        ddp -= state[_AWW + h, i] * sn
    return p, dp, ddp


@borrowing_jit(inline="always")
def _local_outputs(state, i, t):
    """Local flat outputs ``(x, y, xdot, ydot, xddot, yddot)`` at ``t`` [s] from
    the harmonics' sines and cosines held in ``state[:, i]``."""
    x, dx, ddx = _axis_outputs(state, i, state[_V, i] * t + state[_X0, i], state[_V, i], 0)
    y, dy, ddy = _axis_outputs(state, i, state[_Y0, i], 0.0, N_HARMONICS)
    return x, y, dx, dy, ddx, ddy


@borrowing_jit(inline="always")
def _turned(state, i, h):
    """Sine and cosine of harmonic ``h`` of ``state[:, i]`` one grid step on."""
    sn, cs = state[_SN + h, i], state[_CS + h, i]
    cd, sd = state[_CD + h, i], state[_SD + h, i]
    return sn * cd + cs * sd, cs * cd - sn * sd


@borrowing_jit(inline="always")
def _advance(state, i):
    """Turn every harmonic of ``state[:, i]`` by one grid step (angle addition)."""
    for h in range(_M):
        state[_SN + h, i], state[_CS + h, i] = _turned(state, i, h)


@borrowing_jit(inline="always")
def _unit_velocity(c0, s0, dx, dy, v, reverse):
    """``(cos theta_d, sin theta_d)`` of a moving sample: its unit velocity turned by
    the start heading ``(c0, s0)`` (and reversed), no sine, no cosine."""
    unit = (-1.0 if reverse else 1.0) / abs(v)
    return (c0 * dx - s0 * dy) * unit, (s0 * dx + c0 * dy) * unit


@borrowing_jit(inline="always")
def _turn_arguments(last_dx, last_dy, dx, dy):
    """``(y, x)`` of the atan2 of the angle from the last velocity to this one."""
    return last_dx * dy - last_dy * dx, last_dx * dx + last_dy * dy


@borrowing_jit(inline="always")  # numba-IR inlined into the step kernel
def emit_sample(state, i, t, out, r, n, first):
    """Write the reference state at ``t`` [s], the stream's next sample, into
    ``out[r, n, :5]`` (:data:`~wmr_gym.references.base.TABLE_COLUMNS`), and when
    ``out`` has 7 columns ``cos theta_d, sin theta_d`` into ``out[r, n, 5:7]``;
    advance stream ``state[:, i]`` by one grid step. ``first`` starts the heading:
    it lies in ``(-pi, pi]`` (plus ``pi`` in reverse); later samples turn it by
    the angle between the last velocity and this one."""
    x, y, dx, dy, ddx, ddy = _local_outputs(state, i, t)
    _advance(state, i)
    reverse = state[_REV, i] > 0.0
    px, py, v, w = flat_sample_scalar(x, y, dx, dy, ddx, ddy, 0.0, 0.0, state[_C0, i],
                                      state[_S0, i], reverse)
    out[r, n, 0], out[r, n, 1], out[r, n, 3], out[r, n, 4] = px, py, v, w
    h0 = state[_H0, i]
    flip = math.pi if reverse else 0.0
    theta = h0 + flip if first else state[_TH, i]
    moving = abs(v) > STOP_SPEED  # always, for this persistent family
    if moving:
        if first:
            theta = wrap_angle_scalar(math.atan2(dy, dx) + h0) + flip
        else:  # turned by the angle from the last velocity to this one: continuous
            ay, ax = _turn_arguments(state[_DXP, i], state[_DYP, i], dx, dy)
            theta += atan2_small_scalar(ay, ax)
        state[_DXP, i], state[_DYP, i] = dx, dy
    state[_TH, i] = theta
    out[r, n, 2] = theta
    if out.shape[2] >= 7:
        if moving:
            out[r, n, 5], out[r, n, 6] = _unit_velocity(state[_C0, i], state[_S0, i], dx, dy, v,
                                                        reverse)
        else:
            out[r, n, 5], out[r, n, 6] = math.cos(theta), math.sin(theta)


# emit_rows' scratch columns of the slab: the local flat outputs, the heading before
# the turn and the turn's atan2 arguments
_LX, _LY, _LDX, _LDY, _LDDX, _LDDY, _PRE, _AY, _AX = range(EMIT_SCRATCH, EMIT_SCRATCH + 9)


@borrowing_jit(error_model="numpy")  # called, not inlined: one build serves both of a kernel's
def emit_rows(state, i0, m, w):
    """:func:`emit_sample` (not ``first``) for the run of streams ``i0 + j``, ``j < m``,
    through the slab ``w`` (see :class:`~wmr_gym.references.base.StreamEmitter`): the
    same numbers, in short loops over the rows that the compiler vectorizes
    (each writes few columns: a loop that writes many of one array is left
    scalar for the checks its stores would need). A stream whose
    ``w[EMIT_GO, j]`` is 0 keeps its state (every store selects). The heading
    turns by the series of :func:`~wmr_gym.core.trig.atan2_series_scalar`; a turn
    beyond its range, or a stop, is evaluated again with libm afterwards."""
    for j in range(m):  # the local flat outputs, from the harmonics' current phases
        i = np.uint64(i0 + j)
        w[_LX, j], w[_LDX, j], w[_LDDX, j] = _axis_outputs(
            state, i, state[_V, i] * w[EMIT_TIME, j] + state[_X0, i], state[_V, i], 0)
    for j in range(m):
        i = np.uint64(i0 + j)
        w[_LY, j], w[_LDY, j], w[_LDDY, j] = _axis_outputs(state, i, state[_Y0, i], 0.0,
                                                          N_HARMONICS)
    for h in range(_M):  # each harmonic one step on, where go
        for j in range(m):
            i = np.uint64(i0 + j)
            sn, cs = _turned(state, i, h)
            go = w[EMIT_GO, j] > 0.0
            state[_SN + h, i] = sn if go else state[_SN + h, i]
            state[_CS + h, i] = cs if go else state[_CS + h, i]
    for j in range(m):  # the sample but its heading
        i = np.uint64(i0 + j)
        reverse = state[_REV, i] > 0.0
        c0, s0 = state[_C0, i], state[_S0, i]
        dx, dy = w[_LDX, j], w[_LDY, j]
        px, py, v, om = flat_sample_scalar(w[_LX, j], w[_LY, j], dx, dy, w[_LDDX, j],
                                           w[_LDDY, j], 0.0, 0.0, c0, s0, reverse)
        w[EMIT_SAMPLE, j], w[EMIT_SAMPLE + 1, j] = px, py
        w[EMIT_SAMPLE + 3, j], w[EMIT_SAMPLE + 4, j] = v, om
        w[EMIT_SAMPLE + 5, j], w[EMIT_SAMPLE + 6, j] = _unit_velocity(c0, s0, dx, dy, v, reverse)
    rare = False
    for j in range(m):  # the heading
        i = np.uint64(i0 + j)
        go = w[EMIT_GO, j] > 0.0
        dx, dy = w[_LDX, j], w[_LDY, j]
        theta, last_dx, last_dy = state[_TH, i], state[_DXP, i], state[_DYP, i]
        ay, ax = _turn_arguments(last_dx, last_dy, dx, dy)
        moving = abs(w[EMIT_SAMPLE + 3, j]) > STOP_SPEED
        rare |= go & (not (moving & atan2_in_series_range(ay, ax)))  # & and |: no branches
        turned = theta + atan2_series_scalar(ay, ax) if moving else theta
        w[EMIT_SAMPLE + 2, j] = turned
        w[_PRE, j], w[_AY, j], w[_AX, j] = theta, ay, ax
        state[_TH, i] = turned if go else theta
    for j in range(m):  # the stream's last velocity, where go
        i = np.uint64(i0 + j)
        keep = (w[EMIT_GO, j] <= 0.0) | (abs(w[EMIT_SAMPLE + 3, j]) <= STOP_SPEED)
        dxp, dyp = state[_DXP, i], state[_DYP, i]
        state[_DXP, i] = dxp if keep else w[_LDX, j]
        state[_DYP, i] = dyp if keep else w[_LDY, j]
    if rare:  # a large turn or a stop: those rows again, with libm
        for j in range(m):
            if not w[EMIT_GO, j] > 0.0:
                continue
            i = np.uint64(i0 + j)
            ay, ax = w[_AY, j], w[_AX, j]
            if abs(w[EMIT_SAMPLE + 3, j]) > STOP_SPEED:
                if not atan2_in_series_range(ay, ax):
                    theta = w[_PRE, j] + math.atan2(ay, ax)
                    state[_TH, i] = theta
                    w[EMIT_SAMPLE + 2, j] = theta
            else:
                theta = w[EMIT_SAMPLE + 2, j]
                w[EMIT_SAMPLE + 5, j], w[EMIT_SAMPLE + 6, j] = math.cos(theta), math.sin(theta)


#: Streams start on several threads from this many samples in all.
STREAM_PARALLEL_SAMPLES = 2000


@batched.at_least(STREAM_PARALLEL_SAMPLES)  # called with rows x samples
def _start_streams(u, speed_lo, speed_hi, freq_lo, freq_hi, reverse_prob, t, n_samples, state,
                   out, rows, mask, amp, w, ph, keep):  # pragma: no cover - compiled
    """Draw reference ``b`` from ``u[b]``, start stream ``rows[b]`` of ``state``
    with it on the uniform grid ``t`` and emit its first ``n_samples`` samples
    into ``out[rows[b], n & mask]``; ``amp, w, ph`` ``(B, 2K)`` are scratch.
    ``u[b]`` is kept in ``keep[rows[b]]`` unless ``keep`` has no rows."""
    step = t[1] - t[0] if t.size > 1 else 0.0
    for b in prange(rows.size):
        i = rows[b]
        if keep.shape[0] > 0:
            for c in range(u.shape[1]):
                keep[i, c] = u[b, c]
        speed, heading, reverse = _draw_row(u, b, speed_lo, speed_hi, freq_lo, freq_hi,
                                            reverse_prob, amp, w, ph)
        _stream_init(state, i, speed, heading, amp, w, ph, b, reverse, t[0], step)
        for n in range(n_samples):
            emit_sample(state, i, t[n], out, i, n & mask, n == 0)


@jit
def _harmonic_row(speed, ax, wx, phx, ay, wy, phy, t, uniform, p, dp, ddp):  # pragma: no cover
    """p, dp, ddp ``(L, 2)`` of one :class:`RandomSmoothReference` (harmonics ``(K,)``).

    On a uniform grid the harmonics advance by a rotation per sample, as in a
    stream; on another grid they are evaluated anew at each time.
    """
    amp, w, ph = np.empty((1, _M)), np.empty((1, _M)), np.empty((1, _M))
    amp[0, :N_HARMONICS], amp[0, N_HARMONICS:] = ax, ay
    w[0, :N_HARMONICS], w[0, N_HARMONICS:] = wx, wy
    ph[0, :N_HARMONICS], ph[0, N_HARMONICS:] = phx, phy
    state = np.empty((STATE_SIZE, 1))
    step = t[1] - t[0] if t.size > 1 else 0.0
    _stream_init(state, 0, speed, 0.0, amp, w, ph, 0, False, t[0], step)
    for n in range(t.size):
        if n > 0 and not uniform:
            for j in range(_M):
                state[_SN + j, 0] = math.sin(w[0, j] * t[n] + ph[0, j])
                state[_CS + j, 0] = math.cos(w[0, j] * t[n] + ph[0, j])
        p[n, 0], p[n, 1], dp[n, 0], dp[n, 1], ddp[n, 0], ddp[n, 1] = _local_outputs(state, 0,
                                                                                    t[n])
        if uniform:
            _advance(state, 0)


@batched.at_least(TABLE_PARALLEL_ROWS)
def _harmonic_outputs(speed, ax, wx, phx, ay, wy, phy, t, uniform, out):  # pragma: no cover
    """Fill ``out[0..2, b, l, :]`` with p, dp, ddp of :class:`RandomSmoothReference`."""
    for b in prange(speed.size):
        _harmonic_row(speed[b], ax[b], wx[b], phx[b], ay[b], wy[b], phy[b], t, uniform,
                      out[0, b], out[1, b], out[2, b])


class RandomSmoothReference(Reference):
    """Smooth persistent reference ``x = v t + sum a_k sin(wx_k t + phx_k)``,
    ``y = sum b_k sin(wy_k t + phy_k)`` (shifted so that it starts at the local
    origin) with batched parameters.

    Parameters
    ----------
    speed : array_like, shape (...)
        Mean forward speed ``v`` [m/s].
    ax, wx, phx, ay, wy, phy : array_like, shape (..., 3)
        Amplitudes [m], frequencies [rad/s] and phases [rad] of the harmonics.
    """

    def __init__(self, speed: ArrayLike, ax: ArrayLike, wx: ArrayLike, phx: ArrayLike,
                 ay: ArrayLike, wy: ArrayLike, phy: ArrayLike, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: ArrayLike = False) -> None:
        super().__init__(duration, start, reverse)
        self.speed = np.asarray(speed, dtype=np.float64)
        self.ax, self.wx, self.phx, self.ay, self.wy, self.phy = (
            np.asarray(a, dtype=np.float64) for a in (ax, wx, phx, ay, wy, phy))
        _positive_speed(self.speed)
        if self.ax.shape[-1:] != (N_HARMONICS,):
            raise ValueError(f"RandomSmoothReference.ax: needs {N_HARMONICS} harmonics on the "
                             f"last axis, got shape {self.ax.shape}")

    def _param_batch_shape(self) -> tuple[int, ...]:
        return self.speed.shape

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        batch = self.speed.shape
        params = [np.ascontiguousarray(np.broadcast_to(a, batch + (N_HARMONICS,)).reshape(
            -1, N_HARMONICS)) for a in (self.ax, self.wx, self.phx, self.ay, self.wy, self.phy)]
        speed = np.ascontiguousarray(self.speed.reshape(-1))
        out = np.empty((3, speed.size, t.size, 2))
        _harmonic_outputs(speed.size, speed, *params, np.ascontiguousarray(t), _is_uniform(t),
                          out)
        shape = batch + (t.size, 2)
        return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


def _positive_speed(speed: Arr) -> None:
    if not (np.all(np.isfinite(speed)) and np.all(speed > 0)):
        raise ValueError(f"RandomSmoothReference.speed: must be > 0, got {speed!r}")


@jit
def _smooth_params(u, speed_lo, speed_hi, freq_lo, freq_hi, reverse_prob):  # pragma: no cover
    """Parameters of :class:`RandomSmoothFamily` references from uniforms ``(B, 3 + 6K)``
    by :func:`_draw_row`: speed, heading, ax, wx, phx, ay, wy, phy (``(B,)``
    or ``(B, K)``) and reverse ``(B,)``."""
    n = u.shape[0]
    k = N_HARMONICS
    amp, w, ph = np.empty((n, 2 * k)), np.empty((n, 2 * k)), np.empty((n, 2 * k))
    speed, heading = np.empty(n), np.empty(n)
    reverse = np.empty(n, dtype=np.bool_)
    for b in range(n):
        speed[b], heading[b], reverse[b] = _draw_row(u, b, speed_lo, speed_hi, freq_lo, freq_hi,
                                                     reverse_prob, amp, w, ph)
    return (speed, heading, amp[:, :k], w[:, :k], ph[:, :k], amp[:, k:], w[:, k:], ph[:, k:],
            reverse)


@jit
def _uniform_grid(t):  # pragma: no cover - compiled
    if t.size <= 2:
        return False
    step = t[1] - t[0]
    tol = 1e-12 * max(1.0, t[t.size - 1])
    for n in range(1, t.size - 1):
        if abs((t[n + 1] - t[n]) - step) > tol:
            return False
    return True


def _is_uniform(t: NDArray[np.float64]) -> bool:
    """Whether the grid ``t`` is evenly spaced (to 1e-12 of its span)."""
    return bool(_uniform_grid(np.ascontiguousarray(t, dtype=np.float64)))


_start_streams_serial = _start_streams.serial


@borrowing_jit
def start_rows(u, rows, args):  # pragma: no cover - compiled
    """:func:`_start_streams` on the calling thread, its fixed arguments
    ``args = (head, tail)`` around ``rows`` (:attr:`_StreamStarter.args`)."""
    head, tail = args
    _start_streams_serial(u, *head, rows, *tail)


class _StreamStarter(StreamStarter):
    """The callable of :meth:`RandomSmoothFamily.stream_starter` (picklable)."""

    def __init__(self, n_uniforms: int, n_samples: int, head: tuple[Any, ...],
                 tail: tuple[Any, ...]) -> None:
        self.n_uniforms, self.n_samples = n_uniforms, n_samples
        self.args = (head, tail)

    def __call__(self, u: NDArray[np.float64], rows: NDArray[np.int64]) -> None:
        u = np.ascontiguousarray(u, dtype=np.float64).reshape(-1, self.n_uniforms)
        rows = np.asarray(rows, dtype=np.int64)
        head, tail = self.args
        _start_streams(rows.size * self.n_samples, u, *head, rows, *tail)


class RandomSmoothFamily(StreamedDistribution):
    """Draws :class:`RandomSmoothReference` s: the default training distribution.

    The mean speed is uniform in ``speed_range`` [m/s]; three harmonics per axis
    with frequencies uniform in ``frequency_range`` [rad/s]. Amplitudes are
    scaled so that ``sum |a_k| wx_k <= 0.3 v`` and ``sum |b_k| wy_k <= 0.8 v``:
    the speed stays within ``[0.7 v, 1.53 v]`` (persistent) and the turn rate
    bounded by ``2.1 max(frequency_range)``. The start heading is uniform on the
    circle; a reference is driven in reverse with probability ``reverse_prob``.
    The env streams these references (see the module docstring).
    """

    n_harmonics = N_HARMONICS

    def __init__(self, speed_range: tuple[float, float] = (0.2, 0.5),
                 frequency_range: tuple[float, float] = (0.2, 0.8), duration: float = 20.0,
                 reverse_prob: float = 0.0) -> None:
        lo, hi = speed_range
        if not (0 < lo <= hi and np.isfinite(hi)):
            raise ValueError(f"RandomSmoothFamily.speed_range: need 0 < low <= high, "
                             f"got {speed_range!r}")
        flo, fhi = frequency_range
        if not (0 < flo <= fhi and np.isfinite(fhi)):
            raise ValueError(f"RandomSmoothFamily.frequency_range: need 0 < low <= high, "
                             f"got {frequency_range!r}")
        if not 0 <= reverse_prob <= 1:
            raise ValueError(f"RandomSmoothFamily.reverse_prob: must be in [0, 1], "
                             f"got {reverse_prob!r}")
        if not duration > 0:
            raise ValueError(f"RandomSmoothFamily.duration: must be > 0, got {duration!r}")
        self.speed_range = (float(lo), float(hi))
        self.frequency_range = (float(flo), float(fhi))
        self.duration = float(duration)
        self.reverse_prob = float(reverse_prob)

    @property
    def n_uniforms(self) -> int:
        """Uniform numbers that one reference takes from the generator."""
        return 3 + 6 * self.n_harmonics

    @property
    def stream_state_size(self) -> int:
        """Numbers in one stream's state (:data:`STATE_SIZE`)."""
        return STATE_SIZE

    @property
    def stream_emitter(self) -> StreamEmitter:
        """:func:`emit_sample`, :func:`emit_rows` and :func:`start_rows`."""
        return StreamEmitter(emit_sample, emit_rows, start_rows)

    def _params(self, u: NDArray[np.float64]) -> tuple[NDArray[Any], ...]:
        u = np.ascontiguousarray(u, dtype=np.float64).reshape(-1, self.n_uniforms)
        return _smooth_params(u, *self.speed_range, *self.frequency_range, self.reverse_prob)

    def from_uniforms(self, u: NDArray[np.float64]) -> RandomSmoothReference:
        """References from uniforms ``u`` of shape ``(B, n_uniforms)`` in [0, 1)."""
        speed, heading, ax, wx, phx, ay, wy, phy, reverse = self._params(u)
        start = np.stack([np.zeros_like(speed), np.zeros_like(speed), heading], -1)
        return RandomSmoothReference(speed, ax, wx, phx, ay, wy, phy, duration=self.duration,
                                     start=start, reverse=reverse)

    def start_streams(self, u: NDArray[np.float64], t: NDArray[np.float64], n_samples: int,
                      state: NDArray[np.float64], out: NDArray[np.float64],
                      rows: NDArray[np.int64], keep: NDArray[np.float64] | None = None) -> None:
        """Start the streams of the references drawn from ``u`` ``(B, n_uniforms)``.

        Stream ``b`` goes to ``state[:, rows[b]]`` (``state`` is ``(STATE_SIZE, N)``)
        and emits its samples ``n < n_samples`` of the uniform grid ``t``
        ``(L,)`` into ``out[rows[b], n % W]``, ``out`` being ``(N, W, >= 5)``
        with ``W`` a power of two (a ring) or ``W = L`` (a whole table); 7
        columns add ``cos theta_d, sin theta_d`` (see :func:`emit_sample`).
        With ``keep`` ``(N, n_uniforms)``, ``u[b]`` is stored in ``keep[rows[b]]``.
        """
        self.stream_starter(t, n_samples, state, out, keep)(u, rows)

    def stream_starter(self, t: NDArray[np.float64], n_samples: int, state: NDArray[np.float64],
                       out: NDArray[np.float64], keep: NDArray[np.float64] | None = None
                       ) -> StreamStarter:
        """:meth:`start_streams` with all but ``u`` and ``rows`` fixed and checked once
        (the simulator calls it at every reset)."""
        width = out.shape[1]
        if not (width == t.size or width & (width - 1) == 0) or not 0 <= n_samples <= t.size:
            raise ValueError(f"start_streams: out must hold W = {t.size} samples or a power "
                             f"of two, and n_samples <= {t.size}; got W = {width}, "
                             f"n_samples = {n_samples}")
        mask = -1 if width == t.size else width - 1
        head = (*self.speed_range, *self.frequency_range, self.reverse_prob,
                np.ascontiguousarray(t, dtype=np.float64), n_samples, state, out)
        tail = (mask, *np.empty((3, state.shape[1], 2 * self.n_harmonics)),  # scratch
                np.empty((0, self.n_uniforms)) if keep is None else keep)
        return _StreamStarter(self.n_uniforms, n_samples, head, tail)

    def table(self, u: NDArray[np.float64], t: NDArray[np.float64],
              out: NDArray[np.float64] | None = None,
              rows: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Tables ``(B, L, 5)`` equal to ``from_uniforms(u).sample(t)``: on a uniform
        grid, the streams that the env runs (see the module docstring), written
        in place into ``out[rows]`` when given (see the base class)."""
        t = np.ascontiguousarray(t, dtype=np.float64)
        if not _is_uniform(t):
            return super().table(u, t, out, rows)
        n = np.asarray(u).reshape(-1, self.n_uniforms).shape[0]
        out, rows = self._table_target(n, t.size, out, rows)
        self.start_streams(u, t, t.size, np.empty((STATE_SIZE, out.shape[0])), out, rows)
        return out
