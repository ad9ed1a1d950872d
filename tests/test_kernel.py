"""The step kernel's vectorized passes against closed forms and the scalar functions."""

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym import _kernel
from wmr_gym._trig import SMALL_ANGLE, TINY_ANGLE, sinc_cos_poly_scalar, sinc_cos_scalar


@pytest.mark.parametrize("a", [0.0, 1e-9, -0.05, TINY_ANGLE, -0.17, SMALL_ANGLE])
def test_polynomials_are_the_scalar_sine_in_their_range(a):
    assert sinc_cos_poly_scalar(a) == sinc_cos_scalar(a)  # bit for bit
    sinc, cos = sinc_cos_scalar(a)
    assert cos == pytest.approx(np.cos(a), abs=1e-16)
    assert sinc * a == pytest.approx(np.sin(a), abs=1e-16)


@pytest.mark.parametrize("team", [False, True])
def test_one_block_with_small_and_large_turns_lands_on_the_closed_form_arcs(team):
    """At dt = 0.2 s the half turn omega dt / 2 of fast rows exceeds the polynomials'
    range (0.25 rad): the kernel steps those rows again with libm, the others stay
    on the vectorized pass; every row must land on its exact arc."""
    n = 600
    env = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, conditions="ideal", trajectory="circle",
                       dt=0.2)
    _, info = env.reset(seed=0)
    sim = env.unwrapped.sim
    start = info["pose"].copy()
    a = np.stack([np.linspace(-1.0, 1.0, n), np.linspace(1.0, -1.0, n)], axis=1)
    half = 0.5 * a[:, 1] * sim.config.robot.omega_max * 0.2
    assert (np.abs(half) > SMALL_ANGLE).sum() > 100 and (np.abs(half) <= TINY_ANGLE).sum() > 50
    kernel = _kernel.step_kernel(sim.emitter)
    (kernel.team if team else kernel.serial)(sim.all_rows, *sim.kernel_arguments(a))
    v, w = sim.command[:, 0], sim.command[:, 1]
    np.testing.assert_allclose(v, a[:, 0] * sim.config.robot.v_max, rtol=1e-15)
    theta = start[:, 2] + w * 0.2
    x = start[:, 0] + v / w * (np.sin(theta) - np.sin(start[:, 2]))
    y = start[:, 1] - v / w * (np.cos(theta) - np.cos(start[:, 2]))
    np.testing.assert_allclose(sim.pose, np.stack([x, y, theta], axis=1), atol=1e-12)
    np.testing.assert_allclose(np.hypot(*sim.heading.T), 1.0, atol=1e-15)


def test_a_single_env_owns_one_slab_and_a_batch_one_per_thread_at_most():
    import numba

    top = numba.config.NUMBA_NUM_THREADS
    assert _kernel.work_slabs(1).shape == (1, _kernel.SLAB_COLUMNS, 256)
    assert _kernel.work_slabs(257).shape[0] == min(top, 2)
    assert _kernel.work_slabs(1 << 20).shape[0] == top
