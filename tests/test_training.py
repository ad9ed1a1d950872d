"""Training script: tiny runs of each algorithm, resume, rl-zoo3 command, hyperparameter files."""

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

pytestmark = pytest.mark.slow  # every test here trains or runs a script

from wmr_gym.sb3 import load_agent  # noqa: E402
from wmr_gym.sb3.hyperparams import linear_schedule, parse_hyperparams, read_hyperparams  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ROOT / "agents" / "train.py"
ENV_ID = "wmr_gym/UnicycleTracking-v0"
#: Two PPO rollouts of 4 x 32 steps, evaluated after each (the last evaluation is the final
#: one: a run ends with one unless its last periodic one fell on its last step).
TINY = ["--n-timesteps", "256", "--n-envs", "4", "--eval-freq", "128", "--eval-episodes", "1",
        "--no-progress", "--no-time-to-beat"]  # tests/test_time_to_beat.py runs that part
#: One training preset instead of the file's three (a third of the held-out scenarios);
#: the resume test trains on a mixture of two.
ONE = ["--conditions", "realistic"]
#: The committed PPO recipe's prior gains (agents/hyperparams/ppo.yml): each preset's tuned
#: gains, the defaults under harsh conditions.
RECIPE_GAINS = {"ideal": "ideal", "realistic": "realistic", "harsh": None}
FAST = {"ppo": ["n_steps:32", "batch_size:64", "n_epochs:2"],
        "sac": ["learning_starts:100", "batch_size:32", "buffer_size:1000"],
        "td3": ["learning_starts:100", "batch_size:32", "buffer_size:1000"]}


def _run(args, cwd):
    proc = subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    return proc.stdout


@pytest.mark.slow(seconds=24)
@pytest.mark.parametrize("algo,mode", [("ppo", "residual"), ("sac", "absolute"),
                                       ("td3", "residual")])
def test_tiny_training_run_writes_a_loadable_agent(tmp_path, algo, mode):
    out = tmp_path / algo
    tensorboard = algo == "ppo"
    _run([str(TRAIN), "--algo", algo, "--out", str(out), "--action-mode", mode, *TINY, *ONE,
          *([] if tensorboard else ["--no-tensorboard"]), "--hyperparams", *FAST[algo]],
         tmp_path)
    assert bool(list(out.glob("tb/*/events.out.tfevents.*"))) == tensorboard
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip",
                 "best_model_vecnormalize.pkl", "evaluations.csv", "config.json"):
        assert (out / name).is_file(), name
    assert list((out / "checkpoints").glob("rl_model_*_steps.zip"))
    config = json.loads((out / "config.json").read_text())
    assert config["algo"] == algo and config["trained_timesteps"] >= 256
    assert config["env_kwargs"]["action_mode"] == mode
    assert config["hyperparams"]["n_envs"] == 4 and config["train_seconds"] > 0
    assert config["law_reference"] == {} and "time_to_targets" not in config
    if algo == "ppo":  # the run records its law's gains: a later retune leaves it as trained
        from wmr_gym.controllers.gains import tuned_gains

        prior = config["prior"]  # the committed recipe: tuned gains but for harsh conditions
        assert prior["gains"] == RECIPE_GAINS and prior["gain_values"] == {
            p: tuned_gains(prior["law"], p) for p in ("ideal", "realistic")}
    evals = (out / "evaluations.csv").read_text().splitlines()
    assert set(evals[0].split(",")) >= {"timesteps", "position_rmse_median", "score"}
    assert len(evals) >= 3
    with zipfile.ZipFile(out / "best_model.zip") as zf:  # no path of this machine inside
        assert json.loads(zf.read("data"))["tensorboard_log"] is None
    agent = load_agent(out)
    assert agent.env_kwargs["action_mode"] == mode
    env = gym.make(ENV_ID, **agent.env_kwargs)  # a PPO agent's prior law is built for it
    obs = np.stack([env.reset(seed=k)[0] for k in range(3)])
    action, _ = agent(env).predict(obs)
    assert action.shape == (3, 2) and np.all(np.abs(action) <= 1)


@pytest.mark.slow(seconds=33)
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_resume_continues_from_a_checkpoint(tmp_path, algo):
    out = tmp_path / algo
    # a mixture of two presets (the resume of a mixture's run), evaluated at the end only
    args = [str(TRAIN), "--algo", algo, "--out", str(out), *TINY, "--n-timesteps", "512",
            "--no-tensorboard", "--checkpoint-freq", "128", "--eval-freq", "512",
            "--conditions", "realistic", "harsh", "--hyperparams", *FAST[algo]]
    _run(args, tmp_path)
    checkpoint = sorted((out / "checkpoints").glob("rl_model_*_steps.zip"),
                        key=lambda p: int(p.stem.split("_")[2]))[0]
    done = int(checkpoint.stem.split("_")[2])
    if algo == "sac":  # off-policy checkpoints keep the replay buffer
        assert (checkpoint.parent / checkpoint.name.replace("rl_model_", "rl_model_replay_buffer_")
                .replace(".zip", ".pkl")).is_file()
    # a checkpoint loads as an agent with its own normalization statistics
    assert load_agent(out, f"checkpoints/{checkpoint.stem}").vec_normalize is not None
    (checkpoint.parent / checkpoint.name.replace("rl_model_", "rl_model_vecnormalize_")
     .replace(".zip", ".pkl")).rename(tmp_path / "stats.pkl")
    with pytest.raises(FileNotFoundError, match="statistics are missing"):
        load_agent(out, f"checkpoints/{checkpoint.stem}")
    (tmp_path / "stats.pkl").rename(checkpoint.parent / checkpoint.name.replace(
        "rl_model_", "rl_model_vecnormalize_").replace(".zip", ".pkl"))
    first = json.loads((out / "config.json").read_text())
    if algo == "ppo":  # gains the committed file no longer has (as after a retune)
        first["prior"]["gain_values"]["realistic"] = {"zeta": 0.5, "b": 5.0}
        (out / "config.json").write_text(json.dumps(first))
    # to the first evaluation after the checkpoint (512 steps on), which is the final one
    _run([*args[:-4], "--n-timesteps", str(done + 512), "--resume", str(checkpoint),
          "--hyperparams", *FAST[algo]], tmp_path)
    config = json.loads((out / "config.json").read_text())
    # the resumed run keeps the law its checkpoint was trained with
    assert config["prior"] == first["prior"]
    # recorded relative to the working directory of the run (tmp_path): no absolute paths
    assert not Path(config["resumed_from"]).is_absolute()
    assert (tmp_path / config["resumed_from"]).resolve() == checkpoint.resolve()
    assert config["trained_timesteps"] >= done + 512


def test_time_budget_stops_training(tmp_path):
    out = tmp_path / "ppo"
    _run([str(TRAIN), "--algo", "ppo", "--out", str(out), *TINY[2:], *ONE, "--no-tensorboard",
          "--n-timesteps", "10000000", "--eval-freq", "1000000", "--max-minutes", "0.05",
          "--hyperparams", *FAST["ppo"]], tmp_path)
    config = json.loads((out / "config.json").read_text())
    assert config["stopped_by_time_budget"] and config["trained_timesteps"] < 10_000_000


def test_time_budget_shows_a_bar_of_seconds_not_of_unreached_steps(tmp_path):
    out = tmp_path / "ppo"
    args = [str(TRAIN), "--algo", "ppo", "--out", str(out), "--no-tensorboard", "--n-timesteps",
            "10000000", "--max-minutes", "0.05", "--eval-episodes", "1", "--no-time-to-beat",
            *ONE, "--hyperparams", *FAST["ppo"]]
    proc = subprocess.run([sys.executable, *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "time budget" in proc.stderr and "/3 s" in proc.stderr
    assert "10,000,000" not in proc.stderr and "10000000" not in proc.stderr
    config = json.loads((out / "config.json").read_text())
    # the schedules followed the time budget, not the 10 M steps it never reached
    assert config["trained_timesteps"] < 1_000_000
    assert config["final_progress_remaining"] < 0.2
    assert config["schedules_follow"].startswith("the first budget")


def test_rl_zoo3_command_runs_with_the_same_file(tmp_path):
    _run(["-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "wmr_gym",
          "-conf", str(ROOT / "agents" / "hyperparams" / "ppo_feedforward.yml"), "-n", "2048",
          "--eval-freq", "-1", "-f", str(tmp_path / "logs"), "--hyperparams", "n_envs:4",
          "n_steps:256", "batch_size:256"], tmp_path)
    assert list((tmp_path / "logs" / "ppo").glob("*/wmr_gym-UnicycleTracking-v0.zip"))


@pytest.mark.parametrize("name", ["ppo", "ppo_feedforward", "ppo_prior", "sac", "td3"])
def test_committed_hyperparameter_files_parse(name):
    spec = read_hyperparams(ROOT / "agents" / "hyperparams" / f"{name}.yml", ENV_ID)
    assert spec.normalize == {"norm_obs": True, "norm_reward": False}
    assert spec.env_kwargs["trajectory"] == "random" and spec.n_timesteps > 0
    assert (spec.noise is not None) == (name == "td3")
    # the committed PPO recipe corrects a law with its gains per preset, on every preset,
    # starting as that law
    assert spec.zero_action_init == (name == "ppo")
    if name == "ppo":
        assert spec.prior is not None and spec.prior.gains == RECIPE_GAINS
        assert spec.env_kwargs["conditions"] == ["ideal", "realistic", "harsh"]


def test_hyperparameter_conventions_and_errors():
    spec = parse_hyperparams({"n_timesteps": 1e3, "learning_rate": "lin_1e-3",
                              "policy_kwargs": "dict(net_arch=[8, 8])", "train_freq": [1, "step"],
                              "normalize": True})
    assert spec.algo_kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert spec.algo_kwargs["policy_kwargs"] == {"net_arch": [8, 8]}
    assert spec.algo_kwargs["train_freq"] == (1, "step") and spec.normalize == {}
    assert linear_schedule(2.0)(0.25) == 0.5
    with pytest.raises(ValueError, match="frame_stack"):
        parse_hyperparams({"n_timesteps": 10, "frame_stack": 4})
    with pytest.raises(ValueError, match="n_timesteps"):
        parse_hyperparams({})
    with pytest.raises(ValueError, match="learning_rate"):
        parse_hyperparams({"n_timesteps": 10, "learning_rate": "exp_1"})
    with pytest.raises(ValueError, match="policy_kwargs"):
        parse_hyperparams({"n_timesteps": 10, "policy_kwargs": "__import__('os')"})
    with pytest.raises(ValueError, match="no entry"):
        read_hyperparams(ROOT / "agents" / "hyperparams" / "ppo.yml", "CartPole-v1")


def test_a_resumed_run_takes_its_laws_gains_from_the_run_it_continues(tmp_path):
    from wmr_gym.controllers.prior import LawPrior
    from wmr_gym.sb3.training import trained_prior

    checkpoint = tmp_path / "run" / "checkpoints" / "rl_model_64_steps.zip"
    checkpoint.parent.mkdir(parents=True)
    checkpoint.write_bytes(b"")
    prior = LawPrior("nonlinear", gains="per_preset", scale=1.0)
    committed = prior.with_gain_values()
    assert trained_prior(prior, checkpoint) == committed  # no record: the committed gains
    record = tmp_path / "run" / "config.json"
    held = {**committed.gain_values, "harsh": {"zeta": 0.5, "b": 5.0}}
    record.write_text(json.dumps({"prior": {**committed.as_dict(), "gain_values": held}}))
    assert trained_prior(prior, checkpoint).gain_values == held
    assert trained_prior(prior) == committed  # a new run
    # a record of another law, or of its default gains, leaves the committed gains
    assert trained_prior(LawPrior("point_b", gains="per_preset"), checkpoint) == \
        LawPrior("point_b", gains="per_preset").with_gain_values()
    record.write_text("{not json")
    with pytest.raises(ValueError, match="config.json: not a readable agent config"):
        trained_prior(prior, checkpoint)
