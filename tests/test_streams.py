"""Streamed random references: the env's ring of samples is the family's table."""

import numpy as np
import pytest

from wmr_gym import UnicycleTrackingEnv
from wmr_gym.references.random_smooth import STATE_SIZE, RandomSmoothFamily
from wmr_gym.robot.kinematics import tracking_error, wrap_angle


def test_env_streams_exactly_the_table_of_the_drawn_reference():
    # preview 3 samples 4 periods apart: a ring of 16 samples, wrapped many times
    env = UnicycleTrackingEnv(observation={"preview_steps": 3, "preview_stride": 4},
                              trajectory_kwargs={"reverse_prob": 0.5})
    sim, fam = env.sim, env.config.reference
    assert sim.streamed and sim.ref_table.shape == (1, 16, 7)
    rng = np.random.default_rng(0)
    env.reset(seed=5)
    episodes, steps = 1, 0
    table = fam.table(sim.ref_u[:1], sim._grid)[0]
    while steps < 900:
        obs, _, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 2).astype(np.float32))
        steps += 1
        k = int(sim.k[0])
        np.testing.assert_array_equal(info["reference_pose"], table[k, :3])
        np.testing.assert_array_equal(info["reference_velocity"], table[k, 3:5])
        ahead = table[k + 4 * np.arange(1, 4)]
        preview = tracking_error(info["measured_pose"], ahead[:, :3])
        np.testing.assert_allclose(obs[env.layout.preview].reshape(3, 3), preview, atol=2e-6)
        if term or trunc:
            env.reset()
            episodes += 1
            table = fam.table(sim.ref_u[:1], sim._grid)[0]
    assert episodes >= 3  # the streams restart at resets
    # the ring's extra columns are the heading's cosine and sine; the path is the table's
    ring = sim.ref_table[0]
    np.testing.assert_allclose(ring[:, 5], np.cos(ring[:, 2]), atol=1e-14)
    np.testing.assert_allclose(ring[:, 6], np.sin(ring[:, 2]), atol=1e-14)
    np.testing.assert_array_equal(sim.reference_path(0), table[: sim.n_steps + 1, :2])


def test_stream_heading_is_the_velocity_direction_unwrapped():
    fam = RandomSmoothFamily(reverse_prob=0.5)
    u = np.random.default_rng(3).random((20, fam.n_uniforms))
    grid = 0.05 * np.arange(2000)
    tab = fam.table(u, grid)
    ref = fam.from_uniforms(u)
    _, dp, _ = ref.flat_outputs(grid)
    sign = np.where(ref.reverse, -1.0, 1.0)[:, None]
    direction = np.arctan2(sign * dp[..., 1], sign * dp[..., 0])
    np.testing.assert_allclose(wrap_angle(tab[..., 2] - direction), 0.0, atol=1e-12)
    assert ref.reverse.any() and not ref.reverse.all()
    assert np.abs(np.diff(tab[..., 2], axis=-1)).max() < 0.2  # continuous, no 2 pi jumps
    np.testing.assert_allclose(tab[..., 3], sign * np.hypot(dp[..., 0], dp[..., 1]),
                               rtol=1e-14)


def test_start_streams_checks_the_ring():
    fam = RandomSmoothFamily()
    u = np.random.default_rng(0).random((2, fam.n_uniforms))
    grid = 0.05 * np.arange(50)
    state = np.zeros((STATE_SIZE, 2))
    with pytest.raises(ValueError, match="power of two"):
        fam.start_streams(u, grid, 3, state, np.zeros((2, 3, 7)), np.arange(2))
    with pytest.raises(ValueError, match="n_samples"):
        fam.start_streams(u, grid, 51, state, np.zeros((2, 4, 7)), np.arange(2))


def test_the_block_emitter_is_the_sample_emitter_bit_for_bit():
    """emit_rows over a run of streams gives emit_sample's numbers row by row, bit for
    bit, also for rows that must not advance (go = 0), turns beyond the series'
    range and stops (both evaluated again with libm)."""
    from wmr_gym.references import random_smooth as rr
    from wmr_gym.references.base import EMIT_GO, EMIT_SAMPLE, EMIT_TIME
    from wmr_gym.sim import kernel as _kernel

    fam = RandomSmoothFamily(reverse_prob=0.5)
    n, i0, m = 300, 17, 256
    rng = np.random.default_rng(4)
    grid = 0.05 * np.arange(400)
    state = np.zeros((STATE_SIZE, n))
    fam.start_streams(rng.random((n, fam.n_uniforms)), grid, 40, state, np.zeros((n, 64, 7)),
                      np.arange(n))
    rows = np.arange(i0, i0 + m)
    state[rr._DXP, rows[::7]] *= -1.0  # the last velocity reversed: a turn near pi
    stopped = rows[3::11]
    state[[rr._V, *range(rr._AW, rr._AW + rr._M)], stopped[:, None]] = 0.0  # at rest
    w = np.zeros((_kernel.SLAB_COLUMNS, 256))
    w[EMIT_TIME, :m] = grid[40] + 0.01 * np.arange(m)
    w[EMIT_GO, :m] = rng.random(m) < 0.8
    want_state, want = state.copy(), np.zeros((n, 1, 7))
    for j, i in enumerate(rows):
        if w[EMIT_GO, j] > 0:
            rr.emit_sample.py_func(want_state, i, w[EMIT_TIME, j], want, i, 0, False)
    rr.emit_rows(state, i0, m, w)
    np.testing.assert_array_equal(state, want_state)
    go = w[EMIT_GO, :m] > 0
    np.testing.assert_array_equal(w[EMIT_SAMPLE:EMIT_SAMPLE + 7, :m][:, go].T, want[rows[go], 0])
    assert go[::7].sum() > 5 and go[3::11].sum() > 5  # both rare kinds were emitted
