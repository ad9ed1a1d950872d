"""Training sweeps on Ray Tune: seeds as trials, a hyperparameter search, resuming."""

import csv
import json
from pathlib import Path

import pytest

from wmr_gym.core.outputs import portable_path

pytest.importorskip("stable_baselines3")

from wmr_gym.sweeps.training import HYPERPARAM_SPACES, _hyperparam_entry, train_run  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONF = {a: ROOT / "agents" / "hyperparams" / f"{a}.yml" for a in ("ppo", "sac", "td3")}
#: A run of seconds: 2 x 8 robots x 64 steps, one held-out evaluation of 1 episode each
#: (no laws' reference run for the time to beat).
TINY = {"n_timesteps": 1024, "n_envs": 8, "n_steps": 64, "batch_size": 256, "n_epochs": 1}
EVAL = {"eval_freq": 1024, "eval_episodes": 1, "time_to_beat": False}
#: One training preset instead of the file's three: a third of the held-out scenarios.
ONE_PRESET = ["realistic"]


def test_sampled_hyperparameters_become_file_entries():
    raw = {"policy_kwargs": "dict(log_std_init=-1.5, net_arch=[64])"}
    entry = _hyperparam_entry("ppo", {"learning_rate": 3e-4, "gamma": 0.97,
                                      "log_std_init": -2.0}, raw)
    assert entry == {"learning_rate": "lin_0.0003", "gamma": 0.97,
                     "policy_kwargs": "dict(log_std_init=-2, net_arch=[64])"}
    assert _hyperparam_entry("sac", {"learning_rate": 1e-3}, {}) == {"learning_rate": 1e-3}
    assert _hyperparam_entry("ppo", {"log_std_init": -1.0}, {"policy_kwargs": "dict()"}) == {
        "policy_kwargs": "dict(log_std_init=-1, )"}
    for algo, space in HYPERPARAM_SPACES.items():
        assert algo in CONF and all(lo < hi for lo, hi, _ in space.values())


def test_an_unfinished_run_without_checkpoints_is_refused(tmp_path):
    run = tmp_path / "ppo_s0"
    run.mkdir()
    (run / "config.json").write_text("{}")  # started, never checkpointed, never finished
    with pytest.raises(ValueError, match="without checkpoints"):
        train_run({"algo": "ppo", "seed": 0, "run": str(run), "conf": str(CONF["ppo"]),
                   "env_id": "wmr_gym/UnicycleTracking-v0"})
    assert sorted(p.name for p in run.iterdir()) == ["config.json"]  # nothing written


@pytest.mark.slow(seconds=60)
def test_seeds_run_as_ray_trials_and_a_finished_run_is_read_back(tmp_path):
    pytest.importorskip("ray.tune")
    from wmr_gym.sweeps.training import sweep_seeds

    runs_dir, out = tmp_path / "runs", tmp_path / "sweep"
    rows = sweep_seeds({"ppo": [0, 1]}, {"ppo": None}, CONF, runs_dir, out,
                       overrides={"ppo": TINY}, evaluation={**EVAL, "eval_first": 512},
                       command="test", conditions=ONE_PRESET)
    assert [(r["algo"], r["seed"], r["status"]) for r in rows] == [("ppo", 0, "trained"),
                                                                   ("ppo", 1, "trained")]
    table = list(csv.DictReader(open(out / "seeds.csv")))
    assert [t["run"] for t in table] == [str(runs_dir / "ppo_s0"), str(runs_dir / "ppo_s1")]
    for seed, row in enumerate(rows):
        config = json.loads((runs_dir / f"ppo_s{seed}" / "config.json").read_text())
        assert config["seed"] == seed and config["trained_timesteps"] == 1024
        assert config["hyperparams"]["n_envs"] == 8 and config["command"] == "test"
        # named as from this process's working directory, not the Ray trial's folder
        assert config["hyperparams_file"] == portable_path(CONF["ppo"])
        assert row["best_held_out_score"] == pytest.approx(config["best_held_out_score"])
        assert (runs_dir / f"ppo_s{seed}" / "best_model.zip").is_file()
        # the first evaluation after eval_first steps (one rollout), then every eval_freq
        history = list(csv.DictReader(open(runs_dir / f"ppo_s{seed}" / "evaluations.csv")))
        assert [int(h["timesteps"]) for h in history] == [512, 1024]
    # different seeds train different agents
    assert rows[0]["best_held_out_score"] != rows[1]["best_held_out_score"]
    # a new sweep over the same run directories reads them back instead of training
    again = sweep_seeds({"ppo": [0, 1]}, {"ppo": None}, CONF, runs_dir, out, name="again",
                        overrides={"ppo": TINY}, evaluation=EVAL, conditions=ONE_PRESET)
    assert [r["status"] for r in again] == ["finished before"] * 2
    assert not (out / "ray" / "again").exists()  # read back without a Ray experiment
    assert [r["best_held_out_score"] for r in again] == [r["best_held_out_score"] for r in rows]
    # the finished sweep, asked again with other settings, is refused, not returned
    with pytest.raises(ValueError, match=r"holds a sweep started with other settings \(runs\)"):
        sweep_seeds({"ppo": [0]}, {"ppo": None}, CONF, runs_dir, out, overrides={"ppo": TINY},
                    evaluation=EVAL, conditions=ONE_PRESET)


@pytest.mark.slow(seconds=13)
def test_a_hyperparameter_search_trains_what_it_sampled(tmp_path):
    pytest.importorskip("ray.tune")
    from wmr_gym.sweeps.training import sweep_hyperparams

    runs_dir, out = tmp_path / "runs", tmp_path / "sweep"
    rows = sweep_hyperparams("ppo", 2, None, CONF["ppo"], runs_dir, out, overrides=TINY,
                             evaluation=EVAL, conditions=ONE_PRESET)
    assert len(rows) == 2 and {r["status"] for r in rows} == {"trained"}
    assert rows[0]["gamma"] != rows[1]["gamma"]
    for row in rows:
        space = HYPERPARAM_SPACES["ppo"]
        for key, (lo, hi, _) in space.items():
            assert lo <= row[key] <= hi, key
        config = json.loads((Path(row["run"]) / "config.json").read_text())
        assert config["hyperparams"]["gamma"] == pytest.approx(row["gamma"])
        assert config["hyperparams"]["learning_rate"] == f"lin_{row['learning_rate']:.4g}"
        assert f"log_std_init={row['log_std_init']:.4g}" in config["hyperparams"][
            "policy_kwargs"]
    assert len(list(csv.DictReader(open(out / "hparams-ppo.csv")))) == 2


def test_an_experiment_resumes_only_with_the_settings_it_was_started_with(tmp_path):
    from wmr_gym.sweeps.gains import check_sweep_settings

    settings = {"runs": [{"seed": 0}], "files": {"ppo.yml": "ab"}}
    record = check_sweep_settings(tmp_path, "seeds", settings, restorable=False)
    assert record == tmp_path.resolve() / "seeds.settings.json" and not record.exists()
    with pytest.raises(ValueError, match=r"other settings \(its record is missing\)"):
        check_sweep_settings(tmp_path, "seeds", settings, restorable=True)
    record.write_text(json.dumps(settings))
    assert check_sweep_settings(tmp_path, "seeds", settings, restorable=True) == record
    changed = {**settings, "files": {"ppo.yml": "cd"}}
    with pytest.raises(ValueError, match=r"other settings \(files\); resuming it would"):
        check_sweep_settings(tmp_path, "seeds", changed, restorable=True)
