"""Analytic reference families: line, circle, figure-eight, sinusoid, square,
stop-and-go and a randomized smooth family.

Each family is a :class:`~wmr_gym.reference.Reference` whose flat outputs and
their derivatives are closed forms. Speeds are in m/s, sizes in m, times in s.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import prange
from numpy.typing import ArrayLike, NDArray

from wmr_gym._jit import TABLE_PARALLEL_ROWS, batched, jit
from wmr_gym.reference import (
    Reference,
    ReferenceDistribution,
    _heading_rows,
    _local_headings,
    _place_row,
)

__all__ = [
    "LineReference",
    "CircleReference",
    "FigureEightReference",
    "SinusoidReference",
    "SquareReference",
    "StopAndGoReference",
    "RandomSmoothReference",
    "RandomSmoothFamily",
]

Arr = NDArray[np.float64]


def _positive(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not (np.all(np.isfinite(value)) and np.all(np.asarray(value) > 0)):
            raise ValueError(f"{owner}.{name}: must be > 0, got {value!r}")


def _zeros_like2(t: Arr) -> Arr:
    return np.zeros(t.shape + (2,))


class LineReference(Reference):
    """Straight line at constant ``speed`` along the start heading."""

    def __init__(self, speed: float = 0.5, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("LineReference", speed=speed)
        self.speed = float(speed)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        zero = np.zeros_like(t)
        p = np.stack([self.speed * t, zero], axis=-1)
        dp = np.stack([np.full_like(t, self.speed), zero], axis=-1)
        return p, dp, _zeros_like2(t)


class CircleReference(Reference):
    """Circle of ``radius`` starting at the start pose, counter-clockwise when
    ``direction = +1`` and clockwise when ``-1``."""

    def __init__(self, radius: float = 2.0, speed: float = 0.5, direction: int = 1,
                 duration: float = 20.0, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("CircleReference", radius=radius, speed=speed)
        if direction not in (1, -1):
            raise ValueError(f"CircleReference.direction: must be +1 or -1, got {direction!r}")
        self.radius, self.speed, self.direction = float(radius), float(speed), int(direction)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        r, w, sg = self.radius, self.speed / self.radius, self.direction
        c, s = np.cos(w * t), np.sin(w * t)
        p = np.stack([r * s, sg * r * (1.0 - c)], axis=-1)
        dp = np.stack([r * w * c, sg * r * w * s], axis=-1)
        ddp = np.stack([-r * w * w * s, sg * r * w * w * c], axis=-1)
        return p, dp, ddp


class FigureEightReference(Reference):
    """Figure-eight (1:2 Lissajous) ``x = A sin(w t)``, ``y = (A/2) sin(2 w t)``
    with ``w = speed / A``; the speed varies between ``speed`` and ``sqrt(2) speed``."""

    def __init__(self, size: float = 2.0, speed: float = 0.5, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("FigureEightReference", size=size, speed=speed)
        self.size, self.speed = float(size), float(speed)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        a, w = self.size, self.speed / self.size
        p = np.stack([a * np.sin(w * t), 0.5 * a * np.sin(2 * w * t)], axis=-1)
        dp = np.stack([a * w * np.cos(w * t), a * w * np.cos(2 * w * t)], axis=-1)
        ddp = np.stack([-a * w * w * np.sin(w * t), -2 * a * w * w * np.sin(2 * w * t)], axis=-1)
        return p, dp, ddp


class SinusoidReference(Reference):
    """``x = speed t``, ``y = amplitude sin(2 pi x / wavelength)``."""

    def __init__(self, speed: float = 0.5, amplitude: float = 1.0, wavelength: float = 6.0,
                 duration: float = 20.0, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("SinusoidReference", speed=speed, amplitude=amplitude, wavelength=wavelength)
        self.speed, self.amplitude, self.wavelength = float(speed), float(amplitude), float(
            wavelength)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        k = 2 * np.pi / self.wavelength
        v, a = self.speed, self.amplitude
        p = np.stack([v * t, a * np.sin(k * v * t)], axis=-1)
        dp = np.stack([np.full_like(t, v), a * k * v * np.cos(k * v * t)], axis=-1)
        ddp = np.stack([np.zeros_like(t), -a * (k * v) ** 2 * np.sin(k * v * t)], axis=-1)
        return p, dp, ddp


class SquareReference(Reference):
    """Square of ``side`` run at constant ``speed``, corners included.

    A path for point B (:class:`~wmr_gym.controllers.PointBController`): at a
    corner ``theta_d`` jumps by ``direction * pi/2`` and ``omega_d`` is 0 between
    corners (the turn is an impulse), so state-feedback laws see a step there.
    """

    def __init__(self, side: float = 2.0, speed: float = 0.5, direction: int = 1,
                 duration: float = 20.0, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("SquareReference", side=side, speed=speed)
        if direction not in (1, -1):
            raise ValueError(f"SquareReference.direction: must be +1 or -1, got {direction!r}")
        self.side, self.speed, self.direction = float(side), float(speed), int(direction)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        s = self.speed * t
        seg = np.floor(s / self.side)
        along = s - seg * self.side
        k = np.mod(seg, 4)
        heading = self.direction * k * np.pi / 2
        # corners of the square in order, starting at the origin
        corner_x = np.select([k == 0, k == 1, k == 2, k == 3], [0.0, self.side, self.side, 0.0])
        corner_y = self.direction * np.select([k == 0, k == 1, k == 2, k == 3],
                                              [0.0, 0.0, self.side, self.side])
        u = np.stack([np.round(np.cos(heading)), np.round(np.sin(heading))], axis=-1)
        p = np.stack([corner_x, corner_y], axis=-1) + along[..., None] * u
        return p, self.speed * u, _zeros_like2(t)


class StopAndGoReference(Reference):
    """A non-persistent reference: it stops every ``period`` seconds.

    Arc length ``s(t) = speed (t - (P / 2 pi) sin(2 pi t / P))`` along a circle
    of ``radius`` (a straight line when ``radius`` is ``inf``): the speed
    ``speed (1 - cos(2 pi t / P))`` runs from 0 to ``2 speed`` and back.
    """

    persistent = False

    def __init__(self, speed: float = 0.3, period: float = 5.0, radius: float = 3.0,
                 duration: float = 20.0, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        _positive("StopAndGoReference", speed=speed, period=period, radius=radius)
        self.speed, self.period, self.radius = float(speed), float(period), float(radius)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        w = 2 * np.pi / self.period
        s = self.speed * (t - np.sin(w * t) / w)
        ds = self.speed * (1 - np.cos(w * t))
        dds = self.speed * w * np.sin(w * t)
        if np.isinf(self.radius):
            zero = np.zeros_like(t)
            return (np.stack([s, zero], -1), np.stack([ds, zero], -1),
                    np.stack([dds, zero], -1))
        r = self.radius
        c, sn = np.cos(s / r), np.sin(s / r)
        p = np.stack([r * sn, r * (1 - c)], axis=-1)
        tangent = np.stack([c, sn], axis=-1)
        normal = np.stack([-sn, c], axis=-1) / r
        dp = tangent * ds[..., None]
        ddp = normal * (ds**2)[..., None] + tangent * dds[..., None]
        return p, dp, ddp


class RandomSmoothReference(Reference):
    """Smooth persistent reference ``x = v t + sum a_k sin(wx_k t + phx_k)``,
    ``y = sum b_k sin(wy_k t + phy_k)`` with batched parameters.

    Parameters
    ----------
    speed : array_like, shape (...)
        Mean forward speed ``v`` [m/s].
    ax, wx, phx, ay, wy, phy : array_like, shape (..., K)
        Amplitudes [m], frequencies [rad/s] and phases [rad] of the harmonics.
    """

    def __init__(self, speed: ArrayLike, ax: ArrayLike, wx: ArrayLike, phx: ArrayLike,
                 ay: ArrayLike, wy: ArrayLike, phy: ArrayLike, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: ArrayLike = False) -> None:
        super().__init__(duration, start, reverse)
        self.speed = np.asarray(speed, dtype=np.float64)
        self.ax, self.wx, self.phx, self.ay, self.wy, self.phy = (
            np.asarray(a, dtype=np.float64) for a in (ax, wx, phx, ay, wy, phy))
        _positive("RandomSmoothReference", speed=self.speed)

    def _param_batch_shape(self) -> tuple[int, ...]:
        return self.speed.shape

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        batch = self.speed.shape
        k = self.ax.shape[-1]
        params = [np.ascontiguousarray(np.broadcast_to(a, batch + (k,)).reshape(-1, k))
                  for a in (self.ax, self.wx, self.phx, self.ay, self.wy, self.phy)]
        speed = np.ascontiguousarray(self.speed.reshape(-1))
        out = np.empty((3, speed.size, t.size, 2))
        _harmonic_outputs(speed.size, speed, *params, np.ascontiguousarray(t), _is_uniform(t),
                          out)
        shape = batch + (t.size, 2)
        return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


@jit
def _harmonic_row(speed, ax, wx, phx, ay, wy, phy, t, uniform, p, dp, ddp):  # pragma: no cover
    """p, dp, ddp ``(L, 2)`` of one :class:`RandomSmoothReference` (harmonics ``(K,)``).

    On a uniform grid the harmonics advance by a rotation per sample (angle
    addition) instead of new sines and cosines.
    """
    n_h = ax.shape[0]
    m = 2 * n_h  # harmonics of x, then of y
    amp = np.empty(m)
    w = np.empty(m)
    ph = np.empty(m)
    for j in range(n_h):
        amp[j], w[j], ph[j] = ax[j], wx[j], phx[j]
        amp[n_h + j], w[n_h + j], ph[n_h + j] = ay[j], wy[j], phy[j]
    sn = np.sin(w * t[0] + ph)
    cs = np.cos(w * t[0] + ph)
    aw = amp * w
    aww = aw * w
    offset = amp * np.sin(ph)  # x(0) = y(0) = 0
    step = t[1] - t[0] if t.size > 1 else 0.0
    cd = np.cos(w * step)
    sd = np.sin(w * step)
    x0 = -offset[:n_h].sum()
    y0 = -offset[n_h:].sum()
    for n in range(t.size):
        if n > 0:
            if uniform:
                for j in range(m):
                    s_new = sn[j] * cd[j] + cs[j] * sd[j]
                    cs[j] = cs[j] * cd[j] - sn[j] * sd[j]
                    sn[j] = s_new
            else:
                for j in range(m):
                    sn[j] = np.sin(w[j] * t[n] + ph[j])
                    cs[j] = np.cos(w[j] * t[n] + ph[j])
        x, dx, ddx = speed * t[n] + x0, speed, 0.0
        y, dy, ddy = y0, 0.0, 0.0
        for j in range(n_h):
            x += amp[j] * sn[j]
            dx += aw[j] * cs[j]
            ddx -= aww[j] * sn[j]
            k = n_h + j
            y += amp[k] * sn[k]
            dy += aw[k] * cs[k]
            ddy -= aww[k] * sn[k]
        p[n, 0], p[n, 1] = x, y
        dp[n, 0], dp[n, 1] = dx, dy
        ddp[n, 0], ddp[n, 1] = ddx, ddy


@batched.at_least(TABLE_PARALLEL_ROWS)
def _harmonic_outputs(speed, ax, wx, phx, ay, wy, phy, t, uniform, out):  # pragma: no cover
    """Fill ``out[0..2, b, l, :]`` with p, dp, ddp of :class:`RandomSmoothReference`."""
    for b in prange(speed.size):
        _harmonic_row(speed[b], ax[b], wx[b], phx[b], ay[b], wy[b], phy[b], t, uniform,
                      out[0, b], out[1, b], out[2, b])


@jit
def _smooth_params(u, speed_lo, speed_hi, freq_lo, freq_hi, k, reverse_prob):  # pragma: no cover
    """Parameters of :class:`RandomSmoothFamily` references from uniforms ``(B, 3 + 6k)``.

    Returns speed, heading, ax, wx, phx, ay, wy, phy (``(B,)`` or ``(B, k)``)
    and reverse ``(B,)``; see the family's docstring for the distribution.
    """
    n = u.shape[0]
    speed = speed_lo + (speed_hi - speed_lo) * u[:, 0]
    heading = np.pi * (2 * u[:, 1] - 1)
    wx = freq_lo + (freq_hi - freq_lo) * u[:, 2:2 + k]
    wy = freq_lo + (freq_hi - freq_lo) * u[:, 2 + k:2 + 2 * k]
    phx = 2 * np.pi * u[:, 2 + 2 * k:2 + 3 * k]
    phy = 2 * np.pi * u[:, 2 + 3 * k:2 + 4 * k]
    ax = np.empty((n, k))
    ay = np.empty((n, k))
    for b in range(n):
        # amplitudes with sum(a * w) equal to the budget fraction of the speed
        sx = 0.0
        sy = 0.0
        for j in range(k):
            sx += u[b, 2 + 4 * k + j] * wx[b, j]
            sy += u[b, 2 + 5 * k + j] * wy[b, j]
        for j in range(k):
            ax[b, j] = u[b, 2 + 4 * k + j] / max(sx, 1e-12) * 0.3 * speed[b]
            ay[b, j] = u[b, 2 + 5 * k + j] / max(sy, 1e-12) * 0.8 * speed[b]
    reverse = u[:, u.shape[1] - 1] < reverse_prob
    return speed, heading, ax, wx, phx, ay, wy, phy, reverse


@batched.at_least(TABLE_PARALLEL_ROWS)
def _smooth_tables(speed, heading, ax, wx, phx, ay, wy, phy, reverse, t, uniform, dp,
                   out, rows):  # pragma: no cover
    """Harmonics and the first table pass of each reference: ``out[rows[b]]``
    ``(L, 5)`` but its headings, and the local velocities ``dp[b]`` ``(L, 2)``."""
    for b in prange(speed.size):
        p = np.empty((t.size, 2))
        ddp = np.empty((t.size, 2))
        _harmonic_row(speed[b], ax[b], wx[b], phx[b], ay[b], wy[b], phy[b], t, uniform,
                      p, dp[b], ddp)
        _place_row(p, dp[b], ddp, 0.0, 0.0, heading[b], reverse[b], out[rows[b]])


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


class RandomSmoothFamily(ReferenceDistribution):
    """Draws :class:`RandomSmoothReference` s: the default training distribution.

    The mean speed is uniform in ``speed_range`` [m/s]; three harmonics per axis
    with frequencies uniform in ``frequency_range`` [rad/s]. Amplitudes are
    scaled so that ``sum |a_k| wx_k <= 0.3 v`` and ``sum |b_k| wy_k <= 0.8 v``:
    the speed stays within ``[0.7 v, 1.53 v]`` (persistent) and the turn rate
    bounded by ``2.1 max(frequency_range)``. The start heading is uniform on the
    circle; a reference is driven in reverse with probability ``reverse_prob``.
    """

    n_harmonics = 3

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

    def _params(self, u: NDArray[np.float64]) -> tuple[NDArray[Any], ...]:
        u = np.ascontiguousarray(u, dtype=np.float64).reshape(-1, self.n_uniforms)
        return _smooth_params(u, *self.speed_range, *self.frequency_range, self.n_harmonics,
                              self.reverse_prob)

    def from_uniforms(self, u: NDArray[np.float64]) -> RandomSmoothReference:
        """References from uniforms ``u`` of shape ``(B, n_uniforms)`` in [0, 1)."""
        speed, heading, ax, wx, phx, ay, wy, phy, reverse = self._params(u)
        start = np.stack([np.zeros_like(speed), np.zeros_like(speed), heading], -1)
        return RandomSmoothReference(speed, ax, wx, phx, ay, wy, phy, duration=self.duration,
                                     start=start, reverse=reverse)

    def table(self, u: NDArray[np.float64], t: NDArray[np.float64],
              out: NDArray[np.float64] | None = None,
              rows: NDArray[np.int64] | None = None) -> NDArray[np.float64]:
        """Tables ``(B, L, 5)`` in compiled passes (equal to ``from_uniforms(u).sample(t)``),
        written in place into ``out[rows]`` when given (see the base class)."""
        params = self._params(u)
        t = np.ascontiguousarray(t, dtype=np.float64)
        n = params[0].size
        out, rows = self._table_target(n, t.size, out, rows)
        dp = np.empty((n, t.size, 2))
        _smooth_tables(n, *params, t, _is_uniform(t), dp, out, rows)
        _heading_rows(n, _local_headings(dp), params[1], params[8], out, rows)
        return out
