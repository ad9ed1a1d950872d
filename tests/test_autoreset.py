"""The compiled autoreset (``TrackingSimulator.reset_where``) against the Python reset."""

import copy
import pickle

import numpy as np
import pytest

from wmr_gym import UnicycleTrackingVectorEnv
from wmr_gym.envs.posture import UnicyclePostureVectorEnv
from wmr_gym.sim.simulator import COMPILED_RESET_ROWS


def _snapshot(env):
    sim = env.sim
    arrays = [*sim._st, *sim._out, sim.streams, sim.ref_table, sim.ref_u]
    states = [pickle.dumps(g.bit_generator.state) for g in env._bank.generators]
    return [a.copy() for a in arrays], states


def _assert_same(a, b):
    for x, y in zip(a[0], b[0], strict=True):
        np.testing.assert_array_equal(x, y)
    assert a[1] == b[1]  # every generator drew the same numbers


# case: (env class, options, whether reset_where is one compiled call)
_CASES = {
    "default (streamed)": (UnicycleTrackingVectorEnv, {}, True),
    "harsh, preview": (UnicycleTrackingVectorEnv, {"conditions": "harsh", "observation": {
        "preview_steps": 3, "preview_stride": 2, "previous_action": True}}, True),
    "fixed circle": (UnicycleTrackingVectorEnv, {"trajectory": "circle"}, True),
    "tables (Python)": (UnicycleTrackingVectorEnv, {"trajectory": "circle_tables"}, False),
    "posture (Python)": (UnicyclePostureVectorEnv, {}, False),
}


@pytest.mark.parametrize("case", list(_CASES))
def test_reset_where_is_the_python_reset_bit_for_bit(case, circle_tables):
    cls, opts, compiled = _CASES[case]
    if opts.get("trajectory") == "circle_tables":
        opts = {"trajectory": circle_tables(3.0)}
    n = 40
    ours, ref = cls(n, **opts), cls(n, **opts)
    for env in (ours, ref):
        env.reset(seed=5)
    python_resets = []
    python_reset = ours.sim.reset
    ours.sim.reset = lambda rows, rngs: (python_resets.append(len(rows)),
                                         python_reset(rows, rngs))
    rng = np.random.default_rng(0)
    for step in range(6):  # a few rows, none, all of them
        done = rng.random(n) < 0.3 if step < 4 else np.full(n, step == 5)
        ours.sim.reset_where(done, ours._bank)
        rows = np.flatnonzero(done)
        if rows.size:
            ref.sim.reset(rows, ref._bank)
        _assert_same(_snapshot(ours), _snapshot(ref))
        assert (python_resets == []) == compiled or not rows.size
        python_resets.clear()
        actions = rng.uniform(-1, 1, (n, 2))
        for env in (ours, ref):
            env.sim.step(actions)
        _assert_same(_snapshot(ours), _snapshot(ref))


def test_many_rows_and_other_generators_take_the_python_reset():
    n = COMPILED_RESET_ROWS + 8
    ours, ref = UnicycleTrackingVectorEnv(n), UnicycleTrackingVectorEnv(n)
    for env in (ours, ref):
        env.reset(seed=1)
    done = np.ones(n, dtype=bool)  # more rows than the compiled call starts
    ours.sim.reset_where(done, ours._bank)
    ref.sim.reset(np.arange(n), ref._bank)
    _assert_same(_snapshot(ours), _snapshot(ref))

    small = [UnicycleTrackingVectorEnv(6) for _ in range(2)]
    from wmr_gym.core.rng import GeneratorBank

    for env in small:
        env.reset(seed=2)
        env._bank = GeneratorBank([np.random.Generator(np.random.MT19937(i)) for i in range(6)])
    assert small[0]._bank.addresses is None
    done = np.array([1, 0, 1, 0, 0, 1], dtype=bool)
    small[0].sim.reset_where(done, small[0]._bank)
    small[1].sim.reset(np.flatnonzero(done), small[1]._bank)
    _assert_same(_snapshot(small[0]), _snapshot(small[1]))


@pytest.mark.parametrize("bad", [np.ones(5, dtype=bool), np.ones(6, dtype=np.int8),
                                 [True] * 6, np.ones((6, 1), dtype=bool)])
def test_reset_where_refuses_masks_of_other_rows_and_changes_nothing(bad):
    env = UnicycleTrackingVectorEnv(6)
    env.reset(seed=3)
    before = _snapshot(env)
    with pytest.raises(ValueError, match="reset_where: done"):
        env.sim.reset_where(bad, env._bank)
    with pytest.raises(ValueError, match="reset_where: rngs"):
        env.sim.reset_where(np.ones(6, dtype=bool), copy.copy(env._bank.generators))
    _assert_same(_snapshot(env), before)
