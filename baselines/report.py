"""Run the benchmark suites for the analytical baselines (and the pretrained agents).

    .venv/bin/python baselines/report.py [--suites standard caveats robustness]
                                         [--policies ...] [--agents DIR ...] [--no-agents]
                                         [--out baselines/report]

Writes ``report.md`` (tables), PNG figures, ``episode.gif`` (one animated
episode), ``results.csv`` (one row per episode) and ``config.json`` (the exact
scenarios, gains, agents and versions) into ``--out``. The pretrained agents
under ``agents/pretrained/`` are extra rows when the ``rl`` extra is installed.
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
PRETRAINED = HERE.parent / "agents" / "pretrained"


def pretrained_agents() -> list[Path]:
    """Agent directories under ``agents/pretrained`` (empty without the rl extra)."""
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        return []
    return sorted(p for p in PRETRAINED.glob("*") if (p / "config.json").is_file())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--suites", nargs="+", default=["standard", "caveats", "robustness"])
    parser.add_argument("--policies", nargs="+", default=list(BASELINES))
    parser.add_argument("--agents", nargs="+", type=Path,
                        help="agent directories (default: every one in agents/pretrained)")
    parser.add_argument("--no-agents", action="store_true", help="baselines only")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=HERE / "report",
                        help="report folder: new, empty or a report written before (replaced "
                             "atomically; a folder with other files is refused)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    dirs = [] if args.no_agents else (args.agents or pretrained_agents())
    try:  # validate everything before any work starts
        check_output_dir(args.out, REPORT_KIND)
        policies, suites = resolve_inputs(args.suites, args.policies, dirs)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    command = "python baselines/report.py " + " ".join(shlex.quote(a) for a in
                                                       (argv if argv is not None else sys.argv[1:]))
    timings = generate_report(policies, suites, args.out, args.seed, not args.no_progress,
                              "Evaluation report: analytical baselines"
                              + (" and SB3 agents" if dirs else ""), command.strip())
    print(f"report written to {args.out}/report.md ({sum(timings.values()):.1f} s of suites)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
