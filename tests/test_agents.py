"""Pretrained agents: they load, evaluate through the harness, and track."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym import UnicycleTrackingVectorEnv  # noqa: E402
from wmr_gym.evaluation import Scenario, baseline_factories, run_episodes  # noqa: E402
from wmr_gym.evaluation.harness import scenario_env_kwargs  # noqa: E402
from wmr_gym.sb3 import load_agent  # noqa: E402

PRETRAINED = Path(__file__).resolve().parents[1] / "agents" / "pretrained"
AGENTS = ("ppo", "sac")


@pytest.mark.parametrize("name", AGENTS)
def test_pretrained_agent_is_committed_with_its_record(name):
    folder = PRETRAINED / name
    for f in ("best_model.zip", "best_model_vecnormalize.pkl", "config.json",
              "evaluations.csv"):
        assert (folder / f).is_file(), f
    config = json.loads((folder / "config.json").read_text())
    assert config["algo"] == name
    assert "agents/train.py" in config["command"]
    assert 0 < config["train_seconds"] <= 20 * 60 + 30  # the 20-minute budget
    assert config["trained_timesteps"] > 0
    assert sum(p.stat().st_size for p in folder.iterdir()) < 10 * 2**20


@pytest.mark.parametrize("name", AGENTS)
def test_pretrained_agent_tracks_through_the_harness(name):
    agent = load_agent(PRETRAINED / name)
    sc = Scenario("fig8", "figure_eight", "realistic", "large", episodes=4, duration=15.0)
    metrics, traces = run_episodes(agent, sc, seed=123)
    open_loop, _ = run_episodes(baseline_factories(["feedforward"])["feedforward"], sc, seed=123)
    assert all(m["success"] for m in metrics)
    # from 0.5-2 m away the agent closes in on the reference; open loop drifts off
    assert np.median([m["final_error"] for m in metrics]) < 0.15
    assert np.median([m["final_error"] for m in open_loop]) > 1.0
    assert (np.median([m["position_rmse"] for m in metrics])
            < 0.3 * np.median([m["position_rmse"] for m in open_loop]))
    assert np.isfinite(traces[0].pose).all()


def test_agent_env_options_and_mismatch_errors():
    agent = load_agent(PRETRAINED / "ppo")
    sc = Scenario("line", "line", "ideal")
    kwargs = scenario_env_kwargs(agent, sc)
    assert kwargs["observation"] == agent.env_kwargs["observation"]
    assert kwargs["trajectory"] == "line" and kwargs["conditions"] == "ideal"
    with pytest.raises(ValueError, match="trained on observations"):
        agent(UnicycleTrackingVectorEnv(2), sc)  # default observation: 5 entries

    class Cheater:
        env_kwargs = {"conditions": "ideal"}

    with pytest.raises(ValueError, match="belong to the scenario"):
        scenario_env_kwargs(Cheater(), sc)


def test_missing_agent_files_raise():
    with pytest.raises(FileNotFoundError, match="config.json"):
        load_agent(PRETRAINED / "nope")
    with pytest.raises(FileNotFoundError, match="no such model"):
        load_agent(PRETRAINED / "ppo", model="missing")


@pytest.mark.slow
def test_evaluate_script_writes_the_comparison(tmp_path):
    import subprocess
    import sys

    root = PRETRAINED.parents[1]
    res = subprocess.run([sys.executable, str(root / "agents" / "evaluate.py"),
                          str(PRETRAINED / "ppo"), "--suites", "caveats", "--policies",
                          "nonlinear", "--no-progress", "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "r" / "report.md").read_text()
    assert "| ppo |" in text and "| nonlinear |" in text and "`ppo`" in text
    config = json.loads((tmp_path / "r" / "config.json").read_text())
    assert config["policies"]["ppo"]["env_kwargs"]["action_mode"] == "residual"
    bad = subprocess.run([sys.executable, str(root / "agents" / "evaluate.py"),
                          str(tmp_path / "missing"), "--out", str(tmp_path / "r2")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "config.json" in bad.stderr


def test_agent_comparison_ratios():
    from wmr_gym.evaluation.report import agent_comparison

    rows = [{"conditions": "harsh", "policy": p, "position_rmse": v}
            for p, vals in {"a": [0.2, 0.2, 0.2], "b": [0.4, 0.4, 0.4], "rl": [0.1, 0.1, 0.1]
                            }.items() for v in vals]
    (c,) = agent_comparison(rows, ["rl"], ["a", "b"])
    assert c["best_baseline"] == "a" and c["ratio"] == pytest.approx(0.5) and c["beats_all"]


def test_committed_models_hold_no_path_of_the_machine_that_trained_them():
    import zipfile

    root = PRETRAINED.parent
    zips = sorted([*root.glob("pretrained/*/best_model.zip"), *root.glob("ablations/*/*.zip")])
    assert len(zips) >= 6
    for path in zips:
        with zipfile.ZipFile(path) as zf:
            log = json.loads(zf.read("data")).get("tensorboard_log")
            assert log is None or not Path(log).is_absolute(), (path, log)
            text = zf.read("data").decode()
        assert "/home/" not in text and "/work/" not in text and "/tmp/" not in text, path
