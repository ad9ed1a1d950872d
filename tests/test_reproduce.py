"""The main job reproduces the committed reference report: the analytical laws bit for bit
on the reference's CPU and software stack and within ``CROSS_CPU_RTOL`` on another CPU (all
but the timing column), the agents within a stated tolerance on the aggregates."""

import csv
import importlib.util
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.controllers import BASELINES
from wmr_gym.evaluation.compare import metrics_agree, reference_rtol
from wmr_gym.evaluation.posture import POSTURE_LAWS, POSTURE_TUNED_LAWS, TRACKING_CAVEAT_LAWS

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "baselines" / "report"
#: Columns that are measured, not computed: they differ from run to run.
TIMING = ("compute_us",)
#: Agents: the medians per (suite, policy, conditions) may differ by this share, the
#: success rates by this much, across CPUs (the closed loop amplifies the rounding
#: differences of torch's kernels).
AGENT_REL_TOL, AGENT_SUCCESS_TOL = 0.05, 0.05


#: The agents of the fresh run: one PPO run and the posture agent. Every agent's rows come
#: from the same harness through ``Agent.predict``; the SAC and TD3 runs are loaded and
#: run through the harness by tests/test_agents.py (CI stays under 10 minutes).
REPRODUCED_AGENTS = ("ppo_s0", "ppo_posture_s0")
#: The baselines of the fresh run: the laws. Nonlinear MPC takes minutes per suite; its
#: rows are reproduced on a sample of scenarios by tests/test_mpc_rows.py.
LAWS = tuple(n for n, law in BASELINES.items() if not law.predictive)
#: The suites of the fresh run: the standard and the posture suite. The robustness sweeps
#: and the caveats run the same harness on the same laws (a third of the main job's time;
#: CI stays under 10 minutes); tests/test_cli.py checks a law's caveats rows exactly.
REPRODUCED_SUITES = ("standard", "posture")


def _only(rows):
    """The reference's rows of the laws and of :data:`REPRODUCED_AGENTS`."""
    from wmr_gym.evaluation.harness import is_law, is_predictive

    policies = {*REPRODUCED_AGENTS, *POSTURE_LAWS, *POSTURE_TUNED_LAWS, *TRACKING_CAVEAT_LAWS,
                "feedforward"}
    return [r for r in rows if r["suite"] in REPRODUCED_SUITES
            and ((is_law(r["policy"]) and not is_predictive(r["policy"]))
                 or r["policy"] in policies)]


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _key(row):
    return (row["suite"], row["policy"], row["scenario"], row["episode"])


def _aggregates(rows, metric, stat=np.median):
    cells = defaultdict(list)
    for r in rows:
        cells[(r["suite"], r["policy"], r["conditions"])].append(float(r[metric]))
    return {k: float(stat(v)) for k, v in cells.items()}


def _numeric(value):
    try:
        float(value)
    except ValueError:
        return False
    return True


def _compare(fresh, reference, laws, metric, success, rtol):
    assert [_key(r) for r in fresh] == [_key(r) for r in reference]
    by_key = {_key(r): r for r in reference}
    for row in fresh:
        if row["policy"] in laws:  # every column but the timing, numbers within rtol
            ref = by_key[_key(row)]
            assert row.keys() == ref.keys(), _key(row)
            numbers = [k for k, v in ref.items() if k not in TIMING and _numeric(v)]
            texts = [k for k in ref if k not in TIMING and k not in numbers]
            assert [row[k] for k in texts] == [ref[k] for k in texts], _key(row)
            assert not metrics_agree(row, ref, numbers, rtol), (_key(row), rtol)
    agents = [r for r in fresh if r["policy"] not in laws]
    ref_agents = [r for r in reference if r["policy"] not in laws]
    new, old = _aggregates(agents, metric), _aggregates(ref_agents, metric)
    assert new.keys() == old.keys()
    for k, m_new in new.items():
        assert abs(m_new - old[k]) <= AGENT_REL_TOL * abs(old[k]) + 1e-9, (k, m_new, old[k])
    rates, ref_rates = _aggregates(agents, success, np.mean), _aggregates(ref_agents, success,
                                                                          np.mean)
    for k, rate in rates.items():
        assert abs(rate - ref_rates[k]) <= AGENT_SUCCESS_TOL, (k, rate, ref_rates[k])


@pytest.mark.slow(seconds=118)
def test_main_job_reproduces_the_committed_reference(tmp_path):
    pytest.importorskip("stable_baselines3")
    before = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True,
                            text=True).stdout
    out = tmp_path / "report"
    # the main job with one tracking and one posture agent (all 12 runs take minutes more;
    # every run's rows are episodes of the same harness)
    agents = [ROOT / "agents" / "pretrained" / n for n in REPRODUCED_AGENTS]
    res = subprocess.run([sys.executable, str(ROOT / "baselines" / "report.py"),
                          "--no-progress", "--out", str(out), "--suites", *REPRODUCED_SUITES,
                          "--policies", *LAWS, "--agents", *map(str, agents)],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    # bit for bit where this machine is the reference's, else within the cross-CPU tolerance
    rtol = reference_rtol(json.loads((REFERENCE / "config.json").read_text())["versions"])
    _compare(_read(out / "results.csv"), _only(_read(REFERENCE / "results.csv")),
             set(LAWS), "position_rmse", "success", rtol)
    _compare(_read(out / "posture_results.csv"),
             _only(_read(REFERENCE / "posture_results.csv")),
             {*POSTURE_LAWS, *POSTURE_TUNED_LAWS, *TRACKING_CAVEAT_LAWS}, "final_position_error",
             "success",
             rtol)
    text = (out / "report.md").read_text()
    assert "## Aggregate statistics (standard suite)" in text and (out / "profiles.png").is_file()
    assert "## Posture regulation" in text and "## Control metrics (standard suite)" in text
    if importlib.util.find_spec("onnxruntime") and importlib.util.find_spec("onnx"):
        # the agent's ONNX export is a point of the frontier, and of no results table
        assert "| ppo_s0 (ONNX) |" in text
        assert not any("(ONNX)" in r["policy"] for r in _read(out / "results.csv"))
    after = subprocess.run(["git", "status", "--porcelain"], cwd=ROOT, capture_output=True,
                           text=True).stdout
    assert after == before  # the main job writes nothing that git tracks
