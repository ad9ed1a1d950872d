"""The pretrained posture agents: committed with their record, trained on the posture
task as residuals on the two-direction polar law, reaching the goals the law reaches,
exportable to ONNX."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym import POSTURE_ENV_ID  # noqa: E402
from wmr_gym.evaluation.posture import (  # noqa: E402
    POSTURE_LAWS,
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
    for goals in ("any", "behind", "lateral", "rotation"):  # lateral: parallel parking
        for conditions in ("ideal", "realistic"):
            sc = PostureScenario(f"{goals}/{conditions}", goals, conditions, episodes=20)
            metrics, _ = run_posture_episodes(agent, sc, seed=500)  # seeds of neither report
            assert np.mean([m["success"] for m in metrics]) >= 0.95, sc.name


def test_posture_agent_holds_its_laws_success_under_harsh_conditions():
    agent = load_agent(AGENT)
    sc = PostureScenario("any/harsh", "any", "harsh", episodes=32)
    rate = {}
    for name, policy in {"agent": agent, **posture_baseline_factories(
            list(POSTURE_LAWS))}.items():
        metrics, _ = run_posture_episodes(policy, sc, seed=500)
        rate[name] = np.mean([m["success"] for m in metrics])
    # measured here: 3 of 32 for the agent and for polar_2dir (no law reaches more);
    # one episode of slack for another CPU's rounding in the closed loop
    assert rate["agent"] >= rate["polar_2dir"] - 1 / 32, rate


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
