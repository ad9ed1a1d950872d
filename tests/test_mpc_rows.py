"""The committed report's nonlinear MPC rows are reproduced on a sample of the
standard suite: bit for bit on the reference's CPU and software stack, within 1e-6
relative on another (the interior-point iterations may take another path when a
rounding differs, where a law's arithmetic stays within 1e-12)."""

import json
from pathlib import Path

import pytest

from wmr_gym.controllers import BASELINES
from wmr_gym.evaluation.compare import metrics_agree, read_results, reference_rtol
from wmr_gym.evaluation.harness import baseline_factories, run_suite
from wmr_gym.evaluation.metrics import METRICS
from wmr_gym.evaluation.suites import get_suite

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "baselines" / "report"
MPC = [n for n, law in BASELINES.items() if law.predictive]
SAMPLE = ("circle/realistic/small", "figure_eight/harsh/large")


@pytest.mark.slow(seconds=18)
def test_the_committed_mpc_rows_are_reproduced():
    scenarios = [sc for sc in get_suite("standard") if sc.name in SAMPLE]
    rows, _ = run_suite(baseline_factories(MPC), scenarios, 0, suite="standard",
                        progress=False)
    reference = {(r["policy"], r["scenario"], r["episode"]): r
                 for r in read_results(REFERENCE / "results.csv")
                 if r["suite"] == "standard" and r["policy"] in MPC}
    assert {r["policy"] for r in rows} == set(MPC) and len(rows) == 2 * len(SAMPLE) * 16
    same = reference_rtol(json.loads((REFERENCE / "config.json").read_text())["versions"])
    rtol = 0.0 if same == 0.0 else 1e-6
    metrics = [m for m in METRICS if m != "compute_us"]
    for row in rows:
        ref = reference[(row["policy"], row["scenario"], row["episode"])]
        assert not metrics_agree(row, ref, metrics, rtol), (row["policy"], row["scenario"])
