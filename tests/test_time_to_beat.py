"""Time-to-beat bookkeeping: the laws' reference, the targets read from a history,
and a tiny training run that records both (the bookkeeping, not the figure)."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.evaluation.scenarios import selection_scenarios

pytest.importorskip("stable_baselines3")

from wmr_gym.sb3.time_to_beat import law_reference, preset_iqms, time_to_targets  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = {"harsh": {"policy": "kanayama", "iqm": 0.25},
             "ideal": {"policy": "point_b_tuned", "iqm": 0.09}}


def _row(steps, train, wall, score, harsh, ideal):
    return {"timesteps": steps, "train_seconds": train, "wall_seconds": wall, "score": score,
            "iqm_harsh": harsh, "iqm_ideal": ideal}


def test_targets_are_the_first_evaluations_that_reach_them():
    history = [_row(1000, 0.5, 0.5, 0.30, 0.31, 0.20), _row(3000, 1.5, 4.0, 0.20, 0.26, 0.12),
               _row(7000, 3.5, 9.0, 0.105, 0.24, 0.11), _row(15000, 7.5, 16.0, 0.10, 0.23, 0.10),
               _row(31000, 15.5, 27.0, 0.12, 0.22, 0.095)]
    out = time_to_targets(history, REFERENCE)
    # harsh: 0.24 < 0.25 first at 7000 steps; ideal never below 0.09
    assert out["beat_harsh"] == {"train_seconds": 3.5, "wall_seconds": 9.0, "timesteps": 7000}
    assert out["beat_ideal"] is None
    # best 0.10; within 5 %: 0.105 <= 0.105 at 7000 steps
    assert out["best_score"] == 0.10 and out["near_best"]["timesteps"] == 7000
    # against a long run's best (0.06), never near
    assert time_to_targets(history, REFERENCE, best_score=0.06)["near_best"] is None
    assert time_to_targets([], REFERENCE)["near_best"] is None
    with pytest.raises(ValueError, match="tolerance"):
        time_to_targets(history, REFERENCE, tolerance=1.5)


def test_preset_iqms_pool_the_episodes_of_each_preset():
    scenarios = selection_scenarios(["ideal", "harsh"], episodes=4)[:4]
    values = np.arange(16, dtype=float).reshape(4, 4)
    metrics = [[{"position_rmse": v} for v in row] for row in values]
    got = preset_iqms(scenarios, metrics)
    for cond in ("ideal", "harsh"):
        pooled = np.sort(np.concatenate([values[i] for i, s in enumerate(scenarios)
                                         if s.conditions == cond]))
        assert got[cond] == pytest.approx(pooled[2:6].mean())  # the middle half of 8


def test_law_reference_is_the_lowest_iqm_of_every_law():
    from wmr_gym.evaluation.harness import baseline_factories
    from wmr_gym.evaluation.runner import run_batch

    scenarios = selection_scenarios("harsh", episodes=2)
    best = law_reference(scenarios, seed=10_000)
    assert set(best) == {"harsh"}
    name = best["harsh"]["policy"]
    assert not name.startswith(("nmpc", "feedforward"))
    tuned = name.endswith("_tuned")
    factory = baseline_factories([name.removesuffix("_tuned")], tuned=tuned)[name]
    again = preset_iqms(scenarios, [run_batch(factory, s, seed=10_000)[0] for s in scenarios])
    assert again["harsh"] == best["harsh"]["iqm"]
    for other, f in baseline_factories(["kanayama", "linearized"]).items():
        iqm = preset_iqms(scenarios, [run_batch(f, s, seed=10_000)[0] for s in scenarios])
        assert iqm["harsh"] >= best["harsh"]["iqm"], other


@pytest.mark.slow(seconds=39)
def test_a_tiny_run_times_its_evaluations_and_reads_its_targets(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, str(ROOT / "agents" / "train.py"), "--algo", "ppo", "--out", str(out),
           "--n-timesteps", "1024", "--n-envs", "4", "--eval-freq", "512", "--eval-first", "64",
           "--eval-episodes", "1", "--conditions", "harsh", "--no-progress", "--no-tensorboard",
           "--hyperparams", "n_steps:32", "batch_size:64", "n_epochs:1"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "time to beat the best law (harsh:" in proc.stdout
    with (out / "evaluations.csv").open() as fh:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    steps = [int(r["timesteps"]) for r in rows]
    # the gaps double from --eval-first up to --eval-freq (steps come in whole vector steps)
    gaps = np.diff([0, *steps[:-1]])
    assert 64 <= gaps[0] < 64 + 4
    assert all(b >= min(2 * a, 512) - 8 for a, b in zip(gaps[:-1], gaps[1:], strict=True))
    walls, trains = [r["wall_seconds"] for r in rows], [r["train_seconds"] for r in rows]
    assert walls == sorted(walls) and trains == sorted(trains)
    assert all(0 <= t <= w for t, w in zip(trains, walls, strict=True))
    config = json.loads((out / "config.json").read_text())
    assert set(config["law_reference"]) == {"harsh"}
    assert config["time_to_targets"] == json.loads(json.dumps(
        time_to_targets(rows, config["law_reference"])))
