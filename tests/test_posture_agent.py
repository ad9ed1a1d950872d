"""The pretrained posture agent: committed with its record, trained on the posture
task, better than every posture law under harsh conditions, exportable to ONNX."""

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

AGENT = Path(__file__).resolve().parents[1] / "agents" / "pretrained" / "ppo_posture"


def test_posture_agent_is_committed_with_its_record():
    for f in ("best_model.zip", "best_model_vecnormalize.pkl", "config.json",
              "evaluations.csv"):
        assert (AGENT / f).is_file(), f
    config = json.loads((AGENT / "config.json").read_text())
    assert config["algo"] == "ppo" and config["env_id"] == POSTURE_ENV_ID
    assert "--task posture" in config["command"]
    assert 0 < config["train_seconds"] <= 20 * 60 + 30
    assert load_agent(AGENT).env_id == POSTURE_ENV_ID


def test_posture_agent_beats_the_laws_under_harsh_conditions():
    agent = load_agent(AGENT)
    sc = PostureScenario("any/harsh", "any", "harsh", episodes=32)
    rate = {}
    for name, policy in {"agent": agent, **posture_baseline_factories(
            list(POSTURE_LAWS))}.items():
        metrics, _ = run_posture_episodes(policy, sc, seed=500)  # seeds of neither report
        rate[name] = np.mean([m["success"] for m in metrics])
    assert rate["agent"] >= 0.25
    assert all(rate["agent"] > rate[law] for law in POSTURE_LAWS), rate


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
