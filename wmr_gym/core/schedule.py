"""Choosing how the step kernel runs: serial or on numba's thread team.

numba's parallel loops give each thread a static share of the rows and join
at a barrier. On a quiet machine that is the fastest way to step thousands of
rows; but when another process occupies a core (a learner, another env, a
second training seed), the thread that shares that core is descheduled for
milliseconds and every step waits for it: on this project's 2-core machine a
0.3 ms step then took several milliseconds, and the serial loop was 2 to 5
times faster. :class:`FastestOf` times the two ways as they run and keeps the
faster one, probing the other now and then, so the env follows the machine's
load without a setting.

:func:`set_threads` sets the team's size (``1``: always serial), and
:func:`threads` reports it: by default numba's, at most the cores that this
process may use (``os.sched_getaffinity``: a container's or ``taskset``'s
limit).
"""

from __future__ import annotations

import collections
import math
import os
import statistics
import time
from typing import Any

import numba

__all__ = ["FastestOf", "threads", "set_threads", "usable_cores", "limit_to_usable_cores"]

#: A call counts at most this many times the choice's average in that average.
_CLIP = 4.0


def usable_cores() -> int:
    """Cores this process may run on (its affinity mask where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def threads() -> int:
    """Threads of the step kernel's team (``1``: it runs serially)."""
    return numba.get_num_threads()


def set_threads(n: int | None = None) -> int:
    """Set the threads of the step kernel's team; returns the number in use.

    Parameters
    ----------
    n : int, optional
        ``1`` runs every step serially on the calling thread (what one process
        per core wants, e.g. parallel training seeds); ``None`` restores the
        default: numba's thread count, at most :func:`usable_cores`.

    Raises
    ------
    ValueError
        If ``n`` is not an integer in ``[1, numba.config.NUMBA_NUM_THREADS]``.
    """
    top = numba.config.NUMBA_NUM_THREADS
    if n is None:
        n = min(top, usable_cores())
    elif isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= top:
        raise ValueError(f"threads: must be an integer in [1, {top}] (NUMBA_NUM_THREADS) or "
                         f"None, got {n!r}")
    numba.set_num_threads(n)
    return n


class FastestOf:
    """Call whichever of several equivalent functions has been fastest lately.

    The current choice's estimate is an exponential average of its call
    times, each clipped at ``4`` times the estimate, so that one stall (a
    thread descheduled once, on an otherwise quiet machine) moves it by less
    than the margin. Every other function is *probed* now and then: ``probe_calls``
    consecutive calls (after one uncounted call that pays for waking threads
    or loading code), whose mean is its estimate (the mean, not the median:
    under contention the thread team is fast on most calls and stalls for
    milliseconds on a few, and those few are its cost). A probe stops early
    once its calls so far add up to more than a probe's worth of the choice's
    time over the margin: it can no longer win, and a stalling team is then
    paid for on two calls instead of six. A probe that confirms the
    choice doubles the wait until the next (from ``first_probe`` up to
    ``last_probe`` calls); one that changes it starts again from
    ``first_probe``. When the choice's own average rises ``margin`` times
    above another's estimate (a process has taken a core, say), the choice
    changes at once; so it does when its last ``window`` calls add up to
    more than ``window`` calls of the other at the margin (stalls that
    recur, each of which the clipped average forgives). The margin keeps
    ordinary jitter from switching back and forth (contention makes the
    thread team several times slower, not a few percent).

    Parameters
    ----------
    candidates : sequence of callables
        Functions that do the same work.
    first_probe, last_probe : int
        Shortest and longest wait between probes [calls].
    probe_calls : int
        Calls counted in one probe.
    smoothing : float
        Weight of the newest time in the choice's average, in (0, 1].
    margin : float
        How many times slower the choice must be before another replaces it.
    window : int
        The choice's last calls whose sum is judged as well [calls].
    clock : callable
        Time source [s] (``time.perf_counter``; tests pass their own).
    """

    def __init__(self, candidates: Any, first_probe: int = 32, last_probe: int = 2048,
                 probe_calls: int = 5, smoothing: float = 0.25, margin: float = 1.25,
                 window: int = 64, clock: Any = time.perf_counter) -> None:
        self.candidates = tuple(candidates)
        self.first_probe, self.last_probe = first_probe, last_probe
        self.probe_calls = probe_calls
        self.smoothing = smoothing
        self.margin = margin
        self.window = window
        self.clock = clock
        self._recent: collections.deque[float] = collections.deque(maxlen=window)
        self._rival = math.inf  # margin times the best estimate of the others (_decide)
        self.estimates = [math.nan] * len(self.candidates)
        self.best = 0
        self.calls = 0
        self.probes = 0
        self.interval = first_probe
        self.next_probe = 0  # probe everything at the start
        self._queue: list[int] = []  # candidates still to probe in this round
        self._samples: list[float] = []

    def _start_round(self) -> None:
        unknown = [j for j, e in enumerate(self.estimates) if math.isnan(e)]
        self._queue = unknown or [j for j in range(len(self.candidates)) if j != self.best]
        self._samples = []

    def __call__(self, *args: Any) -> Any:
        self.calls += 1
        if not self._queue and self.calls >= self.next_probe:
            self._start_round()
        pick = self._queue[0] if self._queue else self.best
        t0 = self.clock()
        result = self.candidates[pick](*args)
        elapsed = self.clock() - t0
        if self._queue:
            self._samples.append(elapsed)
            counted = self._samples[1:]  # the first sample is not counted
            # a probe ends early once the sum shows that its mean cannot win by the margin
            lost = (bool(counted) and pick != self.best and self.margin * sum(counted)
                    >= self.probe_calls * self.estimates[self.best])
            if len(counted) >= self.probe_calls or lost:
                self.estimates[pick] = statistics.fmean(counted)
                self._queue.pop(0)
                self._samples = []
                self.probes += 1
                if not self._queue:
                    self._decide()
            return result
        old = self.estimates[pick]
        self.estimates[pick] = old + self.smoothing * (min(elapsed, _CLIP * old) - old)
        recent = self._recent
        recent.append(elapsed)
        total = sum(recent)  # 64 floats: a fraction of a microsecond against a kernel call
        other = self._rival
        if other < self.estimates[pick] or total > other * self.window:  # slower
            # either test: the estimate, raised to at least the recent mean, exceeds the
            # other's at the margin, so _decide switches
            self.estimates[pick] = max(self.estimates[pick], total / len(recent))
            self._decide()
        return result

    def _decide(self) -> None:
        best = min(range(len(self.estimates)), key=self.estimates.__getitem__)
        if self.margin * self.estimates[best] >= self.estimates[self.best]:
            best = self.best  # not faster by the margin: keep the choice
        self.interval = (self.first_probe if best != self.best
                         else min(2 * self.interval, self.last_probe))
        self.next_probe = self.calls + self.interval
        if best != self.best:
            self._recent.clear()  # the new choice's own calls from now on
        self.best = best
        self._rival = self.margin * min((e for j, e in enumerate(self.estimates) if j != best),
                                        default=math.inf)


def limit_to_usable_cores() -> None:
    """Keep numba's team within :func:`usable_cores` (called on import)."""
    if numba.config.NUMBA_NUM_THREADS > usable_cores():
        numba.set_num_threads(usable_cores())
