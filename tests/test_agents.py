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
#: One run of each tracking algorithm (the seed sweep's runs, ``<algo>_s<seed>``).
AGENTS = ("ppo_s0", "sac_s0", "td3_s0")
#: Every committed tracking run of a seed sweep (the posture runs are trained apart).
SEED_RUNS = sorted(p.name for p in PRETRAINED.glob("*_s[0-9]*")
                   if "posture" not in p.name)


@pytest.mark.parametrize("name", AGENTS)
def test_pretrained_agent_is_committed_with_its_record(name):
    folder = PRETRAINED / name
    for f in ("best_model.zip", "best_model_vecnormalize.pkl", "config.json",
              "evaluations.csv"):
        assert (folder / f).is_file(), f
    config = json.loads((folder / "config.json").read_text())
    assert config["algo"] == name.split("_s")[0]
    assert "agents/train.py" in config["command"] or "sweep seeds" in config["command"]
    assert 0 < config["train_seconds"] <= 20 * 60 + 30  # the 20-minute budget
    assert config["trained_timesteps"] > 0
    assert sum(p.stat().st_size for p in folder.iterdir()) < 10 * 2**20


def test_the_seed_sweep_is_committed_whole_with_one_protocol():
    from collections import Counter

    from wmr_gym.evaluation.harness import policy_group

    counts = Counter(policy_group(n) for n in SEED_RUNS)
    assert counts["ppo"] >= 5 and counts["sac"] >= 3 and counts["td3"] >= 3, counts
    protocols = {}
    for name in SEED_RUNS:
        config = json.loads((PRETRAINED / name / "config.json").read_text())
        algo, seed = name.rsplit("_s", 1)
        assert config["algo"] == algo and config["seed"] == int(seed)
        assert "wmr-gym sweep seeds" in config["command"]
        # within a budget of 20 minutes or the file's steps, reverse references included
        assert config["train_seconds"] <= 20 * 60 + 30
        assert config["trained_timesteps"] >= config["n_timesteps"] or \
            config["stopped_by_time_budget"]
        env = config["env_kwargs"]
        assert env["trajectory"] == "random" and env["trajectory_kwargs"]["reverse_prob"] > 0
        assert "torch" in config["versions"] and "stable_baselines3" in config["versions"]
        # one protocol for every seed of an algorithm: its file, its sweep's command
        protocol = (json.dumps(config["hyperparams"], sort_keys=True), config["command"],
                    json.dumps(config.get("prior"), sort_keys=True))
        assert protocols.setdefault(algo, protocol) == protocol, name
    # PPO corrects the nonlinear law on every preset; SAC and TD3 the feedforward on two
    ppo = json.loads((PRETRAINED / "ppo_s0" / "config.json").read_text())
    assert ppo["env_kwargs"]["conditions"] == ["ideal", "realistic", "harsh"]
    gain_values = ppo["prior"].pop("gain_values")  # the gains it was trained with, kept
    assert ppo["prior"] == {"law": "nonlinear", "scale": 1.0, "observe_preset": False,
                            "gains": {"ideal": "ideal", "realistic": "realistic", "harsh": None}}
    assert sorted(gain_values) == ["ideal", "realistic"]  # the default gains under harsh
    # with the committed file's smoothness term
    assert ppo["env_kwargs"]["reward"] == {"smoothness_weight": 0.3, "smoothness_scale": 0.5}
    sac = json.loads((PRETRAINED / "sac_s0" / "config.json").read_text())
    assert sac["env_kwargs"]["conditions"] == ["realistic", "harsh"] and not sac.get("prior")


@pytest.mark.parametrize("name", AGENTS)
def test_pretrained_agent_tracks_through_the_harness(name):
    agent = load_agent(PRETRAINED / name)
    sc = Scenario("fig8", "figure_eight", "realistic", "large", episodes=4, duration=15.0)
    metrics, traces = run_episodes(agent, sc, seed=123)
    open_loop, _ = run_episodes(baseline_factories(["feedforward"])["feedforward"], sc, seed=123)
    # PPO keeps every track; the off-policy runs, with 20-30x fewer env steps in the
    # same 20 minutes, are looser (sac_s0 loses one of these four episodes)
    kept, final, share = (1.0, 0.15, 0.3) if name.startswith("ppo") else (0.75, 0.25, 0.4)
    assert np.mean([m["success"] for m in metrics]) >= kept
    # from 0.5-2 m away the agent closes in on the reference; open loop drifts off
    assert np.median([m["final_error"] for m in metrics]) < final
    assert np.median([m["final_error"] for m in open_loop]) > 1.0
    assert (np.median([m["position_rmse"] for m in metrics])
            < share * np.median([m["position_rmse"] for m in open_loop]))
    assert np.isfinite(traces[0].pose).all()


@pytest.mark.parametrize("name", [*AGENTS, "ppo_posture_s0"])
def test_deterministic_actions_are_those_of_sb3s_predict_bit_for_bit(name):
    # Agent.predict skips model.predict's per-call checks (a speed trick): the same
    # actions, bit for bit, in or out of the policy's training mode
    import gymnasium as gym

    agent = load_agent(PRETRAINED / name)
    venv = gym.make_vec(agent.env_id, num_envs=32, vectorization_mode="vector_entry_point",
                        conditions="harsh", **agent.env_kwargs)
    policy = agent(venv)
    obs, _ = venv.reset(seed=4)

    def plain(observation):
        net_obs = policy.bound.network_input(observation) if policy.bound else observation
        action, _ = agent.model.predict(agent.normalize(net_obs), deterministic=True)
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        return policy.bound.correct(observation, action) if policy.bound else action

    for step in range(5):
        expected = plain(obs)
        agent.model.policy.set_training_mode(step % 2 == 0)
        action, _ = policy.predict(obs)
        np.testing.assert_array_equal(action, expected)
        assert not agent.model.policy.training
        obs, *_ = venv.step(action)
    # one observation (a batch of one: torch's kernels for one row round otherwise)
    single, _ = policy.predict(obs[0])
    assert single.shape == (2,)
    np.testing.assert_array_equal(single, plain(obs[0]))


@pytest.mark.parametrize("name", ["ppo_s0", "ppo_posture_s0"])
def test_copies_bound_to_other_envs_decide_together_as_each_alone(name):
    # one network call for the rows of several envs, each copy with its own prior's
    # gains (one preset per env): each copy's actions, up to torch's last bits
    import gymnasium as gym

    agent = load_agent(PRETRAINED / name)
    envs = [gym.make_vec(agent.env_id, num_envs=n, vectorization_mode="vector_entry_point",
                         conditions=c, **agent.env_kwargs)
            for n, c in ((8, "ideal"), (3, "realistic"), (16, "harsh"))]
    copies = [agent(env) for env in envs]
    observations = [env.reset(seed=i)[0] for i, env in enumerate(envs)]
    together = type(agent).predict_together(copies, observations)
    for copy, obs, actions in zip(copies, observations, together, strict=True):
        np.testing.assert_allclose(actions, copy.predict(obs)[0], rtol=0, atol=1e-6)
    assert type(agent).predict_together([copies[0], load_agent(PRETRAINED / name)(envs[1])],
                                        observations[:2]) is None  # two models


def test_evaluating_scenarios_side_by_side_is_evaluating_each(monkeypatch):
    from wmr_gym.evaluation import run_batch, run_batches

    agent = load_agent(PRETRAINED / "ppo_s0")
    scenarios = [Scenario(f"s{i}", fam, c, init, episodes=n, duration=d)
                 for i, (fam, c, init, n, d) in enumerate([
                     ("figure_eight", "ideal", "small", 4, 3.0),
                     ("square", "harsh", "large", 2, 5.0),
                     ("spline", "realistic", "large", 3, 4.0)])]
    calls = []
    together = type(agent).predict_together

    def counted(copies, observations):
        calls.append(len(copies))
        return together(copies, observations)

    monkeypatch.setattr(type(agent), "predict_together", staticmethod(counted))
    side_by_side = run_batches(agent, scenarios, seed=5)
    # one call per step for the scenarios still running while two or more run (the
    # last one alone decides as it would alone)
    steps = [max(len(t.pose) - 1 for t in traces) for _, traces in side_by_side]
    running = [sum(n > k for n in steps) for k in range(max(steps))]
    assert calls == [c for c in running if c >= 2] and calls[0] == 3
    for sc, (metrics, traces) in zip(scenarios, side_by_side, strict=True):
        alone, _ = run_batch(agent, sc, seed=5)
        assert len(metrics) == sc.episodes == len(traces)
        for m, a in zip(metrics, alone, strict=True):
            for key in ("position_rmse", "heading_rmse", "effort", "smoothness"):
                assert m[key] == pytest.approx(a[key], rel=1e-5, abs=1e-9), (sc.name, key)
            assert m["success"] == a["success"]


def test_agent_env_options_and_mismatch_errors():
    agent = load_agent(PRETRAINED / "ppo_s0")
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
        load_agent(PRETRAINED / "ppo_s0", model="missing")


@pytest.mark.slow(seconds=26)
def test_evaluate_script_writes_the_comparison(tmp_path):
    import subprocess
    import sys

    root = PRETRAINED.parents[1]
    res = subprocess.run([sys.executable, str(root / "agents" / "evaluate.py"),
                          str(PRETRAINED / "ppo_s0"), "--suites", "caveats", "--policies",
                          "nonlinear", "--no-progress", "--out", str(tmp_path / "r")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "r" / "report.md").read_text()
    assert "| ppo |" in text and "| nonlinear |" in text and "`ppo`" in text
    config = json.loads((tmp_path / "r" / "config.json").read_text())
    # the agent's own options: absolute actions, corrected from its law's
    assert config["policies"]["ppo_s0"]["env_kwargs"]["action_mode"] == "absolute"
    bad = subprocess.run([sys.executable, str(root / "agents" / "evaluate.py"),
                          str(tmp_path / "missing"), "--out", str(tmp_path / "r2")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "config.json" in bad.stderr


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
    configs = sorted(root.glob("*/*/config.json"))
    assert len(configs) >= 6
    for path in configs:
        text = path.read_text()
        assert "/home/" not in text and "/work/" not in text and "/tmp/" not in text, path
