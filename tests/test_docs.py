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
