"""Analytic reference families: line, circle, figure-eight, sinusoid, square,
stop-and-go, the held-out families (3:2 Lissajous, spiral), and the randomized
smooth family of
:mod:`wmr_gym.references.random_smooth` (re-exported here).

Each family is a :class:`~wmr_gym.references.base.Reference` whose flat outputs and
their derivatives are closed forms. Speeds are in m/s, sizes in m, times in s.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmr_gym.core.validation import check_positive_values
from wmr_gym.references.base import Reference
from wmr_gym.references.random_smooth import RandomSmoothFamily, RandomSmoothReference

__all__ = [
    "LineReference",
    "CircleReference",
    "FigureEightReference",
    "SinusoidReference",
    "SquareReference",
    "StopAndGoReference",
    "LissajousReference",
    "SpiralReference",
    "RandomSmoothReference",
    "RandomSmoothFamily",
]

Arr = NDArray[np.float64]


def _zeros_like2(t: Arr) -> Arr:
    return np.zeros(t.shape + (2,))


class LineReference(Reference):
    """Straight line at constant ``speed`` along the start heading."""

    def __init__(self, speed: float = 0.5, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        check_positive_values("LineReference", speed=speed)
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
        check_positive_values("CircleReference", radius=radius, speed=speed)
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
        check_positive_values("FigureEightReference", size=size, speed=speed)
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
        check_positive_values("SinusoidReference", speed=speed, amplitude=amplitude,
                              wavelength=wavelength)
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
        check_positive_values("SquareReference", side=side, speed=speed)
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
        check_positive_values("StopAndGoReference", speed=speed, period=period, radius=radius)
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


class LissajousReference(Reference):
    """3:2 Lissajous ``x = A sin(3 w t)``, ``y = A sin(2 w t)`` with
    ``w = speed / (A sqrt(6.5))``: the speed's root mean square over a period is
    ``speed`` and it varies between about ``0.36 speed`` and ``sqrt(2) speed``; it
    never stops. A family of the held-out set (no agent trains or is selected on
    it, no gain is tuned on it)."""

    def __init__(self, size: float = 2.0, speed: float = 0.5, duration: float = 20.0,
                 start: ArrayLike = (0.0, 0.0, 0.0), reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        check_positive_values("LissajousReference", size=size, speed=speed)
        self.size, self.speed = float(size), float(speed)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        a, w = self.size, self.speed / (self.size * np.sqrt(6.5))
        p = np.stack([a * np.sin(3 * w * t), a * np.sin(2 * w * t)], axis=-1)
        dp = np.stack([3 * a * w * np.cos(3 * w * t), 2 * a * w * np.cos(2 * w * t)], axis=-1)
        ddp = np.stack([-9 * a * w * w * np.sin(3 * w * t), -4 * a * w * w * np.sin(2 * w * t)],
                       axis=-1)
        return p, dp, ddp


class SpiralReference(Reference):
    """Outward spiral at constant ``speed``: the radius grows as
    ``r = radius + growth t`` [m] and the polar angle as
    ``phi = (k / growth) ln(r / radius)`` with ``k = sqrt(speed^2 - growth^2)``, so
    ``|dp/dt| = speed`` exactly while the curvature falls from about
    ``1 / radius``. A family of the held-out set."""

    def __init__(self, speed: float = 0.5, radius: float = 0.6, growth: float = 0.06,
                 duration: float = 20.0, start: ArrayLike = (0.0, 0.0, 0.0),
                 reverse: bool = False) -> None:
        super().__init__(duration, start, reverse)
        check_positive_values("SpiralReference", speed=speed, radius=radius, growth=growth)
        if not growth < speed:
            raise ValueError(f"SpiralReference.growth: must be below speed ({speed}), got "
                             f"{growth!r}")
        self.speed, self.radius, self.growth = float(speed), float(radius), float(growth)

    def local_flat_outputs(self, t: Arr) -> tuple[Arr, Arr, Arr]:
        c = self.growth
        k = np.sqrt(self.speed ** 2 - c * c)
        r = self.radius + c * t
        phi = (k / c) * np.log(r / self.radius)
        radial = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        tangential = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
        p = r[..., None] * radial
        dp = c * radial + k * tangential
        ddp = (k / r)[..., None] * (c * tangential - k * radial)
        return p, dp, ddp
