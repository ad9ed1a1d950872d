"""Write the README's headline table from the committed reference report.

    .venv/bin/python baselines/readme_headline.py          # rewrite the block in README.md
    .venv/bin/python baselines/readme_headline.py --check  # exit 1 if it is stale

The block between ``<!-- headline:start -->`` and ``<!-- headline:end -->`` is
generated from ``baselines/report/results.csv`` by the same code as the report's own
headline (``wmr_gym.evaluation.headline``), so the README and the report cannot disagree;
``tests/test_docs.py`` checks it is current.
"""

import argparse
import sys
from pathlib import Path

from wmr_gym.evaluation.compare import read_results
from wmr_gym.evaluation.headline import (
    README_END,
    README_START,
    headline,
    headline_lines,
    headline_table,
)

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
REPORT = ROOT / "baselines" / "report"


def block(report: Path = REPORT) -> str:
    """The generated block, markers included: the standard suite's headline, then the
    held-out suite's table when the report ran it."""
    rows = read_results(report / "results.csv")
    entries, held = headline(rows), headline(rows, suite="holdout")
    tail = (["", "On the held-out references (`holdout` suite: families and initial errors "
             "no agent trained or was selected on and no gain was tuned on; the best law "
             "chosen on it):", "", *headline_table(held)] if held else [])
    return "\n".join([README_START, "", *headline_table(entries), "", *headline_lines(entries),
                      *tail, "", README_END])


def with_block(text: str, new_block: str) -> str:
    """``text`` with its headline block replaced by ``new_block``."""
    start, end = text.index(README_START), text.index(README_END) + len(README_END)
    return text[:start] + new_block + text[end:]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the block is stale")
    args = parser.parse_args()
    text = README.read_text()
    new = with_block(text, block())
    if args.check:
        if new != text:
            print("README.md's headline is stale: run python baselines/readme_headline.py",
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    print(f"wrote the headline block of {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
