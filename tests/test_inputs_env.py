"""Bad inputs of the envs, their options and the reference tools: a right answer
or a one-line refusal naming the argument, and the env's life cycle (reset,
step, render, close) as Gymnasium's wrappers enforce it."""

import gymnasium as gym
import numpy as np
import pytest

from wmr_gym.envs.env import UnicycleTrackingEnv
from wmr_gym.envs.posture import UnicyclePostureEnv, UnicyclePostureVectorEnv
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv
from wmr_gym.references.families import make_reference
from wmr_gym.references.feasibility import check_feasibility
from wmr_gym.robot.profiles import PIONEER_3DX, get_robot

ENVS = [UnicycleTrackingEnv, UnicyclePostureEnv]
VECTOR_ENVS = [UnicycleTrackingVectorEnv, UnicyclePostureVectorEnv]


KW = "trajectory_kwargs"


@pytest.mark.parametrize("kwargs, given, match", [
    ({KW: "fast"}, "trajectory_kwargs='fast'", "env.trajectory_kwargs: must be a dict"),
    ({KW: [1, 2]}, "trajectory_kwargs=[1, 2]", "env.trajectory_kwargs: must be a dict"),
    ({KW: {1: 2}}, "trajectory_kwargs={1: 2}", "keys must be argument names"),
    ({KW: {"speed": "fast"}}, "speed='fast'", "CircleReference.speed"),
    ({KW: {"sped": 1}}, "an unknown argument", "unexpected keyword argument 'sped'"),
    ({KW: {"duration": 1e9}}, "duration=1e9", "env.trajectory: an episode of 1000000000.0 s"),
    ({"warn_infeasible": "no"}, "warn_infeasible='no'", "env.warn_infeasible: must be True or"),
])
def test_trajectory_options(refusal, kwargs, given, match):
    refusal("env options", given, lambda: UnicycleTrackingEnv(trajectory="circle", **kwargs),
            match)


def test_a_random_family_faster_than_the_robot_warns_like_a_fixed_one():
    with pytest.warns(UserWarning, match="speed_range reaches 6 m/s, above v_max 1.2"):
        UnicycleTrackingEnv(trajectory="random", trajectory_kwargs={"speed_range": (5, 6)})
    with pytest.warns(UserWarning, match="infeasible reference"):
        UnicycleTrackingEnv(trajectory="circle", trajectory_kwargs={"speed": 5})


@pytest.mark.parametrize("dt", [0, -1, float("nan"), float("inf"), "a"])
def test_feasibility_step_is_checked(refusal, dt):
    refusal("check_feasibility", f"dt={dt!r}",
            lambda: check_feasibility(make_reference("circle"), "pioneer3dx", dt=dt),
            "check_feasibility.dt: must be a positive number")


@pytest.mark.parametrize("fields, given, match", [
    ({"wheel_radius": -1}, "wheel_radius=-1", "RobotProfile.wheel_radius: must be a positive"),
    ({"name": ""}, "name=''", "RobotProfile.name: must be a non-empty string"),
    ({"bogus": 1}, "an unknown field", r"robot: unknown field\(s\) \['bogus'\]"),
    ({"accel_max": -np.inf}, "accel_max=-inf", "RobotProfile.accel_max: must be a positive"),
    ({"track_width": "a"}, "track_width='a'", "RobotProfile.track_width: must be a positive"),
    ({"wheel_radius": 0.1}, "a field short", r"robot: missing field\(s\)"),
])
def test_robot_profiles_name_the_bad_field(refusal, fields, given, match):
    refusal("robot profile", given, lambda: get_robot(fields), match)
    full = {f: getattr(PIONEER_3DX, f) for f in ("wheel_radius", "track_width",
            "wheel_speed_max", "v_max", "omega_max", "accel_max", "alpha_max")}
    if "missing" not in match:  # the same message with every other field given
        refusal("robot profile", None, lambda: get_robot({**full, **fields}), match)


@pytest.mark.parametrize("env_class", ENVS)
def test_the_life_cycle_of_an_env(refusal, env_class):
    env = env_class(render_mode="rgb_array")
    name = env_class.__name__
    refusal(name, "render() before reset()", env.render, "render: call reset",
            gym.error.ResetNeeded)
    refusal(name, "step() before reset()", lambda: env.step(np.zeros(2)), "step: call reset",
            gym.error.ResetNeeded)
    env.reset(seed=0)
    assert env.render().ndim == 3
    env.close()
    for method, call in [("step", lambda: env.step(np.zeros(2))), ("reset", env.reset),
                         ("render", env.render)]:
        refusal(name, f"{method}() after close()", call, f"{method}: the env is closed",
                gym.error.ClosedEnvironmentError)


@pytest.mark.parametrize("env_class", ENVS)
def test_no_step_after_the_episode_ended(refusal, env_class):
    env = env_class(duration=0.1) if env_class is UnicyclePostureEnv else env_class(
        trajectory="line", trajectory_kwargs={"duration": 0.1})
    env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(2))
    t = float(env.sim.time[0])
    refusal(env_class.__name__, "step() after truncation", lambda: env.step(np.zeros(2)),
            "step: the episode ended", gym.error.ResetNeeded)
    assert float(env.sim.time[0]) == t == pytest.approx(0.1)
    env.reset()
    env.step(np.zeros(2))


@pytest.mark.parametrize("env_class", VECTOR_ENVS)
def test_the_life_cycle_of_a_vector_env(refusal, env_class):
    env = env_class(3, render_mode="rgb_array")
    name = env_class.__name__
    refusal(name, "render() before reset()", env.render, "render: call reset",
            gym.error.ResetNeeded)
    env.reset(seed=np.arange(3))  # numpy seeds are accepted (documented)
    assert env.render().ndim == 3
    env.close()
    refusal(name, "step() after close()", lambda: env.step(np.zeros((3, 2))),
            "step: the env is closed", gym.error.ClosedEnvironmentError)
    refusal(name, "reset() after close()", env.reset, "reset: the env is closed",
            gym.error.ClosedEnvironmentError)


def test_numpy_integer_seeds_are_accepted_and_equal_python_ints():
    a, b = UnicycleTrackingEnv(), UnicycleTrackingEnv()
    np.testing.assert_array_equal(a.reset(seed=np.int64(3))[0], b.reset(seed=3)[0])
    va, vb = UnicycleTrackingVectorEnv(4), UnicycleTrackingVectorEnv(4)
    np.testing.assert_array_equal(va.reset(seed=np.arange(4))[0], vb.reset(seed=[0, 1, 2, 3])[0])


@pytest.mark.parametrize("seed, given", [(-1, "seed=-1"), (True, "seed=True"), (1.5, "seed=1.5"),
                                         ("3", "seed='3'")])
def test_bad_seeds_are_refused(refusal, seed, given):
    refusal("UnicycleTrackingEnv", f"reset({given})",
            lambda: UnicycleTrackingEnv().reset(seed=seed), "seed: must be None or an integer")


@pytest.mark.parametrize("pose, match", [
    ((1e16, 0, 0), r"\|x\|, \|y\| must be at most 1e\+06 m"),
    ((0, 0, 1e18), r"\|theta\| must be at most 1e\+06 rad"),
    ((1e300, -1e300, 1e300), r"\|x\|, \|y\| must be at most"),
])
def test_poses_beyond_meaning_are_refused_with_the_bound(refusal, pose, match):
    for env in (UnicycleTrackingEnv(), UnicyclePostureEnv()):
        refusal(type(env).__name__, f"initial_pose={pose}",
                lambda env=env: env.reset(options={"initial_pose": pose}), match)
    refusal("UnicyclePostureEnv", f"goal_pose={pose}",
            lambda: UnicyclePostureEnv().reset(options={"goal_pose": pose}), match)


def test_a_goal_drawn_far_from_the_origin_is_as_far_as_drawn():
    """At the largest allowed position the goal lies 0.5-2 m away in every episode
    (float spacing there is 1e-10 m; at 1e16 m it was 2 m, and the pose is refused)."""
    env = UnicyclePostureEnv(goals="any")
    lo, hi = env.config.goals.distance
    for seed in range(20):
        env.reset(seed=seed, options={"initial_pose": (1e6, -1e6, 0.0)})
        rho = np.hypot(*(env.goal_pose()[:2] - np.array([1e6, -1e6])))
        assert lo - 1e-9 <= rho <= hi + 1e-9
