"""How the step kernel runs: the choice between the serial loop and numba's
thread team follows measured times, and both give the same numbers."""

import copy

import gymnasium as gym
import numba
import numpy as np
import pytest

import wmr_gym
from wmr_gym.core.schedule import FastestOf, set_threads, threads, usable_cores
from wmr_gym.sim import kernel as _kernel


class FakeClock:
    """Each candidate advances the clock by its current cost."""

    def __init__(self, **costs):
        self.now, self.costs = 0.0, dict(costs)

    def __call__(self):
        return self.now

    def candidate(self, name):
        def run():
            self.now += self.costs[name]
            return name
        return run


def test_keeps_the_faster_and_probes_rarely_when_steady():
    clock = FakeClock(team=1.0, serial=2.0)
    choice = FastestOf((clock.candidate("team"), clock.candidate("serial")), clock=clock)
    picks = [choice() for _ in range(10_000)]
    assert picks[-1] == "team" and choice.best == 0
    # a probe is 1 + probe_calls calls; the waits double up to last_probe
    assert picks.count("serial") <= 12 * (1 + choice.probe_calls)
    assert choice.interval == choice.last_probe


def test_switches_when_the_choice_slows_and_back_when_it_recovers():
    clock = FakeClock(team=1.0, serial=2.0)
    choice = FastestOf((clock.candidate("team"), clock.candidate("serial")), clock=clock)
    for _ in range(5000):
        choice()
    clock.costs["team"] = 8.0  # another process takes a core
    picks = [choice() for _ in range(20)]
    assert picks.count("team") <= 5 and picks[-1] == "serial"
    clock.costs["team"] = 1.0  # it leaves
    picks = [choice() for _ in range(200)]
    assert picks[-1] == "team"


def test_a_team_that_stalls_on_a_few_calls_is_judged_by_its_mean():
    """Under contention the team is fast on most calls and waits milliseconds for a
    descheduled thread on some: a median of the probe would call it fast."""
    clock = FakeClock(serial=2.0)
    calls = [0]

    def team():
        calls[0] += 1
        clock.now += 20.0 if calls[0] % 4 == 0 else 1.0  # mean 5.75, median 1

    choice = FastestOf((team, clock.candidate("serial")), clock=clock)
    picks = [choice() for _ in range(3000)]
    assert picks[-1] == "serial" and choice.best == 1
    assert picks.count(None) <= 12 * (1 + choice.probe_calls)  # team probes stay rare


def test_one_stall_of_the_choice_does_not_switch_but_recurring_stalls_do():
    """A thread descheduled once on a quiet machine stalls one call by some
    milliseconds; another process on a core stalls one call in a few."""
    clock = FakeClock(serial=2.0)
    stall = [0]

    def team():
        clock.now += 40.0 if stall[0] else 1.0  # a stall costs 20 serial calls
        stall[0] = max(0, stall[0] - 1)

    choice = FastestOf((team, clock.candidate("serial")), clock=clock)
    for _ in range(3000):
        choice()
    assert choice.best == 0
    interval = choice.interval
    stall[0] = 1  # once
    picks = [choice() for _ in range(200)]
    assert choice.best == 0 and picks.count("serial") == 0 and choice.interval == interval
    calls = [0]

    def contended():
        calls[0] += 1
        clock.now += 40.0 if calls[0] % 4 == 0 else 1.0  # mean 10.75: five times serial

    choice.candidates = (contended, choice.candidates[1])
    picks = [choice() for _ in range(choice.window)]
    assert choice.best == 1 and picks[-1] == "serial"
    assert picks.count(None) <= 16  # switched after a few stalls, not a probe later


def test_a_probe_that_cannot_win_ends_after_its_first_counted_call():
    clock = FakeClock(team=1.0, serial=10.0)  # the serial loop is the slow one here
    choice = FastestOf((clock.candidate("team"), clock.candidate("serial")), clock=clock)
    for _ in range(200):
        choice()
    assert choice.best == 0
    calls, probes = choice.calls, choice.probes
    picks = [choice() for _ in range(5000)]
    serial_calls, new_probes = picks.count("serial"), choice.probes - probes
    assert new_probes >= 3 and serial_calls == 2 * new_probes  # uncounted + one counted
    assert choice.calls == calls + 5000


def test_the_first_call_of_each_is_not_counted():
    clock = FakeClock(team=1.0, serial=2.0)
    first = [True]

    def team():
        clock.now += 1000.0 if first[0] else 1.0  # loading code, starting threads
        first[0] = False

    choice = FastestOf((team, clock.candidate("serial")), clock=clock)
    for _ in range(100):
        choice()
    assert choice.best == 0 and choice.estimates[0] == 1.0


def test_team_and_serial_steps_are_identical_and_the_env_uses_both():
    n = _kernel.PARALLEL_MIN_ROWS + 40
    venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, conditions="harsh",
                        observation={"preview_steps": 2, "previous_action": True})
    venv.reset(seed=2)
    sim = venv.unwrapped.sim
    twin = copy.deepcopy(sim)
    kernel = _kernel.step_kernel(sim.emitter, sim.stage)
    acts = np.random.default_rng(0).uniform(-1, 1, (30, n, 2))
    for a in acts:
        kernel.team(sim.all_rows, *sim.kernel_arguments(a))
        kernel.serial(twin.all_rows, *twin.kernel_arguments(a))
    for x, y in zip(sim._st + sim._out, twin._st + twin._out, strict=True):
        np.testing.assert_array_equal(x, y)
    kernel.choice.calls = 0
    for a in acts:
        venv.step(a.astype(np.float32))
    assert kernel.choice.probes >= 1  # both ways ran inside the env


def test_set_threads_validates_and_one_thread_runs_serially():
    top = numba.config.NUMBA_NUM_THREADS
    for bad in (0, top + 1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads"):
            set_threads(bad)
    try:
        assert set_threads(1) == 1 and threads() == 1
        venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=_kernel.PARALLEL_MIN_ROWS)
        venv.reset(seed=0)
        kernel = _kernel.step_kernel(venv.unwrapped.sim.emitter, venv.unwrapped.sim.stage)
        calls = kernel.choice.calls
        venv.step(np.zeros((_kernel.PARALLEL_MIN_ROWS, 2)))
        assert kernel.choice.calls == calls  # no choice to make
    finally:
        set_threads(None)
    assert threads() == min(top, usable_cores())


def test_jitter_within_the_margin_does_not_switch():
    clock = FakeClock(team=1.0, serial=1.1)
    choice = FastestOf((clock.candidate("team"), clock.candidate("serial")), clock=clock)
    for k in range(3000):
        clock.costs["team"] = 1.2 if k % 2 else 0.9  # noisy, but not slower than serial * margin
        choice()
    assert choice.best == 0 and choice.interval == choice.last_probe
