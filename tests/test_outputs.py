"""Output folders: nothing a user owns is lost, and an old output survives any
failure of the run that replaces it."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from wmr_gym.cli import main
from wmr_gym.core import outputs
from wmr_gym.core.outputs import MANIFEST, check_output_dir, replace_output_dir

ROOT = Path(__file__).resolve().parents[1]


def _write(folder, names=("report.md", "results.csv")):
    for name in names:
        (folder / name).write_text(name)


def test_new_and_empty_folders_are_accepted(tmp_path):
    assert check_output_dir(tmp_path / "new", "report") == (tmp_path / "new").resolve()
    (tmp_path / "empty").mkdir()
    check_output_dir(tmp_path / "empty", "report")


def test_files_and_foreign_folders_are_refused(tmp_path):
    (tmp_path / "file").write_text("mine")
    with pytest.raises(ValueError, match="is a file"):
        check_output_dir(tmp_path / "file", "report")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match="did not write .*thesis.tex"):
        replace_output_dir(mine, "report", _write)
    assert (mine / "thesis.tex").read_text() == "precious"


def test_an_output_is_replaced_but_files_added_to_it_are_refused(tmp_path):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["kind"] == "report" and manifest["files"] == ["report.md", "results.csv"]
    replace_output_dir(out, "report", lambda f: _write(f, ("report.md",)))
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "report.md"]
    (out / "notes.txt").write_text("my notes")
    with pytest.raises(ValueError, match="notes.txt"):
        replace_output_dir(out, "report", _write)
    assert (out / "notes.txt").read_text() == "my notes"
    with pytest.raises(ValueError, match="did not write"):
        check_output_dir(out, "evaluation")  # another kind


def test_old_output_survives_a_failing_run_and_a_failing_swap(tmp_path, monkeypatch):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)

    def broken(folder):
        (folder / "report.md").write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        replace_output_dir(out, "report", broken)
    assert (out / "report.md").read_text() == "report.md"
    real = os.replace

    def failing_replace(src, dst):  # the final move fails, as on a full disk
        if Path(dst) == out and ".tmp-" in str(src):
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", failing_replace)
    with pytest.raises(OSError, match="No space"):
        replace_output_dir(out, "report", lambda f: _write(f, ("new.md",)))
    assert (out / "report.md").read_text() == "report.md"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no debris


@pytest.mark.slow
def test_outputs_get_the_permissions_of_a_file_created_in_place(tmp_path):
    # tempfile makes its files 0600 and its folders 0700: a report or a model written
    # through it would be unreadable by the group and others
    before = os.umask(0o022)
    try:
        outputs.atomic_write_text(tmp_path / "a.json", "{}")
        replace_output_dir(tmp_path / "out", "report",
                           lambda folder: (folder / "r.md").write_text("x"))
    finally:
        os.umask(before)
    assert (tmp_path / "a.json").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o755
    assert (tmp_path / "out" / "r.md").stat().st_mode & 0o777 == 0o644


def test_a_killed_run_is_cleaned_up_by_the_next(tmp_path):
    out = tmp_path / "report"
    script = (f"import os, pathlib, signal; from wmr_gym.core.outputs import replace_output_dir\n"
              f"def w(folder):\n"
              f"    (folder / 'report.md').write_text('x')\n"
              f"    os.kill(os.getpid(), signal.SIGKILL)\n"
              f"replace_output_dir({str(out)!r}, 'report', w)\n")
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT)
    assert proc.returncode == -9
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".report.tmp-")
    replace_output_dir(out, "report", _write)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_run_killed_between_the_renames_gets_its_old_output_back(tmp_path):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)
    old = tmp_path / ".report.old-abc"
    os.replace(out, old)  # what a kill right after the first rename leaves
    replace_output_dir(out, "report", lambda f: _write(f, ("report.md",)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_refused_rerun_still_restores_the_output_a_kill_moved_aside(tmp_path, capsys):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)
    os.replace(out, tmp_path / ".report.old-999999999-x")  # killed between the renames
    with pytest.raises(SystemExit) as info:  # refused: an unknown suite
        main(["report", "--no-agents", "--suites", "bogus", "--out", str(out)])
    assert info.value.code == 2 and "bogus" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
    assert (out / "report.md").read_text() == "report.md"


def test_the_first_rename_failing_leaves_no_placeholder(tmp_path, monkeypatch):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)
    real = os.replace

    def full_disk(src, dst):
        if Path(src) == out:
            raise OSError(28, "No space left on device")
        return real(src, dst)

    monkeypatch.setattr(outputs.os, "replace", full_disk)
    with pytest.raises(OSError, match="No space"):
        replace_output_dir(out, "report", lambda f: _write(f, ("new.md",)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_live_runs_swap_is_left_alone(tmp_path):
    out = tmp_path / "report"
    replace_output_dir(out, "report", _write)
    mine = tmp_path / f".report.old-{os.getpid()}-x"
    os.replace(out, mine)  # this process is alive: its swap is in progress
    check_output_dir(out, "report")
    assert mine.is_dir() and not out.exists()
    os.replace(mine, out)


@pytest.mark.slow
def test_report_script_refuses_a_foreign_out_before_any_work(tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "data.csv").write_text("1,2")
    for script in ("baselines/report.py", "agents/evaluate.py"):
        args = [sys.executable, script, "--out", str(mine), "--suites", "caveats"]
        if script.startswith("agents"):
            args.insert(2, "agents/pretrained/ppo_s0")
        proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert proc.returncode == 2, proc.stderr
        assert "did not write" in proc.stderr and "Traceback" not in proc.stderr
        assert (mine / "data.csv").read_text() == "1,2"
    (tmp_path / "file.txt").write_text("x")
    proc = subprocess.run([sys.executable, "baselines/report.py", "--out",
                           str(tmp_path / "file.txt")], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and "is a file" in proc.stderr


@pytest.mark.slow
def test_training_refuses_an_existing_run_without_resume(tmp_path):
    pytest.importorskip("stable_baselines3")
    from wmr_gym.sb3.training import check_run_dir

    run = tmp_path / "run"
    run.mkdir()
    (run / "model.zip").write_text("an earlier run")
    with pytest.raises(ValueError, match="not empty.*--resume"):
        check_run_dir(run)
    other = tmp_path / "other.zip"
    other.write_text("x")
    with pytest.raises(ValueError, match="not one of its own"):
        check_run_dir(run, other)
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        check_run_dir(tmp_path / "new", tmp_path / "missing.zip")
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "rl_model_8_steps.zip").write_text("x")
    check_run_dir(run, run / "checkpoints" / "rl_model_8_steps.zip")
    proc = subprocess.run([sys.executable, "agents/train.py", "--algo", "ppo", "--out",
                           str(run)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "not empty" in proc.stderr
    assert (run / "model.zip").read_text() == "an earlier run"


def test_versions_name_the_software_that_makes_the_numbers(monkeypatch):
    import sys
    import types

    import numpy as np

    from wmr_gym.core.outputs import software_versions

    monkeypatch.delitem(sys.modules, "ray", raising=False)
    versions = software_versions()
    assert versions["numpy"] == np.__version__
    for key in ("python", "numba", "gymnasium", "cpu"):
        assert versions[key], key
    assert "ray" not in versions  # not imported by this process: not used for the numbers
    monkeypatch.setitem(sys.modules, "ray", types.SimpleNamespace(__version__="9.9.9"))
    assert software_versions()["ray"] == "9.9.9"
    if "torch" in sys.modules:
        assert versions["torch"] == sys.modules["torch"].__version__


def test_benchmark_results_refuse_a_file_they_did_not_write(tmp_path):
    mine = tmp_path / "notes.json"
    mine.write_text('{"my": "notes"}')
    with pytest.raises(ValueError, match="not a benchmark results file; not overwritten"):
        outputs.check_benchmark_file(mine)
    assert mine.read_text() == '{"my": "notes"}'
    with pytest.raises(ValueError, match="no folder"):
        outputs.check_benchmark_file(tmp_path / "nowhere" / "x.json")
    path = outputs.check_benchmark_file(tmp_path / "speed.json")
    outputs.write_benchmark_results(path, "env_speed", "wmr-gym bench", [{"ratio": 1.0}])
    data = __import__("json").loads(path.read_text())
    assert data["benchmark"] == "env_speed" and data["results"] == [{"ratio": 1.0}]
    assert {"cpu", "numpy_simd", "numba_cpu", "numpy"} <= set(data["versions"])
    assert outputs.check_benchmark_file(path) == path  # its own file may be replaced
