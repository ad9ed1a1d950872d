"""The harness: vectorized vs loop equality, suites, metrics, report script."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wmr_gym.evaluation import (
    METRICS,
    Scenario,
    baseline_factories,
    episode_metrics,
    get_suite,
    median_ci,
    run_episodes,
    run_episodes_loop,
    run_suite,
    scenario_from_dict,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("policy", ["nonlinear", "point_b", "feedforward"])
def test_vectorized_harness_equals_plain_loop(policy):
    sc = Scenario("t", "sinusoid", "harsh", "large", episodes=4, duration=6.0)
    fac = baseline_factories([policy])[policy]
    vec, _ = run_episodes(fac, sc, seed=7)
    loop, _ = run_episodes_loop(fac, sc, seed=7)
    for a, b in zip(vec, loop, strict=True):
        for m in METRICS:
            if m != "compute_us":
                assert a[m] == pytest.approx(b[m], rel=1e-9, abs=1e-12), m


def test_the_recorders_derive_for_all_steps_what_each_step_gives():
    """The command log's saturation and the tracking recorder's position error,
    derived for every step at once, equal the per-step formulas bit for bit."""
    from wmr_gym.evaluation.harness import CommandLog, TrackingRecorder, saturated
    from wmr_gym.robot.actions import ActionMap

    rng = np.random.default_rng(3)
    steps, n = 7, 5
    amap = ActionMap(0.5, 2.0, mode="residual")
    log = CommandLog(steps, n, amap)
    rec = TrackingRecorder(n, steps, 0.1, amap, 0.05)
    actions = rng.uniform(-1.3, 1.3, (steps, n, 2))
    ff = rng.uniform(-0.5, 0.5, (steps, n, 2))
    applied = amap.to_command(actions, ff)
    applied[::2, 1] += 1e-3  # another limit changed these
    poses, refs = rng.normal(size=(steps + 1, n, 3)), rng.normal(size=(steps + 1, n, 3))
    for k in range(steps):
        log.record(k, actions[k], ff[k], applied[k])
    for k in range(steps + 1):
        rec.state(k, poses[k], refs[k], rng.normal(size=(n, 3)))
    for k in range(steps):
        np.testing.assert_array_equal(
            log.saturated[k], saturated(actions[k], amap.request(actions[k], ff[k]), applied[k]))
        tracked = poses[k, :, :2] + 0.1 * np.stack([np.cos(poses[k, :, 2]),
                                                    np.sin(poses[k, :, 2])], -1)
        np.testing.assert_array_equal(rec.err[k], np.linalg.norm(refs[k, :, :2] - tracked,
                                                                 axis=1))
    assert log.saturated[::2, 1].all() and not log.saturated.all()


def test_same_initial_poses_for_every_policy():
    sc = Scenario("t", "circle", "realistic", "large", episodes=3, duration=1.0)
    starts = []
    for fac in baseline_factories().values():
        _, traces = run_episodes(fac, sc, seed=2)
        starts.append(np.array([t.pose[0] for t in traces]))
    for s in starts[1:]:
        np.testing.assert_array_equal(s, starts[0])


def test_suites_cover_what_the_protocol_names():
    std = get_suite("standard")
    assert len(std) == 8 * 3 * 2
    assert {s.trajectory for s in std} >= {"line", "circle", "figure_eight", "sinusoid",
                                           "square", "spline", "stop_and_go", "random"}
    assert {s.name for s in get_suite("caveats")} == {"far_start", "fast_varying",
                                                      "stop_and_go", "reverse",
                                                      "square_corners"}
    sweeps = {s.name.split("/")[0] for s in get_suite("robustness")}
    assert sweeps == {"loc_noise", "delay", "lag", "slip", "initial_error"}
    with pytest.raises(ValueError, match="unknown suite"):
        get_suite("everything")
    with pytest.raises(ValueError, match="unknown field"):
        scenario_from_dict({"name": "x", "colour": 1})
    with pytest.raises(ValueError, match="unknown policy"):
        baseline_factories(["pid"])


def test_metrics_closed_forms():
    dt = 0.1
    e = np.array([1.0, 0.5, 0.01, 0.01, 0.01])
    m = episode_metrics(e, np.zeros(5), np.ones((4, 2)), np.array([1, 0, 0, 0], bool),
                        (2.0, 4.0), dt, lost=False, compute_us=3.0, tolerance=0.05)
    assert m["position_rmse"] == pytest.approx(np.sqrt(np.mean(e**2)))
    assert m["convergence_time"] == pytest.approx(0.2)
    assert m["iae"] == pytest.approx(0.53 * dt)
    assert m["itae"] == pytest.approx((0.1 * 0.5 + 0.2 * 0.01 + 0.3 * 0.01 + 0.4 * 0.01) * dt)
    assert m["effort"] == pytest.approx(0.25 + 0.0625)
    assert m["smoothness"] == 0.0 and m["saturated_fraction"] == 0.25 and m["success"] == 1.0
    lost = episode_metrics(e, np.zeros(5), np.ones((4, 2)), np.zeros(4, bool), (1, 1), dt,
                           lost=True, compute_us=0.0)
    assert lost["success"] == 0.0 and np.isinf(lost["convergence_time"])
    med, lo, hi = median_ci([1, 2, 3, 4, 100])
    assert med == 3 and lo <= med <= hi


def test_saturation_counts_limits_not_float32_rounding():
    from wmr_gym.evaluation.harness import saturated
    from wmr_gym.robot.actions import ActionMap

    amap = ActionMap(v_max=1.0, omega_max=2.0, mode="residual", residual_scale=0.5)
    ff = np.array([[0.1 + 1e-3 / 3, 0.7], [0.9, 0.0], [0.3, 0.0]])  # not float32 numbers
    a = np.array([[0.2, -0.1], [0.5, 0.0], [0.0, 0.0]])
    applied = amap.to_command(a, ff)
    applied[2] = [0.25, 0.0]  # the wheel limit cut this one
    # row 0 within every limit; row 1 asks for 0.9 + 0.25 > v_max (the box scaled it);
    # row 2 was cut by the wheels
    np.testing.assert_array_equal(saturated(a, amap.request(a, ff), applied),
                                  [False, True, True])
    # the feedforward read back from the float32 observation is off by ~1e-8 m/s
    ff32 = ff.astype(np.float32).astype(np.float64)
    assert saturated(a[:1], amap.request(a[:1], ff32), applied[:1])[0]


def test_residual_agent_within_limits_is_not_saturated():
    """A residual policy that asks for the feedforward plus a small correction never
    meets a limit on a slow circle: no step may count as saturated."""
    class Small:
        env_kwargs = {"action_mode": "residual"}

        def __call__(self, env, scenario=None):
            return self

        def predict(self, obs, state=None, deterministic=True):
            return np.full((obs.shape[0], 2), 0.01, dtype=np.float32), None

    sc = Scenario("t", "sinusoid", "ideal", "small", episodes=2, duration=3.0)
    for runner in (run_episodes, run_episodes_loop):
        metrics, _ = runner(Small(), sc, seed=0)
        assert [m["saturated_fraction"] for m in metrics] == [0.0, 0.0]


def test_caveats_show_in_the_benchmark():
    rows, _ = run_suite(baseline_factories(["feedforward", "linearized", "nonlinear"]),
                        get_suite("caveats"), progress=False)

    def med(policy, scenario):
        return median_ci([r["position_rmse"] for r in rows if r["policy"] == policy
                          and r["scenario"] == scenario])[0]

    def far(policy, metric):
        return median_ci([r[metric] for r in rows if r["policy"] == policy
                          and r["scenario"] == "far_start"])[0]

    for metric in ("final_error", "iae"):
        assert far("linearized", metric) > 2 * far("nonlinear", metric), metric
    assert med("linearized", "far_start") > 1.3 * med("nonlinear", "far_start")
    assert all(np.isfinite(r["position_rmse"]) for r in rows)
    assert med("feedforward", "far_start") > 1.0


@pytest.mark.slow
def test_report_script_rejects_bad_input_before_work(tmp_path):
    for args in (["--suites", "nope"], ["--policies", "pid"]):
        res = subprocess.run([sys.executable, str(ROOT / "baselines" / "report.py"), *args,
                              "--out", str(tmp_path / "r")], capture_output=True, text=True)
        assert res.returncode == 2 and ("unknown" in res.stderr
                                        or "invalid choice: 'nope'" in res.stderr)
        assert "Traceback" not in res.stderr and not (tmp_path / "r").exists()


def test_the_report_takes_every_committed_agent_by_default():
    pytest.importorskip("stable_baselines3")
    from wmr_gym.cli import _pretrained

    names = [p.name for p in _pretrained(None)]
    assert len(names) == 14 and {"ppo_s0", "sac_s0", "td3_s0", "ppo_posture_s0"} <= set(names)


def test_robustness_sweeps_have_physical_axes():
    from wmr_gym.evaluation.scenarios import robustness_axis

    axes = {sc.name: robustness_axis(sc) for sc in get_suite("robustness")}
    assert axes["delay/4"][1:] == ("input delay [ms]", pytest.approx(300.0))  # 6 x 50 ms
    assert axes["loc_noise/2"][2] == pytest.approx(0.03)
    assert axes["lag/4"][2] == pytest.approx(0.4)
    assert axes["slip/3"][2] == pytest.approx(20.0)
    assert axes["initial_error/4"][2] == pytest.approx(3.0)
    assert len({v[0] for v in axes.values()}) == 5


def test_worker_processes_give_the_same_rows():
    """Forked workers run the same seeded batches: every metric but the measured compute
    time is the same bit for bit, in the same order, with the traces."""
    from wmr_gym.evaluation.posture import PostureScenario, posture_baseline_factories

    scenarios = [Scenario(f"t{k}", family, "realistic", "large", episodes=3, duration=2.0)
                 for k, family in enumerate(("circle", "square", "random"))]
    policies = baseline_factories(["nonlinear", "kanayama"])
    posture = [PostureScenario("p", "behind", "ideal", episodes=3, duration=2.0)]
    for pols, scs in ((policies, scenarios), (posture_baseline_factories(["polar"]), posture)):
        alone, traces = run_suite(pols, scs, progress=False)
        shared, traces2 = run_suite(pols, scs, progress=False, workers=2)
        strip = [{k: v for k, v in r.items() if k != "compute_us"} for r in alone]
        assert strip == [{k: v for k, v in r.items() if k != "compute_us"} for r in shared]
        assert list(traces) == list(traces2)
    with pytest.raises(ValueError, match="workers"):
        run_suite(policies, scenarios, progress=False, workers=0)
