"""The posture laws against their theory (docs/math.md, posture regulation):
Lyapunov functions that never increase, convergence from every quadrant, the
singularity guard, and the tracking laws' failure on the posture task."""

import numpy as np
import pytest

from wmr_gym.controllers import (
    BASELINES,
    CartesianRegulator,
    MoveToPoseController,
    NonlinearController,
    PolarRegulator,
)
from wmr_gym.envs.posture import UnicyclePostureVectorEnv
from wmr_gym.robot.kinematics import wrap_angle
from wmr_gym.tasks.posture import polar_coordinates, relative_pose

N = 16
ANGLES = np.linspace(-np.pi, np.pi, N, endpoint=False) + 0.1
#: Starts 1.5 m from the goal (0, 0, 0) in every direction, headings -3 .. 3 rad:
#: goals ahead, to the side and behind the robot.
RING = np.stack([1.5 * np.cos(ANGLES), 1.5 * np.sin(ANGLES), np.linspace(-3, 3, N)], -1)
#: Pure rotations in place, both ways, up to nearly a half turn.
ROTATIONS = np.array([[0, 0, t] for t in (0.3, -0.3, 1.5, -1.5, 2.8, -2.8, 3.1, -3.1)])


def rollout(make_law, starts, dt=0.05, duration=20.0, conditions="ideal", **env_kwargs):
    """True errors ``(T + 1, n, 3)``, alive masks ``(T + 1, n)``, success ``(n,)``,
    commands ``(T, n, 2)`` of a law from ``starts`` to the goal (0, 0, 0)."""
    n = len(starts)
    env = UnicyclePostureVectorEnv(n, conditions=conditions, dt=dt, duration=duration,
                                   autoreset_mode="same_step", **env_kwargs)
    law = make_law(env)
    obs, info = env.reset(seed=0, options={"initial_pose": starts, "goal_pose": (0, 0, 0)})
    errors, alive, cmds = [info["error"].copy()], [np.ones(n, bool)], []
    live, success = np.ones(n, bool), np.zeros(n, bool)
    for _ in range(env.sim.n_steps):
        action, _ = law.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        done = term | trunc
        # a finished row's info is in final_info (same-step autoreset)
        err = np.where(done[:, None], info.get("final_info", info)["error"], info["error"])
        success |= live & info.get("final_info", info).get("is_success", False) & done
        cmds.append(info.get("final_info", info)["command"].copy())
        errors.append(err.copy())
        alive.append(live.copy())
        live &= ~done
        if not live.any():
            break
    return np.array(errors), np.array(alive), success, np.array(cmds)


def test_polar_law_lyapunov_function_never_increases():
    # V = (rho^2 + gamma^2 + k3 delta^2) / 2, dV/dt = -k1 rho^2 cos^2 gamma - k2 gamma^2
    errors, alive, _, _ = rollout(lambda e: PolarRegulator.for_env(e, rho_min=1e-6), RING,
                                  dt=0.01, duration=12.0)
    p = polar_coordinates(errors)
    v = 0.5 * (p[..., 0] ** 2 + p[..., 1] ** 2 + 2.0 * p[..., 2] ** 2)
    steps = alive[1:] & (p[:-1, :, 0] > 1e-6)
    assert steps.sum() > 5000
    assert np.all(np.diff(v, axis=0)[steps] <= 1e-12)
    last = alive.shape[0] - 1 - np.argmax(alive[::-1], axis=0)  # each row's last step
    assert v[0].min() > 0.5 and np.all(v[last, np.arange(N)] < 0.1 * v[0])


@pytest.mark.parametrize("dt", [0.01, 0.002])
def test_cartesian_law_distance_never_increases(dt):
    # V = rho^2 / 2 with dV/dt = -k1 e1^2: rho is monotone in continuous time. The
    # command is held for a period while gamma turns by omega t, so one period can add
    # at most max_c k1 rho (omega dt^2 c / 2 - c^2 dt) = k1 rho omega^2 dt^3 / 16.
    for both in (False, True):
        errors, alive, _, cmds = rollout(lambda e, b=both: CartesianRegulator.for_env(
            e, both_directions=b, rho_min=1e-6), RING, dt=dt, duration=12.0)
        rho = np.hypot(errors[..., 0], errors[..., 1])
        steps = alive[1:]
        bound = 1.0 * rho[:-1] * cmds[..., 1] ** 2 * dt**3 / 16
        assert np.all((np.diff(rho, axis=0) - 1.01 * bound - 1e-12)[steps] <= 0)
        assert np.all(rho[-1] < 0.01 * rho[0])  # the position converges; the heading is free


@pytest.mark.parametrize("make", [
    lambda e: PolarRegulator.for_env(e, rho_min=1e-6),
    lambda e: PolarRegulator.for_env(e, both_directions=True, rho_min=1e-6),
    lambda e: MoveToPoseController.for_env(e, rho_min=1e-6),
], ids=["polar", "polar_2dir", "move_to_pose"])
def test_full_posture_laws_converge_from_every_quadrant_and_in_rotation(make):
    _, _, success, _ = rollout(make, np.concatenate([RING, ROTATIONS]), duration=30.0)
    assert success.all()


def test_tracking_laws_do_not_solve_the_posture_task():
    # v_d = omega_d = 0: the nonlinear law's k1 = k3 = 2 zeta sqrt(omega_d^2 + b v_d^2) vanish
    errors, alive, success, cmds = rollout(NonlinearController.for_env, RING, duration=5.0)
    assert not success.any() and np.all(cmds == 0.0)
    np.testing.assert_allclose(errors[-1], errors[0])
    for name in ("linearized", "point_b", "kanayama", "feedforward"):
        _, _, success, _ = rollout(BASELINES[name].for_env, RING)
        assert success.mean() <= 0.25, name


def test_singularity_guard_turns_in_place():
    env = UnicyclePostureVectorEnv(1, conditions="ideal")
    obs, _ = env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (0, 0, 1.0)})
    for cls in (PolarRegulator, MoveToPoseController):
        v, w = cls.for_env(env, k_turn=1.5).command(obs)[0]
        assert v == 0.0 and w == pytest.approx(1.5)
    assert np.all(CartesianRegulator.for_env(env).command(obs) == 0.0)  # heading free


def test_polar_law_is_finite_at_zero_bearing():
    # sin(gamma) cos(gamma) / gamma -> 1 as gamma -> 0: omega = k1 k3 delta
    env = UnicyclePostureVectorEnv(1, conditions="ideal")
    obs, _ = env.reset(seed=0, options={"initial_pose": (0, 0, 0), "goal_pose": (1.0, 0, 0.4)})
    law = PolarRegulator.for_env(env, k1=0.7, k2=3.0, k3=2.0)
    v, w = law.command(obs)[0]
    delta = wrap_angle(0.0 - 0.4)
    assert v == pytest.approx(0.7) and w == pytest.approx(0.7 * 2.0 * delta, rel=1e-6)


@pytest.mark.parametrize("cls", [CartesianRegulator, PolarRegulator])
def test_two_direction_variants_back_straight_to_a_goal_behind(cls):
    start = np.array([[1.0, 0.0, 0.0]])  # the goal (0, 0, 0) is 1 m straight behind
    errors, alive, _, cmds = rollout(lambda e: cls.for_env(e, both_directions=True,
                                                            rho_min=1e-6), start, duration=8.0)
    # float32 observations: gamma is pi to 1e-7
    assert np.all(cmds[:, 0, 0] <= 0) and np.allclose(cmds[:, 0, 1], 0.0, atol=1e-5)
    assert np.hypot(*errors[-1, 0, :2]) < 0.02
    # the one-direction law turns round instead: it needs omega
    _, _, _, cmds = rollout(lambda e: cls.for_env(e, rho_min=1e-6), start, duration=8.0)
    assert np.abs(cmds[:, 0, 1]).max() > 0.5


def test_move_to_pose_reverses_for_goals_behind():
    env = UnicyclePostureVectorEnv(2, conditions="ideal")
    obs, _ = env.reset(seed=0, options={"initial_pose": [(1, 0, 0), (-1, 0, 0)],
                                        "goal_pose": (0, 0, 0)})
    cmd = MoveToPoseController.for_env(env).command(obs)
    assert cmd[0, 0] < 0 < cmd[1, 0]  # behind: backwards; ahead: forwards
    np.testing.assert_allclose(np.abs(cmd[:, 0]), 9.0)  # v = k_rho rho


def test_laws_need_the_posture_observation():
    from wmr_gym import UnicycleTrackingEnv

    with pytest.raises(ValueError, match="posture observation"):
        PolarRegulator.for_env(UnicycleTrackingEnv())
    with pytest.raises(ValueError, match="k_alpha"):
        MoveToPoseController.for_env(UnicyclePostureVectorEnv(1), k_rho=5.0, k_alpha=4.0)
    with pytest.raises(ValueError, match="PolarRegulator.k3"):
        PolarRegulator.for_env(UnicyclePostureVectorEnv(1), k3=0.0)


def test_relative_pose_is_the_goal_error():
    start, goal = np.array([0.3, -0.2, 0.7]), np.array([1.0, 0.5, -2.0])
    rel = relative_pose(start, goal)
    env = UnicyclePostureVectorEnv(1, conditions="ideal")
    _, info = env.reset(seed=0, options={"initial_pose": start, "goal_pose": goal})
    np.testing.assert_allclose(info["error"][0, :2], rel[:2], atol=1e-12)
    assert info["error"][0, 2] == pytest.approx(float(wrap_angle(rel[2])))
