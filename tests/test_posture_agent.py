"""The pretrained posture agents: committed with their record, trained on the posture
task as residuals on the two-direction polar law with its tuned gains, reaching the goals
the law reaches and holding the best law's success under harsh conditions, exportable to
ONNX."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym import POSTURE_ENV_ID  # noqa: E402
from wmr_gym.evaluation.posture import (  # noqa: E402
    POSTURE_LAWS,
    POSTURE_TUNED_LAWS,
    PostureScenario,
    posture_baseline_factories,
    run_posture_episodes,
)
from wmr_gym.sb3 import load_agent  # noqa: E402

AGENT = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_posture_s0"


def test_posture_agent_is_committed_with_its_record():
    for f in ("best_model.zip", "best_model_vecnormalize.pkl", "config.json",
              "evaluations.csv"):
        assert (AGENT / f).is_file(), f
    config = json.loads((AGENT / "config.json").read_text())
    assert config["algo"] == "ppo" and config["env_id"] == POSTURE_ENV_ID
    assert "--task posture" in config["command"]
    assert 0 < config["train_seconds"] <= 5 * 60 + 30  # a 4-minute budget
    assert load_agent(AGENT).env_id == POSTURE_ENV_ID
    assert len(list(AGENT.parent.glob("ppo_posture_s[0-9]*"))) >= 3  # seeds, pooled


def test_posture_agent_reaches_every_family_of_goals_without_heavy_noise():
    agent = load_agent(AGENT)
    assert agent.prior is not None and agent.prior.law == "polar_2dir"
    assert agent.prior.gains == "per_preset"  # the tuned law of each robot's preset
    for goals in ("any", "behind", "lateral", "rotation"):  # lateral: parallel parking
        for conditions in ("ideal", "realistic"):
            sc = PostureScenario(f"{goals}/{conditions}", goals, conditions, episodes=20)
            metrics, _ = run_posture_episodes(agent, sc, seed=500)  # seeds of neither report
            assert np.mean([m["success"] for m in metrics]) >= 0.95, sc.name


def test_posture_agents_hold_the_best_laws_success_under_harsh_conditions():
    seeds = sorted(AGENT.parent.glob("ppo_posture_s[0-9]*"))
    policies = {"agents": [load_agent(run) for run in seeds],
                **{name: [law] for name, law in posture_baseline_factories(
                    [*POSTURE_LAWS, *POSTURE_TUNED_LAWS]).items()}}
    rate = {}
    for name, runs in policies.items():  # every family, 32 episodes each, runs pooled
        success = [m["success"] for run in runs for goals in ("any", "behind", "lateral",
                                                              "rotation")
                   for m in run_posture_episodes(run, PostureScenario(
                       f"{goals}/harsh", goals, "harsh", episodes=32), seed=500)[0]]
        rate[name] = np.mean(success)
    # measured here: 92.7 % for the three seeds pooled (93.0, 89.1, 96.1 %), 91.4 % for
    # the best law (polar_tuned); two episodes of 128 of slack for another CPU's rounding
    best = max(v for k, v in rate.items() if k != "agents")
    assert rate["agents"] >= best - 2 / 128, rate


def test_posture_agent_exports_to_onnx(tmp_path):
    pytest.importorskip("onnxruntime")
    from wmr_gym.controllers.onnx_policy import OnnxPolicy
    from wmr_gym.sb3.export import export_onnx

    agent = load_agent(AGENT)
    policy = OnnxPolicy(export_onnx(agent, tmp_path / "posture.onnx"))
    assert policy.env_id == POSTURE_ENV_ID
    sc = PostureScenario("any/realistic", "any", "realistic", episodes=4, duration=5.0)
    onnx_metrics, _ = run_posture_episodes(policy, sc, seed=7)
    torch_metrics, _ = run_posture_episodes(agent, sc, seed=7)
    for a, b in zip(onnx_metrics, torch_metrics, strict=True):
        assert a["path_length"] == pytest.approx(b["path_length"], rel=1e-3, abs=1e-4)
