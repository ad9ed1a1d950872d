"""Native vector env: equivalence with the single env, autoreset semantics, make_vec."""

import copy

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from wmr_gym import ENV_ID, UnicycleTrackingEnv, UnicycleTrackingVectorEnv


@pytest.mark.parametrize("opts", [{}, {"conditions": "harsh", "trajectory": "sinusoid",
                                       "observation": {"preview_steps": 2,
                                                       "previous_action": True}}])
def test_rows_equal_single_envs_for_the_same_seeds(opts):
    n, steps, seed = 5, 120, 11
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    venv = gym.make_vec(ENV_ID, num_envs=n, autoreset_mode="same_step", **opts)
    obs, _ = venv.reset(seed=seed)
    v_obs, v_pose = [obs], []
    for k in range(steps):
        obs, _, term, trunc, info = venv.step(actions[k])
        v_obs.append(obs)
        v_pose.append(info["pose"])
    for i in range(n):
        env = UnicycleTrackingEnv(**opts)
        obs, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs, v_obs[0][i])
        for k in range(steps):
            obs, _, term, trunc, info = env.step(actions[k, i])
            if term or trunc:
                break  # the vector row autoresets here; compared up to the episode end
            np.testing.assert_array_equal(obs, v_obs[k + 1][i])
            np.testing.assert_array_equal(info["pose"], v_pose[k][i])


def test_next_step_autoreset():
    venv = UnicycleTrackingVectorEnv(3, trajectory="line", conditions="ideal",
                                     trajectory_kwargs={"duration": 0.5})
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    venv.reset(seed=0)
    zero = np.zeros((3, 2), np.float32)
    for k in range(10):
        obs, rew, term, trunc, info = venv.step(zero)
        assert trunc.all() == (k == 9)
    obs, rew, term, trunc, info = venv.step(zero)  # the reset step
    np.testing.assert_array_equal(rew, 0.0)
    assert not (term | trunc).any()
    np.testing.assert_array_equal(info["time"], 0.0)


def test_same_step_autoreset_gives_final_obs():
    venv = UnicycleTrackingVectorEnv(2, autoreset_mode=AutoresetMode.SAME_STEP,
                                     trajectory="line", conditions="ideal",
                                     trajectory_kwargs={"duration": 0.5})
    venv.reset(seed=0)
    for _ in range(10):
        obs, rew, term, trunc, info = venv.step(np.zeros((2, 2), np.float32))
    assert trunc.all() and info["_final_obs"].all()
    assert info["final_obs"][0].shape == obs[0].shape
    assert not np.array_equal(info["final_obs"][0], obs[0])  # obs is the new episode's
    np.testing.assert_array_equal(info["time"], 0.5)
    assert "pose" in info["final_info"]


def test_vector_bad_input_and_initial_poses():
    venv = UnicycleTrackingVectorEnv(4)
    venv.reset(seed=1, options={"initial_pose": np.arange(12.0).reshape(4, 3)})
    pose = venv.sim.pose.copy()
    np.testing.assert_array_equal(pose, np.arange(12.0).reshape(4, 3))
    bad = np.zeros((4, 2))
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    np.testing.assert_array_equal(venv.sim.pose, pose)
    with pytest.raises(ValueError, match="autoreset_mode"):
        UnicycleTrackingVectorEnv(2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="unknown option"):
        UnicycleTrackingVectorEnv(2, colour="red")


@pytest.mark.slow
def test_large_batch_uses_the_same_physics():
    # the multi-threaded build (>= 512 rows) gives the serial build's results
    n = 600
    big = UnicycleTrackingVectorEnv(n)
    small = UnicycleTrackingVectorEnv(3)
    big.reset(seed=5)
    small.reset(seed=[5 + 597, 5 + 598, 5 + 599])
    acts = np.random.default_rng(1).uniform(-1, 1, (20, n, 2))
    for k in range(20):
        ob, *_ = big.step(acts[k])
        os_, *_ = small.step(acts[k, -3:])
        np.testing.assert_array_equal(ob[-3:], os_)


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_returned_arrays_are_not_written_by_later_steps(mode):
    # the vector env returns the kernel's output arrays without copies
    venv = gym.make_vec(ENV_ID, num_envs=64, vectorization_mode="vector_entry_point",
                        autoreset_mode=mode, max_position_error=0.4)  # episodes end often
    out = venv.reset(seed=0)
    kept = [(out, copy.deepcopy(out))]  # what each call returned, and a copy taken then
    for a in np.random.default_rng(0).uniform(-1, 1, (60, 64, 2)).astype(np.float32):
        out = venv.step(a)
        kept.append((out, copy.deepcopy(out)))
    assert sum(out[2].sum() for out, _ in kept[1:]) > 20  # many rows were reset on the way
    for now, then in kept:
        for x, y in zip(now, then, strict=True):
            if isinstance(x, dict):
                for key in ("pose", "error", "command", "time", "reference_pose"):
                    np.testing.assert_array_equal(x[key], y[key])
                np.testing.assert_array_equal(x["reward_terms"]["tracking"],
                                              y["reward_terms"]["tracking"])
            else:
                np.testing.assert_array_equal(x, y)


def test_outputs_nobody_holds_are_reused():
    venv = gym.make_vec(ENV_ID, num_envs=8, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    sim, a = venv.unwrapped.sim, np.zeros((8, 2), np.float32)
    venv.step(a)
    first = id(sim.obs)
    venv.step(a)  # the last results were dropped: same arrays again
    assert id(sim.obs) == first
    view = venv.step(a)[4]["reference_pose"]  # a view keeps its base alive
    ref_now = sim.ref_now
    assert view.base is ref_now
    del ref_now
    venv.step(a)
    assert sim.ref_now is not view.base


def test_infos_are_new_dicts_and_what_they_hold_is_never_written_again():
    """The simulator keeps the info's views from step to step; a user's dict, a
    view or a nested dict kept from one step keeps its values, and a dict the
    user changes does not change the next steps' infos."""
    venv = gym.make_vec(ENV_ID, num_envs=8, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    a = np.zeros((8, 2), np.float32)
    first = venv.step(a)[4]
    first["reward_terms"]["mine"] = 1
    first.pop("pose")
    second = venv.step(a)[4]
    assert "pose" in second and "mine" not in second["reward_terms"]
    kept = {"view": second["reference_pose"], "terms": second["reward_terms"],
            "row": second["reward_terms"]["tracking"]}
    copies = copy.deepcopy(kept)
    del first, second
    for _ in range(3):
        info = venv.step(a)[4]
        assert info["reference_pose"] is not kept["view"]
        assert info["reward_terms"]["tracking"] is not kept["row"]
    np.testing.assert_array_equal(kept["view"], copies["view"])
    np.testing.assert_array_equal(kept["row"], copies["row"])
    for name, row in kept["terms"].items():
        np.testing.assert_array_equal(row, copies["terms"][name])


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_vector_env_steps_and_reports_as_the_original(how):
    import pickle

    venv = UnicycleTrackingVectorEnv(4, max_position_error=0.4)  # episodes end often
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    venv.step(rng.uniform(-1, 1, (4, 2)))
    twin = copy.deepcopy(venv) if how == "deepcopy" else pickle.loads(pickle.dumps(venv))
    for _ in range(40):
        a = rng.uniform(-1, 1, (4, 2))
        ours, theirs = venv.step(a), twin.step(a)
        for x, y in zip(ours[:4], theirs[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for key in ("pose", "reference_pose", "reference_velocity", "error", "time"):
            np.testing.assert_array_equal(ours[4][key], theirs[4][key])
            np.testing.assert_array_equal(theirs[4][key], _info_now(twin, key))
        for name, row in theirs[4]["reward_terms"].items():
            np.testing.assert_array_equal(row, ours[4]["reward_terms"][name])


def _info_now(venv, key):
    """The info entry ``key`` made anew from the simulator's current outputs."""
    from wmr_gym.sim.state import batch_info

    sim = venv.unwrapped.sim
    return batch_info(sim._out, sim._plan)[key]


def test_module_id_registers_in_a_fresh_process_as_rllib_runners_need():
    """An RLlib env runner is a fresh process that has not imported ``wmr_gym``: there
    the plain id is unknown, and the ``module:Id`` form imports the package first and
    gives the native vector env through its vector entry point."""
    import subprocess
    import sys

    code = (
        "import gymnasium as gym\n"
        "try:\n"
        "    gym.make_vec('wmr_gym/UnicycleTracking-v0', num_envs=2)\n"
        "except gym.error.NamespaceNotFound:\n"
        "    print('plain: NamespaceNotFound')\n"
        "env = gym.make_vec('wmr_gym:wmr_gym/UnicycleTracking-v0', num_envs=3,\n"
        "                   vectorization_mode='vector_entry_point', conditions='harsh')\n"
        "print('module:Id:', type(env).__name__, env.num_envs)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split("\n")[:2] == ["plain: NamespaceNotFound",
                                          "module:Id: UnicycleTrackingVectorEnv 3"]
