"""A new policy started at the zero action: the layers zeroed, its actions, its law."""

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym.controllers.agent import Agent  # noqa: E402
from wmr_gym.controllers.prior import LawPrior  # noqa: E402
from wmr_gym.evaluation.harness import baseline_factories  # noqa: E402
from wmr_gym.evaluation.runner import run_batch  # noqa: E402
from wmr_gym.evaluation.scenarios import selection_scenarios  # noqa: E402
from wmr_gym.sb3.action_head import mean_action_layers  # noqa: E402
from wmr_gym.sb3.hyperparams import parse_hyperparams  # noqa: E402
from wmr_gym.sb3.prior import PriorVecEnv  # noqa: E402
from wmr_gym.sb3.training import _build_model  # noqa: E402
from wmr_gym.sb3.vec_env import make_sb3_vec_env  # noqa: E402

SMALL = {"ppo": {"n_steps": 16, "batch_size": 32, "n_epochs": 1},
         "sac": {"learning_starts": 0, "batch_size": 8, "buffer_size": 100},
         "td3": {"learning_starts": 0, "batch_size": 8, "buffer_size": 100}}
ENV = {"action_mode": "absolute", "observation": {"preview_steps": 1}}


def _model(algo, zero, prior=None, n_envs=2):
    spec = parse_hyperparams({"n_timesteps": 64, "n_envs": n_envs, "zero_action_init": zero,
                              "policy_kwargs": "dict(net_arch=[16, 16])", **SMALL[algo]})
    venv = make_sb3_vec_env(n_envs, "harsh", seed=0, **ENV)
    if prior is not None:
        venv = PriorVecEnv(venv, prior)
    model, _ = _build_model(algo, spec, venv, seed=0, resume=None, stats=None, tb_log=None)
    return model


@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_a_zeroed_head_acts_zero_for_every_observation(algo):
    obs = np.random.default_rng(1).normal(size=(32, 8)).astype(np.float32)
    model = _model(algo, zero=True)
    layers = mean_action_layers(model)
    assert len(layers) == (2 if algo == "td3" else 1)  # TD3's target actor too
    assert all(not layer.weight.any() and not layer.bias.any() for layer in layers)
    action, _ = model.predict(obs, deterministic=True)
    assert action.shape == (32, 2) and not action.any()
    if algo == "td3":
        import torch

        with torch.no_grad():
            assert not model.policy.actor_target(torch.as_tensor(obs)).any()
    # without the option the same seed starts with a small random action
    assert _model(algo, zero=False).predict(obs, deterministic=True)[0].any()


def test_the_zeroed_head_learns_from_the_first_update():
    model = _model("ppo", zero=True)
    log_std = model.policy.log_std.detach().clone()  # exploration is left as it was
    assert np.allclose(log_std.numpy(), 0.0)
    model.learn(32)  # one rollout of 2 x 16 steps, one epoch
    assert mean_action_layers(model)[0].weight.any()


def test_an_untrained_zeroed_agent_drives_exactly_as_its_law():
    prior = LawPrior("nonlinear", scale=1.0)
    model = _model("ppo", zero=True, prior=prior)
    agent = Agent(model, None, ENV, name="zeroed", prior=prior)
    law = baseline_factories(["nonlinear"])["nonlinear"]
    for scenario in selection_scenarios("harsh", episodes=2)[:2]:
        got, _ = run_batch(agent, scenario, seed=10_000)
        want, _ = run_batch(law, scenario, seed=10_000)
        assert [m["position_rmse"] for m in got] == [m["position_rmse"] for m in want]


def test_zero_action_init_must_be_a_bool():
    assert parse_hyperparams({"n_timesteps": 10}).zero_action_init is False
    assert parse_hyperparams({"n_timesteps": 10, "zero_action_init": True}).zero_action_init
    for bad in ("yes", 1, None):
        with pytest.raises(ValueError, match="zero_action_init: must be true or false"):
            parse_hyperparams({"n_timesteps": 10, "zero_action_init": bad})
