"""Residual learning on a law: the prior's settings, its action, and training and
evaluation applying the same law."""

import gymnasium as gym
import numpy as np
import pytest

from wmr_gym import ENV_ID
from wmr_gym.controllers import KanayamaController, NonlinearController, PointBController
from wmr_gym.controllers.prior import LawPrior, combine_actions

OPTS = {"trajectory": "random", "conditions": "harsh", "initial_error": "large",
        "action_mode": "absolute", "observation": {"preview_steps": 2, "previous_action": True}}


def test_combined_action_is_the_laws_plus_the_scaled_residual_clipped():
    law = np.array([[0.2, -0.5], [0.9, 0.1]])
    agent = np.array([[1.0, 0.5], [1.0, -1.0]])
    out = combine_actions(law, agent, 0.3)
    np.testing.assert_allclose(out, [[0.5, -0.35], [1.0, -0.2]], rtol=0, atol=1e-7)
    assert out.dtype == np.float32


@pytest.mark.parametrize("fields,match", [
    ({"law": "pid"}, "LawPrior.law"),
    ({"law": "nmpc"}, "LawPrior.law"),  # a prior runs at every step of training: no MPC
    ({"law": "kanayama", "gains": "wet"}, "LawPrior.gains"),
    ({"law": "kanayama", "gains": "tuned"}, "LawPrior.gains"),
    ({"law": "kanayama", "scale": 0.0}, "LawPrior.scale"),
    ({"law": "kanayama", "scale": 3.0}, "LawPrior.scale"),
    ({"law": "kanayama", "scale": True}, "LawPrior.scale"),
    ({"law": "kanayama", "gain": "harsh"}, "unknown field"),
    ({"law": "kanayama", "gains": {"ideal": "ideal", "harsh": None}}, "each of"),
    ({"law": "kanayama", "gains": {"ideal": "ideal", "realistic": None, "harsh": None,
                                   "wet": None}}, "each of"),
    ({"law": "kanayama", "gains": {"ideal": "wet", "realistic": None, "harsh": None}},
     "LawPrior.gains: ideal: must be None or one of"),
    ({"law": "feedforward", "gains": {"ideal": "ideal", "realistic": None, "harsh": None}},
     "must be None for 'feedforward' \\(it has no tuned gains\\)"),
])
def test_bad_prior_settings_are_named(fields, match):
    with pytest.raises(ValueError, match=match):
        LawPrior.from_value(fields)


def test_prior_builds_the_law_with_its_tuned_gains():
    env = gym.make(ENV_ID, **OPTS)
    law = LawPrior("kanayama", gains="realistic").controller(env)
    tuned = KanayamaController.for_env(env, gains="tuned", conditions="realistic")
    assert isinstance(law, KanayamaController) and law.gains == tuned.gains
    assert LawPrior("kanayama").controller(env).gains == KanayamaController.for_env(env).gains
    assert LawPrior.from_value(None) is None
    with pytest.raises(ValueError, match="prior: expected a mapping"):
        LawPrior.from_value("kanayama")


@pytest.mark.parametrize("conditions", ["ideal", "realistic", "harsh",
                                        {"delay_steps": 2, "lag_tau": 0.1}])
def test_a_per_preset_prior_has_the_tuned_gains_of_the_robots_own_preset(conditions):
    from wmr_gym.controllers.prior import PER_PRESET
    from wmr_gym.evaluation.harness import tuned_preset
    from wmr_gym.evaluation.scenarios import Scenario

    env = gym.make(ENV_ID, **{**OPTS, "conditions": conditions})
    law = LawPrior("point_b", gains=PER_PRESET).controller(env)
    # the report's point_b_tuned row of a scenario under these conditions: the same gains
    preset = tuned_preset(Scenario("x", conditions=conditions))
    assert preset == (conditions if isinstance(conditions, str) else "realistic")
    assert law.gains == PointBController.for_env(env, gains="tuned", conditions=preset).gains
    assert LawPrior("point_b", gains=PER_PRESET).label == "point_b_tuned[per_preset] + 0.3 x agent"


@pytest.mark.parametrize("conditions,preset", [
    ("ideal", "ideal"), ("realistic", "realistic"), ("harsh", None),
    ({"delay_steps": 2, "lag_tau": 0.1}, "realistic")])  # no preset: realistic's entry
def test_a_prior_with_gains_by_preset_gives_each_preset_its_entry(conditions, preset):
    from wmr_gym.controllers.gains import tuned_gains

    by_preset = {"harsh": None, "ideal": "ideal", "realistic": "realistic"}
    prior = LawPrior("nonlinear", gains=by_preset, scale=1.0)
    assert list(prior.gains) == ["ideal", "realistic", "harsh"]  # in the presets' order
    assert prior.gains_for(conditions) == preset
    env = gym.make(ENV_ID, **{**OPTS, "conditions": conditions})
    gains = {} if preset is None else tuned_gains("nonlinear", preset)
    assert prior.controller(env).gains == NonlinearController.for_env(env, **gains).gains
    held = prior.with_gain_values()  # the gains it uses, not harsh's tuned ones
    assert held.gain_values == {p: tuned_gains("nonlinear", p) for p in ("ideal", "realistic")}
    assert LawPrior.from_value(held.as_dict()) == held  # through config.json
    assert prior.label == ("nonlinear_tuned[ideal: ideal, realistic: realistic, "
                           "harsh: default] + 1 x agent")
    with pytest.raises(ValueError, match="must map each of"):  # realistic's gains missing
        LawPrior("nonlinear", gains=by_preset,
                 gain_values={"ideal": tuned_gains("nonlinear", "ideal")})


def test_a_prior_holding_its_gain_values_keeps_them_when_the_committed_ones_change():
    from wmr_gym.controllers.gains import tuned_gains

    held = LawPrior("point_b", gains="per_preset").with_gain_values()
    assert held.gain_values == {p: tuned_gains("point_b", p)
                                for p in ("harsh", "ideal", "realistic")}
    assert held.with_gain_values() is held
    assert LawPrior("point_b").with_gain_values().gain_values is None  # default gains
    assert LawPrior.from_value(held.as_dict()) == held  # through config.json
    one = LawPrior("point_b", gains="harsh").with_gain_values()
    assert list(one.gain_values) == ["harsh"]
    # a law trained on other gains than the committed ones keeps its own
    other = {"b": 0.2, "k1": 1.5, "k2": 2.5}
    retuned = LawPrior("point_b", gains="per_preset",
                       gain_values={**held.gain_values, "harsh": other})
    env = gym.make(ENV_ID, **OPTS)  # harsh
    assert retuned.controller(env).gains == PointBController.for_env(env, **other).gains
    assert held.controller(env).gains == PointBController.for_env(
        env, gains="tuned", conditions="harsh").gains


@pytest.mark.parametrize("values,match", [
    ({"harsh": {"b": 0.2, "k1": 1.0, "k2": 1.0}}, "must map each of"),  # per_preset: all three
    ({p: {"b": 0.2, "k1": 1.0} for p in ("harsh", "ideal", "realistic")}, "every gain"),
    ({p: {"b": 0.2, "k1": 1.0, "k2": -1.0} for p in ("harsh", "ideal", "realistic")},
     "k2: must be a positive number"),
    ({p: {"b": 0.2, "k1": 1.0, "k2": 1.0, "kx": 1.0} for p in ("harsh", "ideal", "realistic")},
     "kx: unknown gain"),
    ([1, 2], "must map each of"),
])
def test_bad_gain_values_are_named(values, match):
    with pytest.raises(ValueError, match=match):
        LawPrior("point_b", gains="per_preset", gain_values=values)
    with pytest.raises(ValueError, match="LawPrior.gain_values: must be None when gains"):
        LawPrior("point_b", gain_values={"harsh": {"b": 0.2, "k1": 1.0, "k2": 1.0}})


class _Zero:
    """A model whose every action is zero (a network before training, near enough)."""

    def __init__(self, n_obs):
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n_obs,))

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((*np.shape(obs)[:-1], 2), np.float32), state


def test_an_agent_that_outputs_zero_drives_like_its_law():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.evaluation.runner import run_batch
    from wmr_gym.evaluation.scenarios import Scenario

    prior = LawPrior("kanayama", gains="harsh")
    env = gym.make(ENV_ID, **OPTS)
    agent = Agent(_Zero(env.observation_space.shape[0]), env_kwargs=OPTS, prior=prior)
    with pytest.raises(RuntimeError, match="call it with the env first"):
        agent.predict(np.zeros(env.observation_space.shape, np.float32))
    sc = Scenario("figure_eight/harsh/large", "figure_eight", "harsh", "large", episodes=3)

    def law(venv, scenario):
        return KanayamaController.for_env(venv, gains="tuned", conditions="harsh")

    law.env_kwargs = {k: OPTS[k] for k in ("observation", "action_mode")}
    ours = [m["position_rmse"] for m in run_batch(agent, sc, seed=5)[0]]
    theirs = [m["position_rmse"] for m in run_batch(law, sc, seed=5)[0]]
    # the agent's law sees the float32 observation, as in training; the law's own row too
    np.testing.assert_allclose(ours, theirs, rtol=1e-6)


@pytest.mark.parametrize("gains", ["realistic", "per_preset",
                                   {"ideal": None, "realistic": "ideal", "harsh": "harsh"}])
def test_training_wrapper_applies_the_same_law_row_by_row(gains):
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_gym.sb3.prior import PriorVecEnv

    prior = LawPrior("kanayama", gains=gains, scale=0.5)
    kwargs = {k: v for k, v in OPTS.items() if k != "conditions"}
    wrapped = PriorVecEnv(make_sb3_vec_env(6, ["ideal", "harsh"], seed=2, **kwargs), prior)
    plain = make_sb3_vec_env(6, ["ideal", "harsh"], seed=2, **kwargs)
    laws = [prior.controller(g) for g in plain.groups]
    if gains == "per_preset":  # each group's law has its own preset's gains
        assert [law.gains for law in laws] == [
            KanayamaController.for_env(g, gains="tuned", conditions=c).gains
            for g, c in zip(plain.groups, ["ideal", "harsh"], strict=True)]
    if isinstance(gains, dict):  # the defaults under ideal, the tuned harsh gains
        assert [law.gains for law in laws] == [
            KanayamaController.for_env(plain.groups[0]).gains,
            KanayamaController.for_env(plain.groups[1], gains="tuned", conditions="harsh").gains]
    obs, ref = wrapped.reset(), plain.reset()
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-1, 1, (6, 2)).astype(np.float32)
        law_a = np.concatenate([law.predict(ref[rows])[0]
                                for law, rows in zip(laws, plain._slices, strict=True)])
        obs, *_ = wrapped.step(a)
        ref, *_ = plain.step(combine_actions(law_a, a, 0.5))
        np.testing.assert_array_equal(obs, ref)


@pytest.mark.parametrize("observe_preset", [False, True])
def test_an_agent_with_a_prior_exports_its_network_and_onnx_applies_the_law(tmp_path,
                                                                           observe_preset):
    pytest.importorskip("onnxruntime")
    pytest.importorskip("onnx")
    from stable_baselines3 import PPO

    from wmr_gym.controllers.agent import Agent
    from wmr_gym.controllers.onnx_policy import OnnxPolicy
    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_gym.sb3.export import export_onnx
    from wmr_gym.sb3.prior import PriorVecEnv

    options = {k: OPTS[k] for k in ("action_mode", "observation")}
    venv = make_sb3_vec_env(8, "harsh", seed=3, **options)
    prior = LawPrior("nonlinear", gains="per_preset", scale=0.7, observe_preset=observe_preset)
    model = PPO("MlpPolicy", PriorVecEnv(venv, prior), n_steps=8, batch_size=8, seed=0)
    agent = Agent(model, env_kwargs=options, prior=prior, name="residual")
    path = export_onnx(agent, tmp_path / "a.onnx")
    robots = venv.groups[0]
    obs = venv.reset()
    for _ in range(3):
        obs = np.concatenate([obs, venv.step(np.random.default_rng(1).uniform(
            -1, 1, (8, 2)).astype(np.float32))[0]])
    expected = agent(robots).predict(obs)[0]
    policy = OnnxPolicy(path)
    assert policy.prior == prior
    with pytest.raises(RuntimeError, match="policy 'residual'.*with_law"):
        policy.predict(obs)
    np.testing.assert_allclose(policy(robots).predict(obs)[0], expected, atol=1e-5)
    # a robot's loop: the law from the layout, the action map and the preset alone
    bound = policy.with_law(robots.layout, robots.action_map, "harsh")
    np.testing.assert_allclose(bound.predict(obs)[0], expected, atol=1e-5)


def test_a_posture_agent_that_outputs_zero_drives_like_its_posture_law():
    pytest.importorskip("stable_baselines3")
    from wmr_gym import POSTURE_ENV_ID
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.evaluation.posture import PostureScenario, posture_baseline_factories
    from wmr_gym.evaluation.runner import run_batch

    options = {"observation": {"previous_action": True}}
    env = gym.make(POSTURE_ENV_ID, **options)
    agent = Agent(_Zero(env.observation_space.shape[0]), env_kwargs=options,
                  prior=LawPrior("polar_2dir", scale=1.0))
    agent.env_id = POSTURE_ENV_ID
    sc = PostureScenario("behind/realistic", "behind", "realistic", episodes=3)
    law = posture_baseline_factories(["polar_2dir"])["polar_2dir"]
    ours, theirs = run_batch(agent, sc, seed=4)[0], run_batch(law, sc, seed=4)[0]
    assert [m["success"] for m in theirs] == [1.0, 1.0, 1.0]  # the law reaches these goals
    for key in ("success", "time_to_success", "final_position_error", "path_length"):
        np.testing.assert_allclose([m[key] for m in ours], [m[key] for m in theirs],
                                   rtol=1e-6, err_msg=key)
    # a posture law's prior may take its tuned gains per preset, as the report's rows do
    from wmr_gym.controllers.gains import tuned_gains

    tuned = LawPrior("polar_2dir", gains="per_preset")
    base = env.unwrapped
    for cond in ("ideal", "harsh"):
        bound = tuned.bind(base.layout, base.action_map, cond)
        assert bound.law.both_directions
        assert bound.law.rho_min == tuned_gains("polar_2dir", cond)["rho_min"]



class _Recorder(_Zero):
    """A zero model that keeps the observations it was given."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.seen = np.array(obs)
        return super().predict(obs, state, episode_start, deterministic)


def test_a_prior_that_observes_the_preset_gives_the_network_its_one_hot():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_gym.sb3.prior import PriorVecEnv

    prior = LawPrior("nonlinear", gains="per_preset", scale=1.0, observe_preset=True)
    assert prior.extra_features == 3
    kwargs = {**{k: v for k, v in OPTS.items() if k != "conditions"},
              "trajectory_kwargs": {"duration": 1.0}}  # 20-period episodes
    # training: each group's rows end with its preset's one-hot; the law sees the env's
    plain = make_sb3_vec_env(6, ["ideal", "realistic", "harsh"], seed=2, **kwargs)
    wrapped = PriorVecEnv(make_sb3_vec_env(6, ["ideal", "realistic", "harsh"], seed=2,
                                           **kwargs), prior)
    obs, ref = wrapped.reset(), plain.reset()
    assert wrapped.observation_space.shape == (ref.shape[1] + 3,)
    np.testing.assert_array_equal(obs[:, :-3], ref)
    np.testing.assert_array_equal(obs[:, -3:], np.repeat(np.eye(3, dtype=np.float32), 2, 0))
    ends = 0
    for _ in range(25):  # past the episodes' end: the cut episodes' last states too
        obs, _, dones, infos = wrapped.step(np.zeros((6, 2), np.float32))
        for row, info in enumerate(infos):
            if "terminal_observation" in info:
                ends += 1
                np.testing.assert_array_equal(info["terminal_observation"][-3:],
                                              np.eye(3)[row // 2])
    assert ends >= 6
    # evaluation: the same features from the env's conditions, the law on the env's obs
    env = gym.make(ENV_ID, **{**OPTS, "conditions": "realistic"})
    model = _Recorder(env.observation_space.shape[0] + 3)
    agent = Agent(model, env_kwargs=kwargs, prior=prior)(env)
    obs_1, _ = env.reset(seed=0)
    action, _ = agent.predict(obs_1)
    np.testing.assert_array_equal(model.seen, [*obs_1, 0.0, 1.0, 0.0])
    law = NonlinearController.for_env(env, gains="tuned", conditions="realistic")
    np.testing.assert_allclose(action, law.predict(obs_1)[0], atol=1e-7)
    with pytest.raises(ValueError, match="3 of them its prior's"):
        Agent(_Zero(env.observation_space.shape[0]), env_kwargs=kwargs, prior=prior)(env)
    with pytest.raises(ValueError, match="LawPrior.observe_preset"):
        LawPrior("nonlinear", observe_preset="yes")


@pytest.mark.parametrize("build", [lambda env: NonlinearController.for_env(env),
                                   lambda env: LawPrior(law="nonlinear").bind_env(env)])
def test_a_law_or_prior_refuses_an_env_that_is_not_a_wmr_gym_env(build):
    env = gym.make("CartPole-v1")
    with pytest.raises(ValueError, match="CartPoleEnv has no 'layout'; pass a wmr_gym env"):
        build(env)
