"""The ``wmr-gym`` command, run as a user would (subprocesses); its refusals of bad input,
which happen before any work, through :func:`wmr_gym.cli.main` in this process (the same
parser and checks, without a second of start-up each)."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXE = shutil.which("wmr-gym", path=str(Path(sys.executable).parent))


def _run(*args, cwd=ROOT, timeout=300):
    command = [EXE] if EXE else [sys.executable, "-m", "wmr_gym.cli"]
    return subprocess.run([*command, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture
def cli(capsys, monkeypatch):
    """``cli(*ARGS)``: ``wmr-gym ARGS`` in this process, as its exit status, stdout and
    stderr (``sys.path`` is restored: ``--policy`` adds the current folder, as
    ``python -m`` would)."""
    from wmr_gym.cli import main

    monkeypatch.setattr(sys, "path", list(sys.path))

    def run(*args):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
        out, err = capsys.readouterr()
        return code, out, err

    return run


def test_the_console_script_is_installed():
    assert EXE is not None, "pip install -e . installs the wmr-gym console script"


def test_the_command_loads_torch_only_for_the_work_that_needs_it():
    """Building the parser (every command, ``--help`` included) loads neither SB3 nor
    torch: they cost seconds to import, and the laws, bench and leaderboard need
    neither."""
    code = ("import sys; from wmr_gym.cli import build_parser; build_parser(); "
            "print(sorted({'torch', 'stable_baselines3'} & set(sys.modules)))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


@pytest.mark.parametrize("command, words", [
    ("report", ["--suites", "--out", "default: wmr-gym-report", "--agents", "--threads",
                "default 1"]),
    ("evaluate", ["AGENT_DIR", "--model", "best_model", "--threads", "default 1"]),
    ("train", ["--algo", "--max-minutes", "[min]", "--threads", "default 1"]),
    ("bench", ["--mode", "[s]", "default 4096"]),
    ("sweep", ["gains", "seeds", "hparams", "--address", "--runs", "ppo:5 sac:3 td3:3",
               "[min]", "--runs-dir"]),
])
def test_every_subcommand_explains_its_options(cli, command, words):
    code, out, _ = cli(command, "--help")
    assert code == 0
    text = " ".join(out.split())
    for word in words:
        assert word in text, (word, text)


@pytest.mark.parametrize("args, message", [
    (["report", "--suites", "nope"], "invalid choice: 'nope'"),
    (["report", "--policies", "pid", "--no-agents"], "unknown policy"),
    (["report", "--out", "README.md"], "is a file"),
    (["report", "--threads", "0", "--no-agents"], "--threads: must be >= 1, got 0"),
    (["evaluate", "--policy", "wmr_gym.controllers:NonlinearController", "--threads", "-1"],
     "--threads: must be >= 1, got -1"),
    (["evaluate", "no/such/agent"], "no agent config"),
    (["train", "--algo", "ppo", "--conf", "missing.yml"], "--conf: not found at missing.yml"),
    (["train", "--algo", "ppo", "--n-envs", "0"], "--n-envs: must be >= 1, got 0"),
    (["train", "--algo", "ppo", "--n-timesteps", "0"], "--n-timesteps: must be >= 1, got 0"),
    (["train", "--algo", "ppo", "--n-timesteps", "-5"], "--n-timesteps: must be >= 1, got -5"),
    (["train", "--algo", "ppo", "--eval-freq", "0"], "--eval-freq: must be >= 1, got 0"),
    (["train", "--algo", "ppo", "--max-minutes", "-1"], "--max-minutes: must be a finite number"),
    (["bench", "--rounds", "0"], "--rounds"),
    (["frobnicate"], "invalid choice"),
])
def test_errors_are_one_line_before_any_work(cli, monkeypatch, args, message):
    monkeypatch.chdir(ROOT)  # the relative paths of the table
    code, _, err = cli(*args)
    assert code == 2, err
    assert message in err and "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(("wmr-gym", "usage")) or "error:" in last


@pytest.mark.parametrize("args, message", [
    (["--runs", "ppo:x"], "--runs: expected ALGO:N"),
    (["--runs", "dqn:2"], "--runs: expected ALGO:N"),
    (["--runs", "ppo:2", "--minutes", "sac:5"], "--minutes: expected M > 0 or ALGO:M"),
    (["--runs", "ppo:2", "sac:1", "--minutes", "ppo:5"], "--minutes: no budget for ['sac']"),
    (["--minutes", "0"], "--minutes"),
    (["--conditions", "stormy"], "--conditions: unknown preset"),
    (["--conf-dir", "nowhere"], "--conf-dir: not found at nowhere"),
])
def test_a_bad_sweep_is_refused_before_ray_starts(cli, tmp_path, args, message):
    pytest.importorskip("ray.tune")
    import ray

    out = tmp_path / "sweep"
    running = ray.is_initialized()  # another test of this worker may have started it
    code, _, err = cli("sweep", "seeds", "--out", str(out), *args)
    assert code == 2 and message in err, err
    assert "Traceback" not in err and not out.exists() and ray.is_initialized() == running


@pytest.mark.parametrize("threads", [1, 2])
def test_the_suites_run_on_the_threads_asked_for(tmp_path, monkeypatch, threads):
    """``--threads`` holds for torch and numba while the suites run (one by default:
    a second torch thread waits for a core that another process holds, and the
    suites' policies run small batches)."""
    import numba

    import wmr_gym.evaluation.report as report
    from wmr_gym.cli import main

    torch = pytest.importorskip("torch")  # loaded, as the agents' loading does
    seen = []

    def fake(*args, **kwargs):
        seen.append((torch.get_num_threads(), numba.get_num_threads()))
        return {}

    monkeypatch.setattr(report, "generate_report", fake)
    before = torch.get_num_threads(), numba.get_num_threads()
    try:
        assert main(["report", "--no-agents", "--suites", "caveats", "--out",
                     str(tmp_path / "r"), "--threads", str(threads)]) == 0
    finally:
        torch.set_num_threads(before[0])
        numba.set_num_threads(before[1])
    assert seen == [(threads, min(threads, numba.config.NUMBA_NUM_THREADS))]


@pytest.mark.slow(seconds=25)
def test_report_runs_in_one_command(tmp_path):
    """From a folder that is not the clone: every law but MPC (tests/test_mpc_rows.py)
    and an agent, on the caveats suite, with every file of a report."""
    from wmr_gym.controllers import BASELINES

    out = tmp_path / "r"
    laws = [n for n, law in BASELINES.items() if not law.predictive]
    res = _run("report", "--suites", "caveats", "--policies", *laws, "--agents",
               str(ROOT / "agents" / "pretrained" / "ppo_s0"), "--no-progress", "--out",
               str(out), cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    for f in ("report.md", "results.csv", "config.json", "caveats.png", "episode.gif"):
        assert (out / f).stat().st_size > 0
    report = (out / "report.md").read_text()
    assert "Generated by `wmr-gym report --suites caveats" in report
    assert "square_corners" in report
    assert "| ppo |" in report and "| nonlinear |" in report  # an agent is an extra row
    assert not list(tmp_path.glob(".report-*"))


@pytest.mark.slow
def test_bench_prints_ratios_in_the_same_run():
    res = _run("bench", "--mode", "quiet", "--rounds", "1", "--seconds", "0.05",
               "--num-envs", "64")
    assert res.returncode == 0, res.stderr[-2000:]
    assert "=== quiet ===" in res.stdout and res.stdout.count("ratio median") == 3
    assert "no collapse" not in res.stdout


@pytest.mark.slow
def test_bench_with_a_core_busy_prints_the_no_collapse_line():
    """With one core busy: the ratios to Gymnasium's envs (no contended target) and the
    step against the quiet serial step of the same run (target <= 1.15)."""
    res = _run("bench", "--mode", "contended", "--rounds", "1", "--seconds", "0.05",
               "--num-envs", "64")
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.splitlines()
    collapse = [line for line in lines if line.startswith("no collapse")]
    assert len(collapse) == 1 and "target <= 1.15" in collapse[0]
    assert "serial step quiet" in collapse[0] and "with one core busy" in collapse[0]
    assert "target >= 0.5" not in res.stdout and res.stdout.count("no target") == 2


def test_a_bad_policy_is_named_before_any_work(cli, tmp_path):
    for spec, message in (("no_such_module:X", "cannot import 'no_such_module'"),
                          ("wmr_gym.controllers:Nope", "has no attribute 'Nope'"),
                          ("justaname", "expected module:attr"),
                          ("wmr_gym:ENV_ID", "neither a class")):
        code, _, err = cli("evaluate", "--policy", spec, "--out", str(tmp_path / "e"))
        assert code == 2 and message in err, (spec, err)
        assert not (tmp_path / "e").exists()
    code, _, err = cli("evaluate", "--policy", "wmr_gym.controllers:NonlinearController",
                       "--reference", str(tmp_path / "none.csv"))
    assert code == 2 and f"not found at {tmp_path / 'none.csv'}" in err
    for policies, message in ((["bogus"], "--policies: 'bogus' has no results"),
                              (["nonlinear", "pid"], "'pid'")):
        code, _, err = cli("evaluate", "--policy", "wmr_gym.controllers:NonlinearController",
                           "--policies", *policies, "--out", str(tmp_path / "e"))
        assert code == 2 and message in err, (policies, err)
        assert not (tmp_path / "e").exists()


MY_TRACKER = '''
from wmr_gym.controllers import NonlinearController


class MyTracker(NonlinearController):
    """The nonlinear law, as a user's own module in their own folder."""
'''


@pytest.mark.slow(seconds=20)
def test_evaluate_a_tracker_in_the_current_folder_outside_the_clone(tmp_path):
    """From a folder that is not the clone, with the user's module there: the module is
    imported from the current folder and the reference ships with the package; the
    comparison names the best law of every gain set and the committed agents."""
    (tmp_path / "mytracker.py").write_text(MY_TRACKER)
    res = _run("evaluate", "--policy", "mytracker:MyTracker", "--suites", "caveats",
               "--policies", "nonlinear", "point_b_tuned", "ppo", "--no-progress",
               cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "| point_b_tuned (reference) |" in res.stdout and "| ppo (reference) |" in res.stdout
    assert "| MyTracker / best law |" in res.stdout and "| MyTracker / best agent |" in res.stdout
    assert "reference: wmr_gym:data/reference/results.csv" in res.stdout
    out = tmp_path / "wmr-gym-evaluation"
    config = __import__("json").loads((out / "config.json").read_text())
    assert config["baselines"] == ["nonlinear", "point_b_tuned", "ppo"]
    assert config["reference"] == "wmr_gym:data/reference/results.csv"
    assert (out / "results.csv").is_file()


def test_the_package_ships_the_data_the_commands_read():
    from wmr_gym.core.package_data import (
        AGENTS_REPORT,
        HYPERPARAMS,
        PRETRAINED,
        REFERENCE_REPORT,
        TUNED_GAINS,
    )

    for folder in (REFERENCE_REPORT, AGENTS_REPORT):
        assert (folder / "results.csv").is_file() and (folder / "config.json").is_file()
    assert (REFERENCE_REPORT / "posture_results.csv").is_file() and TUNED_GAINS.is_file()
    assert {f"{a}.yml" for a in ("ppo", "sac", "td3")} <= {p.name for p in HYPERPARAMS.iterdir()}
    assert len(list(PRETRAINED.glob("*/best_model.zip"))) == 14


@pytest.mark.slow
def test_evaluate_your_own_policy_against_the_committed_results(tmp_path):
    out = tmp_path / "e"
    res = _run("evaluate", "--policy", "wmr_gym.controllers:NonlinearController",
               "--suites", "caveats", "--no-progress", "--out", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    assert "NonlinearController / best law" in res.stdout
    assert "NonlinearController / best agent" in res.stdout
    assert "nonlinear (reference)" in res.stdout and "kanayama_tuned (reference)" in res.stdout
    config = __import__("json").loads((out / "config.json").read_text())
    assert {"python", "numpy", "numba", "gymnasium", "cpu", "numpy_simd",
            "numba_cpu"} <= set(config["versions"])
    _assert_reproduces_committed_nonlinear(out)


#: numpy without its AVX2 and AVX-512 loops, numba compiling for a generic x86-64 CPU.
SECOND_CODE_PATH = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR",
                    "NUMBA_CPU_NAME": "generic"}


def _assert_reproduces_committed_nonlinear(out):
    """The default-gain law's caveats rows in ``out`` are the committed ones: bit for
    bit on the reference's CPU and stack, else within the cross-CPU tolerance."""
    import json

    from wmr_gym.evaluation.compare import metrics_agree, read_results, reference_rtol

    ours = read_results(out / "results.csv")
    committed = ROOT / "baselines" / "report"
    # the run's own code paths (a test may disable numpy's SIMD loops in it), not this
    # process's, decide whether bit for bit applies
    rtol = reference_rtol(json.loads((committed / "config.json").read_text())["versions"],
                          here=json.loads((out / "config.json").read_text())["versions"])
    ref = {(r["scenario"], r["seed"]): r for r in read_results(committed / "results.csv")
           if r["suite"] == "caveats" and r["policy"] == "nonlinear"}
    assert len(ours) == len(ref) > 0
    metrics = ("position_rmse", "heading_rmse", "max_error", "final_error", "iae", "itae",
               "effort", "smoothness", "success")
    for row in ours:
        theirs = ref[(row["scenario"], row["seed"])]
        assert not metrics_agree(row, theirs, metrics, rtol), (row["scenario"], rtol)


@pytest.mark.slow(seconds=28)
def test_evaluate_on_a_second_code_path_reproduces_the_committed_results(tmp_path):
    """The CPU-dependent code paths switched to their generic ones (what another x86-64
    CPU may run) give the committed numbers within :data:`CROSS_CPU_RTOL`."""
    import json
    import os

    out = tmp_path / "e"
    env = {**os.environ, **SECOND_CODE_PATH, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    res = subprocess.run([sys.executable, "-m", "wmr_gym.cli", "evaluate", "--policy",
                          "wmr_gym.controllers:NonlinearController", "--suites", "caveats",
                          "--no-progress", "--out", str(out)], capture_output=True, text=True,
                         timeout=600, env=env, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    versions = json.loads((out / "config.json").read_text())["versions"]
    assert versions["numpy_simd"] == "baseline" and versions["numba_cpu"] == "generic"
    _assert_reproduces_committed_nonlinear(out)


def test_leaderboard_is_generated_from_committed_results(tmp_path):
    out = tmp_path / "board.md"
    res = _run("leaderboard", "--out", str(out), timeout=120)
    assert res.returncode == 0, res.stderr
    text = out.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) >= 6 and "`nonlinear`" in text and "`python baselines/report.py" in text
    assert str(ROOT) not in text and "`baselines/report` (" in text  # no machine's path
    harsh = [float(r.split("|")[5].split()[0]) for r in rows]
    assert harsh == sorted(harsh)  # ranked by the harsh IQM (the headline statistic)
    assert "×" in rows[0] and "stratified bootstrap CI" in text
    mine = tmp_path / "notes.md"
    mine.write_text("my notes")
    res = _run("leaderboard", "--out", str(mine), timeout=120)
    assert res.returncode == 2 and "not overwritten" in res.stderr
    assert mine.read_text() == "my notes"
