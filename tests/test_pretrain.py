"""Behaviour cloning of an expert before RL: the settings, the lockstep data, the fit, and
a run that counts the cloning as training time."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym.controllers import BASELINES  # noqa: E402
from wmr_gym.controllers.prior import LawPrior  # noqa: E402
from wmr_gym.envs.vector_env import UnicycleTrackingVectorEnv  # noqa: E402
from wmr_gym.sb3.hyperparams import parse_hyperparams  # noqa: E402
from wmr_gym.sb3.pretrain import (  # noqa: E402
    Pretraining,
    check_pretraining,
    clone_expert,
    expert_data,
)
from wmr_gym.sb3.training import _build_model, train  # noqa: E402
from wmr_gym.sb3.vec_env import make_sb3_vec_env  # noqa: E402

#: The committed recipe's observation: a preview of 3 poses 5 periods apart.
ENV = {"action_mode": "absolute", "observation": {"preview_steps": 3, "preview_stride": 5},
       "initial_error": "large"}


@pytest.mark.parametrize("value, match", [
    ({"expert": "pid"}, r"Pretraining\.expert: must be one of"),
    ({"expert": "feedforward"}, r"Pretraining\.tuned: 'feedforward' has no tuned gains"),
    ({"expert": "nmpc", "robots": 0}, r"Pretraining\.robots: must be an integer >= 1"),
    ({"expert": "nmpc", "steps": 1.5}, r"Pretraining\.steps: must be an integer"),
    ({"expert": "nmpc", "learning_rate": -1}, r"Pretraining\.learning_rate: must be a positive"),
    ({"expert": "nmpc", "tuned": "yes"}, r"Pretraining\.tuned: must be true or false"),
    ({"expert": "nmpc", "horizon": 5}, r"Pretraining: unknown field\(s\) \['horizon'\]"),
    ("nmpc", r"pretrain: expected a mapping with 'expert'"),
])
def test_bad_settings_are_refused_naming_the_field(value, match):
    with pytest.raises(ValueError, match=match):
        parse_hyperparams({"n_timesteps": 64, "pretrain": value})


def test_a_file_entry_gives_the_settings_and_defaults():
    spec = parse_hyperparams({"n_timesteps": 64, "pretrain": {"expert": "nmpc_aware"}})
    assert spec.pretrain == Pretraining("nmpc_aware")
    assert spec.pretrain.as_dict()["robots"] == 32 and "pretrain" not in spec.algo_kwargs
    assert parse_hyperparams({"n_timesteps": 64}).pretrain is None


@pytest.mark.parametrize("algo, env_id, env_kwargs, match", [
    ("sac", "wmr_gym/UnicycleTracking-v0", {}, "implemented for ppo, not 'sac'"),
    ("ppo", "wmr_gym/UnicyclePosture-v0", {}, "the task 'wmr_gym/UnicyclePosture-v0' has none"),
    ("ppo", "wmr_gym/UnicycleTracking-v0", {"action_mode": "residual"},
     "needs action_mode 'absolute'"),
])
def test_a_run_it_cannot_serve_is_refused_before_any_work(tmp_path, algo, env_id, env_kwargs,
                                                          match):
    with pytest.raises(ValueError, match=match):
        check_pretraining(Pretraining("kanayama"), algo, env_id, env_kwargs)
    spec = parse_hyperparams({"n_timesteps": 64, "env_kwargs": env_kwargs,
                              "pretrain": {"expert": "kanayama"}})
    with pytest.raises(ValueError, match=match):
        train(algo, spec, tmp_path / "run", env_id=env_id, verbose=0, progress_bar=False)
    assert not (tmp_path / "run").exists()


def test_a_law_experts_samples_are_its_corrections_of_the_prior_robot_by_robot():
    settings = Pretraining("kanayama", robots=3, steps=40)
    prior = LawPrior(law="nonlinear", scale=0.5)
    inputs, targets = expert_data(settings, ENV, ["ideal", "harsh"], prior, seed=7)
    assert inputs.shape == (2 * 3 * 40, 14) and targets.shape == (2 * 3 * 40, 2)
    # the same robots driven by the expert alone, in the run's env
    for g, preset in enumerate(["ideal", "harsh"]):
        env = UnicycleTrackingVectorEnv(3, autoreset_mode="same_step", conditions=preset, **ENV)
        expert = BASELINES["kanayama"].for_env(env, gains="tuned", conditions=preset)
        law = prior.bind_env(env).law
        obs, _ = env.reset(seed=7 + 10_000 * (g + 1))
        rows = slice(g * 120, (g + 1) * 120)
        x, y = [], []
        for _ in range(40):
            action, _ = expert.predict(obs)
            x.append(obs.copy())
            y.append(np.clip((action - law.predict(obs)[0]) / 0.5, -1, 1))
            obs = env.step(action)[0]
        np.testing.assert_array_equal(inputs[rows], np.concatenate(x))
        np.testing.assert_allclose(targets[rows], np.concatenate(y), rtol=0, atol=1e-6)
    assert np.abs(targets).max() <= 1.0 and np.abs(targets).std() > 0.01


def test_mpc_sees_its_horizon_and_the_network_its_own_observation_in_lockstep():
    # harsh conditions: localization noise and slip drawn alike in both envs
    settings = Pretraining("nmpc_aware", robots=2, steps=25)
    prior = LawPrior(law="nonlinear", gains="per_preset", scale=1.0, observe_preset=True)
    inputs, targets = expert_data(settings, ENV, "harsh", prior, seed=0)
    assert inputs.shape == (50, 14 + 3)  # the run's observation and the preset's one-hot
    np.testing.assert_array_equal(inputs[:, -3:], np.tile([0, 0, 1], (50, 1)))  # harsh
    without = expert_data(settings, ENV, "harsh", None, seed=0)
    # the expert's actions do not depend on the prior: the targets are its corrections
    law = prior.bind(
        UnicycleTrackingVectorEnv(1, conditions="harsh", **ENV).layout,
        UnicycleTrackingVectorEnv(1, conditions="harsh", **ENV).action_map, "harsh").law
    expected = np.clip(without[1] - law.predict(without[0])[0], -1, 1)
    np.testing.assert_allclose(targets, expected, atol=1e-6)


def _ppo(n_envs=2):
    spec = parse_hyperparams({"n_timesteps": 64, "n_envs": n_envs, "n_steps": 16,
                              "batch_size": 32, "normalize": True,
                              "policy_kwargs": "dict(net_arch=[32, 32])"})
    venv = make_sb3_vec_env(n_envs, "ideal", seed=0, **ENV)
    model, _ = _build_model("ppo", spec, venv, seed=0, resume=None, stats=None, tb_log=None)
    return model


def test_cloning_fits_the_mean_action_and_starts_the_statistics_at_the_data():
    inputs, targets = expert_data(Pretraining("kanayama", robots=4, steps=100), ENV, "ideal",
                                  seed=1)
    model = _ppo()
    log_std = model.policy.log_std.detach().clone()
    value = [p.detach().clone() for p in model.policy.value_net.parameters()]
    before = np.mean((model.predict(model.get_vec_normalize_env().normalize_obs(inputs),
                                    deterministic=True)[0] - targets) ** 2)
    mse = clone_expert(model, inputs, targets, Pretraining("kanayama", epochs=60,
                                                           batch_size=64), seed=0)
    norm = model.get_vec_normalize_env()
    np.testing.assert_allclose(norm.obs_rms.mean, inputs.mean(axis=0), rtol=1e-6)
    actions = model.predict(norm.normalize_obs(inputs), deterministic=True)[0]
    after = np.mean((actions - targets) ** 2)
    assert mse < 0.1 * targets.var(axis=0).sum() and after < 0.1 * before
    assert np.array_equal(model.policy.log_std.detach().numpy(), log_std.numpy())
    assert all(np.array_equal(p.detach().numpy(), q.numpy())
               for p, q in zip(model.policy.value_net.parameters(), value, strict=True))


@pytest.mark.slow(seconds=12)
def test_a_run_records_its_pretraining_and_counts_it_as_training_time(tmp_path):
    spec = parse_hyperparams({
        "n_timesteps": 256, "n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 1,
        "normalize": True, "policy_kwargs": "dict(net_arch=[16])",
        "prior": {"law": "nonlinear", "scale": 1.0}, "env_kwargs": {**ENV},
        "pretrain": {"expert": "kanayama", "robots": 2, "steps": 20, "epochs": 2}})
    config = train("ppo", spec, tmp_path / "run", verbose=0, progress_bar=False,
                   eval_freq=128, eval_episodes=1, time_to_beat=False, tensorboard=False)
    done = json.loads(Path(tmp_path / "run" / "config.json").read_text())
    assert done["pretrain"] == config["pretrain"]
    assert done["pretrain"]["samples"] == 2 * 20 and done["pretrain"]["expert"] == "kanayama"
    seconds = done["pretrain"]["seconds"]
    assert seconds > 0 and done["train_seconds"] >= seconds
    rows = (tmp_path / "run" / "evaluations.csv").read_text().splitlines()[1:]
    header = (tmp_path / "run" / "evaluations.csv").read_text().splitlines()[0].split(",")
    first = dict(zip(header, rows[0].split(","), strict=True))
    assert float(first["wall_seconds"]) >= seconds and float(first["train_seconds"]) >= seconds
