"""Residual learning on a law: the prior's settings, its action, and training and
evaluation applying the same law."""

import gymnasium as gym
import numpy as np
import pytest

from wmr_gym import ENV_ID
from wmr_gym.controllers import KanayamaController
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
    ({"law": "kanayama", "scale": 0.0}, "LawPrior.scale"),
    ({"law": "kanayama", "scale": 3.0}, "LawPrior.scale"),
    ({"law": "kanayama", "scale": True}, "LawPrior.scale"),
    ({"law": "kanayama", "gain": "harsh"}, "unknown field"),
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
    with pytest.raises(RuntimeError, match="call agent\\(env\\) first"):
        agent.predict(np.zeros(env.observation_space.shape, np.float32))
    sc = Scenario("figure_eight/harsh/large", "figure_eight", "harsh", "large", episodes=3)

    def law(venv, scenario):
        return KanayamaController.for_env(venv, gains="tuned", conditions="harsh")

    law.env_kwargs = {k: OPTS[k] for k in ("observation", "action_mode")}
    ours = [m["position_rmse"] for m in run_batch(agent, sc, seed=5)[0]]
    theirs = [m["position_rmse"] for m in run_batch(law, sc, seed=5)[0]]
    # the agent's law sees the float32 observation, as in training; the law's own row too
    np.testing.assert_allclose(ours, theirs, rtol=1e-6)


def test_training_wrapper_applies_the_same_law_row_by_row():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3 import make_sb3_vec_env
    from wmr_gym.sb3.prior import PriorVecEnv

    prior = LawPrior("kanayama", gains="realistic", scale=0.5)
    kwargs = {k: v for k, v in OPTS.items() if k != "conditions"}
    wrapped = PriorVecEnv(make_sb3_vec_env(6, ["ideal", "harsh"], seed=2, **kwargs), prior)
    plain = make_sb3_vec_env(6, ["ideal", "harsh"], seed=2, **kwargs)
    laws = [prior.controller(g) for g in plain.groups]
    obs, ref = wrapped.reset(), plain.reset()
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-1, 1, (6, 2)).astype(np.float32)
        law_a = np.concatenate([law.predict(ref[rows])[0]
                                for law, rows in zip(laws, plain._slices, strict=True)])
        obs, *_ = wrapped.step(a)
        ref, *_ = plain.step(combine_actions(law_a, a, 0.5))
        np.testing.assert_array_equal(obs, ref)


def test_an_agent_with_a_prior_is_not_exported_to_onnx(tmp_path):
    pytest.importorskip("onnx")
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.sb3.export import export_onnx

    agent = Agent(_Zero(7), env_kwargs=OPTS, prior=LawPrior("kanayama"), name="residual")
    with pytest.raises(ValueError, match="corrects the law kanayama"):
        export_onnx(agent, tmp_path / "a.onnx")
    assert not (tmp_path / "a.onnx").exists()
