"""The diagnostic benchmark scripts run and print every part they promise (tiny runs)."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(script, *args):
    return subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_step_parts_prints_each_part_of_a_step_in_both_modes():
    res = _run("step_parts.py", "--rows", "64", "--seconds", "0.2")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "=== quiet: 64 rows" in res.stdout and "=== contended: one core busy" in res.stdout
    for part in ("kernel (sim.step)", "reset of the rows that ended", "info dict",
                 "action check", "new_outputs"):
        assert res.stdout.count(part) == 2, (part, res.stdout)


def test_step_parts_refuses_a_bad_size_before_any_work():
    res = _run("step_parts.py", "--rows", "0")
    assert res.returncode == 2 and "--rows must be >= 1" in res.stderr


@pytest.mark.slow
def test_policy_threads_prints_both_thread_counts_quiet_and_contended():
    pytest.importorskip("stable_baselines3")
    res = _run("policy_threads.py", "--seconds", "0.05", "--rounds", "1", "--batch", "8")
    assert res.returncode == 0, res.stderr[-2000:]
    lines = [ln for ln in res.stdout.splitlines() if "2 / 1 =" in ln]
    assert [ln.split()[0] for ln in lines] == ["quiet", "contended"], res.stdout


@pytest.mark.slow
def test_a_benchmark_writes_its_results_file_and_the_page_renders_it(tmp_path):
    """``--json``: the results with the machine's fingerprint, which the performance
    page turns into a table; a file the benchmark did not write is refused first."""
    import importlib.util
    import json

    mine = tmp_path / "mine.json"
    mine.write_text("[1, 2]")
    res = _run("csv_reference.py", "--rows", "50", "--json", str(mine))
    assert res.returncode == 2 and "not overwritten" in res.stderr
    assert mine.read_text() == "[1, 2]"
    (tmp_path / "results").mkdir()
    out = tmp_path / "results" / "csv_reference.json"
    res = _run("csv_reference.py", "--rows", "50", "--json", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    data = json.loads(out.read_text())
    assert data["benchmark"] == "csv_reference" and data["results"][0]["rows"] == 50
    assert {"cpu", "numpy_simd", "numba_cpu"} <= set(data["versions"])
    spec = importlib.util.spec_from_file_location("page", ROOT / "benchmarks" /
                                                  "performance_page.py")
    page = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(page)
    text = page.render(tmp_path / "results")
    assert "## Loading a CSV reference" in text and "| load a CSV log | 50 |" in text


@pytest.mark.slow(seconds=18)
def test_mpc_decision_time_prints_p50_and_p99_of_every_policy():
    res = _run("mpc_decision_time.py", "--episodes", "1", "--steps", "12")
    assert res.returncode == 0, res.stderr[-2000:]
    names = ["nmpc rti (1 step)", "nmpc rti (3 steps)", "nonlinear law", "kanayama law"]
    if importlib.util.find_spec("casadi") is not None:
        names.append("nmpc ipopt")
    for name in names:
        line = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith(name))
        assert len(line[len(name) + 2:].split()) == 3, line  # p50, p99, RMSE


def _module(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_ideal_bound_lies_below_every_policys_rmse():
    """The closing-speed ramp bounds each episode's RMSE from below: the laws and MPC,
    from large initial errors, never beat it."""
    import dataclasses

    from wmr_gym.evaluation import baseline_factories, run_episodes
    from wmr_gym.evaluation.scenarios import standard_suite

    bound = _module("ideal_bound")
    sc = next(s for s in standard_suite() if s.name == "figure_eight/ideal/large")
    sc = dataclasses.replace(sc, episodes=4)
    low = bound.episode_bounds(sc)
    assert np.all(low > 0.05)  # 0.5-2 m away at the start
    for name, factory in baseline_factories(["kanayama", "nonlinear", "nmpc"]).items():
        rmse = np.array([m["position_rmse"] for m in run_episodes(factory, sc)[0]])
        assert np.all(low <= rmse), name


def test_the_solver_gap_refuses_a_bad_count_before_any_work():
    res = _run("mpc_solver_gap.py", "--episodes", "0")
    assert res.returncode == 2 and "--episodes: must be >= 1" in res.stderr
