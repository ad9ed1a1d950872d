"""Evaluate trained agents with the benchmark harness, next to the analytical baselines.

    .venv/bin/python agents/evaluate.py agents/pretrained/ppo agents/pretrained/sac \
        [--model best_model] [--suites standard] [--out agents/report]

Every agent runs the same suites, seeds and metrics as the baselines
(``baselines/report.py``); the report has the same tables and figures, with
the agents as extra rows, and a table of each agent against the best baseline.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from wmr_gym.controllers import BASELINES
from wmr_gym.evaluation.report import REPORT_KIND, generate_report, resolve_inputs
from wmr_gym.outputs import check_output_dir

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("agents", nargs="+", type=Path, help="agent directories")
    parser.add_argument("--model", default="best_model",
                        help="best_model (default), model (final) or a checkpoint stem")
    parser.add_argument("--suites", nargs="+", default=["standard"])
    parser.add_argument("--policies", nargs="+", default=list(BASELINES),
                        help="baselines to compare with")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=HERE / "report",
                        help="report folder: new, empty or a report written before (replaced "
                             "atomically; a folder with other files is refused)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:  # validate everything before any work starts
        check_output_dir(args.out, REPORT_KIND)
        policies, suites = resolve_inputs(args.suites, args.policies, args.agents, args.model)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    command = "python agents/evaluate.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    timings = generate_report(policies, suites, args.out, args.seed, not args.no_progress,
                              "Agents against the analytical baselines", command.strip())
    print(f"report written to {args.out}/report.md ({sum(timings.values()):.1f} s of suites)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
