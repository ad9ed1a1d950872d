"""The step kernel's vectorized passes against closed forms and the scalar functions."""

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.core.trig import SMALL_ANGLE, TINY_ANGLE, sinc_cos_poly_scalar, sinc_cos_scalar
from wmr_gym.sim import kernel as _kernel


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
    kernel = _kernel.step_kernel(sim.emitter, sim.stage)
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


def _plain_period(sim, i, a):
    """One control period of row ``i`` by the plain scalar functions, row by row, in
    the kernel's order: action map, saturation, delay, then per substep the lag and
    acceleration limits, slip, process noise and the exact step. Returns the pose,
    the heading's (cos, sin) and the executed and applied velocities."""
    from wmr_gym.robot.actions import action_to_command_scalar
    from wmr_gym.robot.kinematics import saturation_factor_scalar, unicycle_step_cs_scalar
    from wmr_gym.robot.noise import NOISE_CHANNELS, normal_scalar
    from wmr_gym.sim.state import P

    par = sim.params
    vd, wd = sim.reference_rows(np.array([i]))[0, 3:5]
    vmax, wmax = par[P.v_max], par[P.omega_max]
    v, w = action_to_command_scalar(float(a[0]), float(a[1]), vd, wd, vmax, wmax,
                                    par[P.residual] > 0, par[P.residual_scale])
    f = saturation_factor_scalar(v, w, vmax, wmax, par[P.rim_speed_max], par[P.track_width])
    v, w = v * f, w * f
    uv, uw = (sim.delay[i, 0] if sim.delay.shape[1] else (v, w))
    key, k = sim.keys[i], int(sim.k[i])
    nv = nw = 0.0
    if par[P.noise_v] > 0 or par[P.noise_omega] > 0:
        nv = par[P.noise_v] * normal_scalar(key, k, NOISE_CHANNELS.index("v"))
        nw = par[P.noise_omega] * normal_scalar(key, k, NOISE_CHANNELS.index("omega"))
    (x, y, th), (c, s), (lv, lw) = sim.pose[i], sim.heading[i], sim.vel[i]
    n_sub = int(par[P.substeps])
    h = par[P.dt] / n_sub
    for _ in range(n_sub):
        lv += min(par[P.dv_max], max(-par[P.dv_max], par[P.lag_alpha] * (uv - lv)))
        lw += min(par[P.dw_max], max(-par[P.dw_max], par[P.lag_alpha] * (uw - lw)))
        ev, ew = lv * sim.slip[i, 0] + nv, lw * sim.slip[i, 1] + nw
        x, y, c, s = unicycle_step_cs_scalar(x, y, c, s, ev, ew, h)
        th += ew * h
    norm = 1.5 - 0.5 * (c * c + s * s)
    return (x, y, th), (c * norm, s * norm), (ev, ew), (v, w)


@pytest.mark.parametrize("conditions, dt", [
    ("realistic", 0.05), ("harsh", 0.05), ("ideal", 0.2),
    ({"lag_tau": 0.1, "delay_steps": 3, "substeps": 4, "slip_v": 0.3, "slip_omega": 0.4,
      "process_noise_v": 0.2, "process_noise_omega": 0.5, "wheel_limits": True,
      "accel_limits": True}, 0.2),
])
@pytest.mark.parametrize("mode", ["absolute", "residual"])
def test_the_vectorized_step_is_the_plain_functions_row_by_row(conditions, dt, mode):
    """Every row of a step through the slab equals the scalar functions applied to
    that row alone, bit for bit, over 300 rows (a full block and a part of one) and
    several periods, for the serial loop and the team."""
    n = 300
    rng = np.random.default_rng(1)
    for team in (False, True):
        env = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, conditions=conditions, dt=dt,
                           action_mode=mode)
        env.reset(seed=5)
        sim = env.unwrapped.sim
        kernel = _kernel.step_kernel(sim.emitter, sim.stage)
        for _ in range(4):
            a = rng.uniform(-1.5, 1.5, (n, 2))
            expected = [_plain_period(sim, i, a[i]) for i in range(n)]
            (kernel.team if team else kernel.serial)(sim.all_rows, *sim.kernel_arguments(a))
            for name, column in (("pose", 0), ("heading", 1), ("executed", 2), ("command", 3)):
                want = np.array([row[column] for row in expected])
                np.testing.assert_array_equal(getattr(sim, name), want, f"{name}, team={team}")


@pytest.mark.parametrize("team", [False, True])
def test_rows_with_gaps_step_as_in_a_full_step_and_the_others_keep_their_state(team):
    """A streamed reference is emitted in one pass for a run of rows and row by row
    where the rows have gaps: both give the full step's numbers, bit for bit, and a
    row that is not stepped keeps its state, stream and ring (rows are independent:
    the full step's other rows change nothing)."""
    import copy

    n = 700
    env = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, observation={"preview_steps": 2})
    env.reset(seed=2)
    full = env.unwrapped.sim
    part = copy.deepcopy(full)
    rows = np.flatnonzero(np.random.default_rng(0).random(n) < 0.9)
    skipped = np.setdiff1d(np.arange(n), rows)
    kernel = _kernel.step_kernel(full.emitter, full.stage)
    run = kernel.team if team else kernel.serial
    rng = np.random.default_rng(1)
    for _ in range(5):
        a = rng.uniform(-1, 1, (n, 2))
        before = copy.deepcopy(part)
        run(full.all_rows, *full.kernel_arguments(a))
        run(rows, *part.kernel_arguments(a))
        for name in ("pose", "heading", "vel", "k", "obs", "reward", "error", "command"):
            np.testing.assert_array_equal(getattr(part, name)[rows], getattr(full, name)[rows])
        for name in ("pose", "heading", "vel", "k", "delay"):
            np.testing.assert_array_equal(getattr(part, name)[skipped],
                                          getattr(before, name)[skipped])
        np.testing.assert_array_equal(part.streams[:, skipped], before.streams[:, skipped])
        np.testing.assert_array_equal(part.ref_table[skipped], before.ref_table[skipped])
        np.testing.assert_array_equal(part.streams[:, rows], full.streams[:, rows])
