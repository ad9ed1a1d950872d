"""The one declaration of state, outputs, infos and kernel parameters reaches
everything derived from it."""

import copy
import inspect
import re

import gymnasium as gym
import numpy as np
import pytest

import wmr_gym
from wmr_gym.sim import kernel as _kernel
from wmr_gym.sim import state
from wmr_gym.sim.state import INFO_SPECS, OUTPUT_SPECS, STATE_SPECS, KernelParams, make_params
from wmr_gym.tasks.posture.stage import POSTURE
from wmr_gym.tasks.tracking.stage import TRACKING

CONFIGS = [
    {},
    {"conditions": "harsh", "trajectory": "figure_eight", "action_mode": "residual",
     "observation": {"preview_steps": 2, "previous_action": True}},
]
#: (env id, options): both tasks run on the one declaration.
CASES = [(wmr_gym.ENV_ID, opts) for opts in CONFIGS] + [
    (wmr_gym.POSTURE_ENV_ID, {}),
    (wmr_gym.POSTURE_ENV_ID, {"conditions": "harsh", "goals": "behind",
                              "observation": {"previous_action": True}}),
]


def test_every_parameter_reaches_the_kernel():
    from wmr_gym.tasks.posture import stage as posture_stage
    from wmr_gym.tasks.tracking import stage as tracking_stage

    # the shared kernel and the two tasks' stages together read every parameter
    source = "".join(inspect.getsource(m) for m in (_kernel, tracking_stage, posture_stage))
    read = set(re.findall(r"par\[P\.(\w+)\]", source))
    assert read == set(KernelParams._fields), (
        f"declared but never read: {set(KernelParams._fields) - read}; "
        f"read but not declared: {read - set(KernelParams._fields)}")
    # a task's own parameters are read by its stage (or by the reset, for the start)
    for module, spec in ((tracking_stage, TRACKING), (posture_stage, POSTURE)):
        own = set(re.findall(r"par\[P\.(\w+)\]", inspect.getsource(module)))
        assert set(spec.params) - own <= {"start_position_min", "start_position_max",
                                          "start_heading_max"}, spec.name


def test_parameters_are_built_by_name_only():
    env = gym.make(wmr_gym.ENV_ID)
    posture = set(POSTURE.params)
    values = {f: 1.0 for f in KernelParams._fields if f not in posture}
    par = make_params(values, TRACKING)
    assert par.shape == (len(KernelParams._fields),)
    assert not par[[state.P.time_cost, state.P.max_distance]].any()  # posture's stay 0
    del values["lag_alpha"]
    with pytest.raises(ValueError, match="missing \\['lag_alpha'\\]"):
        make_params(values, TRACKING)
    with pytest.raises(ValueError, match="unknown \\['typo'\\]"):
        make_params({**values, "lag_alpha": 1.0, "typo": 0.0}, TRACKING)
    with pytest.raises(ValueError, match="another task's \\['time_cost'\\]"):
        make_params({**values, "lag_alpha": 1.0, "time_cost": 0.0}, TRACKING)
    with pytest.raises(ValueError, match="belong to 'tracking'"):
        state.TaskSpec("mine", (), ("reward_scale",))
    sim = env.unwrapped.sim
    assert sim.params[state.P.dt] == sim.config.dt
    assert sim.params[state.P.substeps] == sim.config.conditions.substeps
    assert sim.params[state.P.obs_feedforward] == sim.layout.feedforward.start


def _filled(sim, value):
    """A copy of ``sim`` whose outputs all hold ``value`` (True/False for flags)."""
    twin = copy.deepcopy(sim)
    twin.new_outputs(zeros=True)
    for a in twin._out:
        a[...] = value
    return twin


@pytest.mark.parametrize(("env_id", "opts"), CASES)
def test_every_output_is_written_by_step_and_reset(env_id, opts):
    venv = gym.make_vec(env_id, num_envs=6, **opts)
    venv.reset(seed=0)
    sim = venv.unwrapped.sim
    actions = np.random.default_rng(1).uniform(-1, 1, (6, 2))
    rows = np.array([1, 4])
    for label, run in (("step", lambda s: s.step(actions)),
                       ("reset", lambda s: s.reset(rows, [np.random.default_rng(7),
                                                          np.random.default_rng(8)]))):
        # two copies that differ only in what the outputs held: a written output ends equal
        lo, hi = _filled(sim, 0), _filled(sim, 1)
        run(lo)
        run(hi)
        touched = sim.all_rows if label == "step" else rows
        for spec, a, b in zip(OUTPUT_SPECS, lo._out, hi._out, strict=True):
            a_rows = a[..., touched] if spec.rows_last else a[touched]
            b_rows = b[..., touched] if spec.rows_last else b[touched]
            np.testing.assert_array_equal(a_rows, b_rows, f"{label} never writes {spec.name}")


@pytest.mark.parametrize("env_id", [wmr_gym.ENV_ID, wmr_gym.POSTURE_ENV_ID])
def test_every_state_array_is_set_by_a_reset(env_id):
    venv = gym.make_vec(env_id, num_envs=3, conditions="harsh")
    sim = venv.unwrapped.sim
    copies = []
    for fill in (0, 7):
        twin = copy.deepcopy(sim)
        for a in twin._st:
            a[...] = fill
        twin.reset(twin.all_rows, [np.random.default_rng(5 + i) for i in range(3)])
        copies.append(twin)
    for spec, a, b in zip(STATE_SPECS, copies[0]._st, copies[1]._st, strict=True):
        np.testing.assert_array_equal(a, b, f"reset leaves {spec.name} as it was")


def test_declared_shapes_and_dtypes_are_allocated():
    venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=5, conditions="harsh",
                        observation={"preview_steps": 3})
    sim = venv.unwrapped.sim
    sizes = {"delay_steps": 3, "obs_size": sim.layout.size, "n_terms": 4}
    for specs, arrays in ((STATE_SPECS, sim.st), (OUTPUT_SPECS, sim.out)):
        for spec, a in zip(specs, arrays, strict=True):
            rows = 5 if spec.task in (None, "tracking") else 0  # another task's: no rows
            assert a.shape == state.array_shape(spec, rows, sizes) and a.dtype == spec.dtype
            assert getattr(sim, spec.name) is a  # sim.<name> is the declared array
    assert sim.delay.shape == (5, 3, 2) and sim.obs.shape == (5, 14)


def test_each_task_owns_its_state_arrays():
    """The posture task's state (goal tolerance held, the potential) has rows only in
    the posture simulator; its stage resets it (the shared reset does not touch it)."""
    owned = {s.name: s.task for s in STATE_SPECS if s.task is not None}
    assert owned == {"held": "posture", "potential": "posture"}
    tracking = gym.make_vec(wmr_gym.ENV_ID, num_envs=4).unwrapped.sim
    posture = gym.make_vec(wmr_gym.POSTURE_ENV_ID, num_envs=4)
    assert tracking.held.shape == (0,) and tracking.potential.shape == (0,)
    posture.reset(seed=0)
    sim = posture.unwrapped.sim
    assert sim.held.shape == (4,) and np.all(sim.held == 0) and np.all(sim.potential < 0)
    src = inspect.getsource(_kernel)
    assert "S.held" not in src and "S.potential" not in src


@pytest.mark.parametrize(("env_id", "opts"), CASES)
def test_single_info_is_the_row_of_the_batch_info(env_id, opts):
    venv = gym.make_vec(env_id, num_envs=3, **opts)
    _, batch = venv.reset(seed=10)
    task = venv.unwrapped.sim.task
    keys = [s.key for s in INFO_SPECS if s.tasks is None or task.name in s.tasks]
    assert [k for k in batch if not k.startswith("_")] == keys
    assert list(batch["reward_terms"])[: len(task.terms)] == list(task.terms)
    for i in range(3):
        env = gym.make(env_id, **opts)
        _, info = env.reset(seed=10 + i)
        assert list(info) == keys
        for key in keys:
            if key == "reward_terms":
                assert info[key] == {t: float(v[i]) for t, v in batch[key].items()
                                     if not t.startswith("_")}
            else:
                np.testing.assert_array_equal(info[key], batch[key][i], key)
