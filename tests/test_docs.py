"""The documentation: it builds with warnings as errors, and its pages exist
where the code and the README point."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_docs_build_with_warnings_as_errors(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    res = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                          str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    for name in ("UnicycleTrackingEnv", "unicycle_step", "NonlinearController", "OnnxPolicy",
                 "KernelParams", "check_output_dir"):
        assert name in api, name


def test_every_docs_reference_in_the_repository_exists():
    pattern = re.compile(r"docs/([\w\-]+\.md)")
    files = [*ROOT.glob("wmr_gym/**/*.py"), *ROOT.glob("tests/*.py"), ROOT / "README.md",
             *ROOT.glob("docs/*.md")]
    cited = {m for f in files for m in pattern.findall(f.read_text())}
    assert {"math.md", "architecture.md"} <= cited
    for page in cited:
        assert (ROOT / "docs" / page).is_file(), page


#: What a pointer outside the repository looks like: the notes folder beside a
#: checkout, and the name of the math page that lived there (built, so that this
#: file does not cite them itself).
OUTSIDE = ("/".join(("..", "shared")), "/".join(("shared", "docs")),
           "-".join(("tracking", "control.md")))


def test_nothing_points_outside_the_repository():
    for f in [*ROOT.glob("wmr_gym/**/*.py"), *ROOT.glob("tests/*.py"), ROOT / "README.md",
              *ROOT.glob("docs/*.md"), *ROOT.glob("baselines/**/*.md"),
              *ROOT.glob("agents/**/*.md")]:
        text = f.read_text()
        assert not any(pointer in text for pointer in OUTSIDE), f


def test_the_readme_is_a_guide_of_at_most_300_lines():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 300, len(lines)
    text = "\n".join(lines)
    for page in ("docs/math.md", "docs/architecture.md", "docs/protocol.md",
                 "docs/performance.md", "docs/development.md", "docs/reproducibility.md"):
        assert f"({page})" in text, page


def _script(name):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name.stem, name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_headline_is_generated_from_the_committed_report():
    headline = _script(ROOT / "baselines" / "readme_headline.py")
    text = (ROOT / "README.md").read_text()
    assert headline.with_block(text, headline.block()) == text, (
        "run python baselines/readme_headline.py")
    assert "| harsh |" in text
    assert any(f"**{verdict}**" in text for verdict in ("better", "on par", "worse"))


def test_the_performance_page_is_generated_from_the_committed_results():
    page = _script(ROOT / "benchmarks" / "performance_page.py")
    names = {p.stem for p in page.RESULTS.glob("*.json")}
    assert {"env_speed", "kernel_speed", "sb3_vec_env_speed", "harness_speed",
            "csv_reference"} <= names
    assert (ROOT / "docs" / "performance.md").read_text() == page.render(), (
        "run python benchmarks/performance_page.py")


def test_the_readme_tracker_example_runs_as_a_policy():
    """The README's ten-line law, run as the policy contract says: batched actions in
    [-1, 1] of the right shape, and it keeps the track."""
    import numpy as np

    import wmr_gym

    text = (ROOT / "README.md").read_text()
    code = text.split("A law in ten lines:")[1].split("```python")[1].split("```")[0]
    namespace = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - the README's own code
    env = wmr_gym.UnicycleTrackingEnv(trajectory="circle", conditions="ideal")
    policy = namespace["MyTracker"](env)
    obs, _ = env.reset(seed=0)
    batch, _ = policy.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 2) and np.all(np.abs(batch) <= 1)
    for _ in range(200):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated
    assert np.hypot(*info["error"][:2]) < 0.05
