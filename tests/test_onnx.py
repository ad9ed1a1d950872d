"""Exported agents: ONNX actions equal the SB3 model's, without torch at run time."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("onnxruntime")
pytest.importorskip("onnx")

from wmr_gym.controllers.onnx_policy import OnnxPolicy  # noqa: E402
from wmr_gym.evaluation import Scenario, run_episodes  # noqa: E402
from wmr_gym.sb3 import load_agent, make_sb3_vec_env  # noqa: E402
from wmr_gym.sb3.export import export_onnx  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _observations(agent, n=128):
    """Observations of the agent's env under harsh conditions, and its robots (for the
    law of an agent with a prior: harsh gains where they are per preset)."""
    env = make_sb3_vec_env(n, conditions="harsh", seed=5, **agent.env_kwargs)
    rng = np.random.default_rng(0)
    obs = [env.reset()]
    for _ in range(4):
        obs.append(env.step(rng.uniform(-1, 1, (n, 2)).astype(np.float32))[0])
    return np.concatenate(obs), env.groups[0]


@pytest.mark.parametrize("name", ["ppo_s0", "sac_s0"])
def test_onnx_actions_equal_the_sb3_model(tmp_path, name):
    agent = load_agent(ROOT / "agents" / "pretrained" / name)
    obs, robots = _observations(agent)
    policy = OnnxPolicy(export_onnx(agent, tmp_path / f"{name}.onnx"))(robots)
    np.testing.assert_allclose(policy.predict(obs)[0], agent(robots).predict(obs)[0],
                               atol=1e-5)
    assert (policy.prior is not None) == (agent.prior is not None)
    single, _ = policy.predict(obs[0])
    assert single.shape == (2,) and np.all(np.abs(single) <= 1)
    assert policy.name == name and policy.env_kwargs == agent.env_kwargs


def test_onnx_policy_runs_in_the_harness_like_the_agent(tmp_path):
    agent = load_agent(ROOT / "agents" / "pretrained" / "ppo_s0")
    policy = OnnxPolicy(export_onnx(agent, tmp_path / "ppo.onnx"))
    sc = Scenario("fig8", "figure_eight", "realistic", "small", episodes=4, duration=5.0)
    ours, _ = run_episodes(policy, sc)
    theirs, _ = run_episodes(agent, sc)
    # closed loop: float32 differences of 1e-7 in the actions may grow, but not much here
    np.testing.assert_allclose([m["position_rmse"] for m in ours],
                               [m["position_rmse"] for m in theirs], rtol=1e-3)


def test_runs_without_torch(tmp_path):
    agent = load_agent(ROOT / "agents" / "pretrained" / "ppo_s0")
    path = export_onnx(agent, tmp_path / "ppo.onnx")
    obs, robots = _observations(agent, 8)
    np.save(tmp_path / "obs.npy", obs)
    np.save(tmp_path / "ref.npy", agent(robots).predict(obs)[0])
    script = (
        "import sys, numpy as np\n"
        "sys.modules['torch'] = None  # any import of torch fails\n"
        "sys.modules['stable_baselines3'] = None\n"
        "import gymnasium as gym, wmr_gym\n"
        "from wmr_gym.controllers.onnx_policy import OnnxPolicy\n"
        f"env = gym.make(wmr_gym.ENV_ID, conditions='harsh', **{agent.env_kwargs!r})\n"
        f"p = OnnxPolicy({str(path)!r})(env)  # its prior's law, if any, in numpy\n"
        f"a = p.predict(np.load({str(tmp_path / 'obs.npy')!r}))[0]\n"
        f"assert np.allclose(a, np.load({str(tmp_path / 'ref.npy')!r}), atol=1e-5)\n"
        "print('ok')\n")
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr[-2000:]


def test_bad_files_and_observations_are_named(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="bad.onnx: not a loadable ONNX model"):
        OnnxPolicy(bad)
    with pytest.raises(FileNotFoundError, match="no ONNX file"):
        OnnxPolicy(tmp_path / "missing.onnx")
    agent = load_agent(ROOT / "agents" / "pretrained" / "sac_s0")
    policy = OnnxPolicy(export_onnx(agent, tmp_path / "sac.onnx"))
    with pytest.raises(ValueError, match="observation: expected"):
        policy.predict(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError, match=".onnx"):
        export_onnx(agent, tmp_path / "sac.zip")


@pytest.mark.slow
def test_export_command_checks_the_actions(tmp_path):
    out = tmp_path / "ppo.onnx"
    res = subprocess.run([sys.executable, "-m", "wmr_gym.cli", "export",
                          str(ROOT / "agents" / "pretrained" / "ppo_s0"), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "actions equal the SB3 model's" in res.stdout and out.is_file()


def test_the_report_exports_the_first_run_of_each_tracking_algorithm(tmp_path):
    from wmr_gym.cli import _onnx_exports

    names = ("ppo_s0", "ppo_s1", "sac_s0", "ppo_posture_s0")
    agents = {n: load_agent(ROOT / "agents" / "pretrained" / n) for n in names}
    exports = _onnx_exports({**agents, "point_b": object()}, tmp_path)
    assert list(exports) == ["ppo_s0 (ONNX)", "sac_s0 (ONNX)"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ppo_s0.onnx", "sac_s0.onnx"]
