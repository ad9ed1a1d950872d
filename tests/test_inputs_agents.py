"""Bad agent directories and checkpoints: ``load_agent``, ``wmr-gym train
--resume`` and ``wmr-gym export`` refuse them in one line naming the file and
what is wrong with it, before any work."""

import json
import pickle
import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from wmr_gym.cli import main  # noqa: E402
from wmr_gym.controllers.agent import inspect_model_zip, load_agent  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"


def _agent_dir(tmp_path, name="sac_s0"):
    folder = tmp_path / name
    shutil.copytree(PRETRAINED / name, folder)
    return folder


def _without_entry(src, dst, entry):
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(dst, "w") as b:
        for item in a.namelist():
            if item != entry:
                b.writestr(item, a.read(item))


def _stats_of_size(src, dst, n):
    with open(src, "rb") as fh:
        stats = pickle.load(fh)
    stats.obs_rms.mean, stats.obs_rms.var = np.zeros(n), np.ones(n)
    stats.venv, stats.class_attributes, stats.returns = None, {}, None  # pickling needs them
    with open(dst, "wb") as fh:
        pickle.dump(stats, fh)


# (what is done to the model zip or its statistics, as given, the message)
DAMAGES = [
    ("empty", "an empty model zip", "not a zip file \\(empty"),
    ("cut", "a model zip cut in half", "not a zip file \\(.* bytes; cut"),
    ("text", "a text file as model zip", "not a zip file"),
    ("no_data", "a zip without its data entry", "no 'data' entry"),
    ("no_policy", "a zip without policy.pth", "no 'policy.pth' entry"),
    ("ppo", "a ppo model in a sac run", "holds a ppo model, not sac"),
    ("stats_cut", "statistics cut in half", "not loadable normalization statistics"),
    ("stats_text", "statistics that are text", "not loadable normalization statistics"),
    ("stats_list", "a pickled list as statistics", "holds a list, not VecNormalize"),
    ("stats_size", "statistics of another size", "of size 5, but the model beside it takes 16"),
    ("stats_missing", "statistics missing", "statistics"),
]


def _damage(model_zip, stats, damage):
    data = model_zip.read_bytes()
    if damage == "empty":
        model_zip.write_bytes(b"")
    elif damage == "cut":
        model_zip.write_bytes(data[: len(data) // 2])
    elif damage == "text":
        model_zip.write_text("my notes")
    elif damage in ("no_data", "no_policy"):
        tmp = model_zip.with_suffix(".tmp")
        _without_entry(model_zip, tmp, "data" if damage == "no_data" else "policy.pth")
        tmp.replace(model_zip)
    elif damage == "ppo":
        shutil.copy(PRETRAINED / "ppo_s0" / "best_model.zip", model_zip)
    elif damage == "stats_cut":
        stats.write_bytes(stats.read_bytes()[:100])
    elif damage == "stats_text":
        stats.write_text("not a pickle")
    elif damage == "stats_list":
        stats.write_bytes(pickle.dumps([1, 2]))
    elif damage == "stats_size":
        _stats_of_size(stats, stats, 5)
    elif damage == "stats_missing":
        stats.unlink()


@pytest.mark.parametrize("damage, given, match", DAMAGES)
def test_load_agent_names_the_damaged_file(tmp_path, refusal, damage, given, match):
    folder = _agent_dir(tmp_path)
    _damage(folder / "best_model.zip", folder / "best_model_vecnormalize.pkl", damage)
    exception = FileNotFoundError if damage == "stats_missing" else ValueError
    message = refusal("load_agent", given, lambda: load_agent(folder), match, exception)
    assert str(folder) in message


@pytest.mark.parametrize("config, given, match", [
    ("[1, 2]", "config.json a list", "expected a JSON object, got list"),
    ("{", "config.json cut", "not a readable agent config"),
    ('{"algo": "dqn"}', "algo dqn", "algo must be one of"),
    ('{"algo": "td3"}', "a sac zip whose config says td3", "holds a sac model, not td3"),
])
def test_load_agent_names_the_bad_config(tmp_path, refusal, config, given, match):
    folder = _agent_dir(tmp_path)
    (folder / "config.json").write_text(config)
    refusal("load_agent", given, lambda: load_agent(folder), match)


def test_the_models_algorithm_and_shape_are_read_without_loading_it():
    import gymnasium as gym

    from wmr_gym import ENV_ID

    for algo in ("ppo", "sac", "td3"):
        config = json.loads((PRETRAINED / f"{algo}_s0" / "config.json").read_text())
        env = gym.make(ENV_ID, observation=config["env_kwargs"]["observation"])
        assert inspect_model_zip(PRETRAINED / f"{algo}_s0" / "best_model.zip") == (
            algo, env.observation_space.shape)


def _run_with_checkpoint(tmp_path):
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    ckpt = run / "checkpoints" / "rl_model_100_steps.zip"
    shutil.copy(PRETRAINED / "sac_s0" / "best_model.zip", ckpt)
    stats = run / "checkpoints" / "rl_model_vecnormalize_100_steps.pkl"
    shutil.copy(PRETRAINED / "sac_s0" / "best_model_vecnormalize.pkl", stats)
    return run, ckpt, stats


@pytest.mark.parametrize("damage, given, match", DAMAGES)
def test_resume_refuses_a_bad_checkpoint_before_training(tmp_path, capsys, refusal, damage,
                                                         given, match):
    run, ckpt, stats = _run_with_checkpoint(tmp_path)
    _damage(ckpt, stats, damage)
    before = sorted(p.relative_to(run) for p in run.rglob("*"))
    with pytest.raises(SystemExit) as info:
        main(["train", "--algo", "sac", "--out", str(run), "--resume", str(ckpt),
              "--n-timesteps", "200", "--no-progress", "--no-tensorboard"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and str(run) in err, err
    assert re.search(match, err), err
    refusal.record("wmr-gym train --resume", given, err)
    assert sorted(p.relative_to(run) for p in run.rglob("*")) == before  # nothing written


def test_resume_refuses_a_checkpoint_of_another_env(tmp_path, capsys, refusal):
    run, ckpt, _ = _run_with_checkpoint(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["train", "--algo", "sac", "--out", str(run), "--resume", str(ckpt),
              "--hyperparams", "env_kwargs:{'observation': {'preview_steps': 2}}",
              "--n-timesteps", "200", "--no-progress", "--no-tensorboard"])
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert info.value.code == 2 and "takes observations of shape (16,)" in err, err
    refusal.record("wmr-gym train --resume", "a checkpoint of another observation", err)


def test_config_of_the_agent_is_json_with_its_algorithm():
    config = json.loads((PRETRAINED / "sac_s0" / "config.json").read_text())
    assert config["algo"] == "sac"
