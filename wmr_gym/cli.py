"""The ``wmr-gym`` command: the project's main jobs from one place.

    wmr-gym report    [--suites ...] [--policies ...] [--agents DIR ...] [--out DIR]
    wmr-gym evaluate  AGENT_DIR ... [--suites ...] [--out DIR]
    wmr-gym train     --algo ppo|sac|td3 [--conf FILE] [--out DIR] [--max-minutes M] ...
    wmr-gym export    AGENT_DIR [--model best_model] [--out FILE.onnx]
    wmr-gym leaderboard [REPORT_DIR ...] [--out LEADERBOARD.md]
    wmr-gym bench     [--mode quiet|contended|both] [--rounds N] [--seconds S]
    wmr-gym sweep gains [--laws ...] [--conditions ...] [--trials N] [--address ADDR]
    wmr-gym sweep seeds [--runs ppo:5 sac:3 td3:3] [--minutes 20] [--runs-dir DIR] ...
    wmr-gym sweep hparams [--algo ppo] [--trials N] [--minutes M] ...

``wmr-gym COMMAND --help`` explains every option with its unit and default.
Errors are one line naming the bad option, before any work starts (exit
status 2). The scripts ``baselines/report.py``, ``agents/evaluate.py`` and
``agents/train.py`` are thin wrappers of these commands with the defaults of
a clone of the repository.
"""

from __future__ import annotations

import argparse
import math
import shlex
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["main", "build_parser"]


def _add_report_options(p: argparse.ArgumentParser, default_suites: Sequence[str]) -> None:
    from wmr_gym.controllers import BASELINES
    from wmr_gym.evaluation.suites import SUITES

    p.add_argument("--suites", nargs="+", default=list(default_suites), choices=list(SUITES),
                   metavar="SUITE", help=f"suites to run, of {', '.join(SUITES)} "
                   f"(default: {' '.join(default_suites)})")
    p.add_argument("--policies", nargs="+", default=None, metavar="LAW",
                   help=f"analytical baselines to run, of {', '.join(BASELINES)} (default: "
                   "all); with evaluate --policy: the reference's policies to compare with, "
                   "laws with default or tuned gains (e.g. point_b_tuned) or agents (e.g. "
                   "ppo, pooled over its seeds) (default: every one)")
    p.add_argument("--seed", type=_SEED, default=0,
                   help="first seed; every policy sees the same seeds (default 0)")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="output folder (default: wmr-gym-report; evaluate --policy: "
                        "wmr-gym-evaluation): new, empty or one written before by the same "
                        "command (replaced atomically); a folder with other files is refused")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    _add_threads_option(p, ": the suites' batches are small, and a second thread would wait "
                        "whenever another process holds a core")
    p.add_argument("--workers", type=_COUNT, default=1, metavar="N",
                   help="processes that run the suites' scenarios side by side, one thread "
                   "each (default 1; make report uses 2): the same rows, but compute_us is "
                   "then measured with the other workers busy")


def _add_threads_option(p: argparse.ArgumentParser, why: str = "") -> None:
    p.add_argument("--threads", type=_COUNT, default=1, metavar="N",
                   help=f"torch and numba threads (default 1{why})")


def _at_least(low: int) -> Callable[[str], int]:
    """An argparse type: a whole number ``>= low`` (argparse names the option)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number >= {low}, got "
                                             f"{text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    parse.__name__ = f"whole number >= {low}"
    return parse


def _positive(unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite number ``> 0`` (in ``unit``)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be a finite number > 0{unit}, got {text!r}")
        return value

    parse.__name__ = "positive number"
    return parse


_COUNT, _SEED = _at_least(1), _at_least(0)


def _use_threads(n: int) -> None:
    """Run numba's team and torch on ``n`` threads (checked before). torch is set
    only where it is loaded already (the agents are loaded before the work starts):
    importing it for the laws alone would cost a second."""
    import numba

    from wmr_gym import set_threads

    set_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(n)


def _add_report(sub: Any) -> None:
    """The ``report`` subcommand's options."""
    from wmr_gym.evaluation.suites import SUITES

    rep = sub.add_parser("report", help="run the benchmark suites and write a report",
                         description="Run the benchmark suites for the analytical baselines "
                         "(and SB3 agents) and write report.md, results.csv, config.json "
                         "and figures into --out.")
    _add_report_options(rep, list(SUITES))
    rep.add_argument("--agents", nargs="+", type=Path, metavar="DIR",
                     help="agent directories (default: every one in --pretrained)")
    rep.add_argument("--pretrained", type=Path, default=None,
                     metavar="DIR", help="where the default agents are (default: the "
                     "committed agents that ship with wmr-gym; none without the rl extra)")
    rep.add_argument("--no-agents", action="store_true", help="baselines only")


def _add_evaluate(sub: Any) -> None:
    """The ``evaluate`` subcommand's options."""
    ev = sub.add_parser("evaluate", help="evaluate your tracker or agents against the "
                        "baselines", description="With --policy: run your policies on the "
                        "same scenarios and seeds as the committed baselines and print the "
                        "comparison with their results (--reference), without running them "
                        "again; results.csv and config.json go to --out. Without --policy: "
                        "run the agents and the baselines through the suites and write the "
                        "full report.")
    ev.add_argument("agents", nargs="*", type=Path, metavar="AGENT_DIR",
                    help="agent directories written by `wmr-gym train`")
    ev.add_argument("--policy", nargs="+", default=[], metavar="SPEC",
                    help="module:attr (a class with for_env(env) or predict(obs), an object "
                    "with predict, or a factory f(env)), an agent directory or an .onnx "
                    "file; the module is imported from the current folder first, as "
                    "`python -m` would")
    ev.add_argument("--reference", type=Path, default=None,
                    metavar="CSV", help="results to compare with (default: the committed "
                    "reference that ships with wmr-gym, every law with default and tuned "
                    "gains and the pretrained agents)")
    ev.add_argument("--model", default="best_model",
                    help="best_model (default), model (final) or a checkpoint stem")
    _add_report_options(ev, ("standard",))


def _add_train(sub: Any) -> None:
    """The ``train`` subcommand's options."""
    from wmr_gym.controllers.agent import ALGORITHMS
    from wmr_gym.evaluation.runner import TASKS

    tr = sub.add_parser("train", help="train a PPO, SAC or TD3 agent",
                        description="Train on the native vector env with rl-zoo3-format "
                        "hyperparameters; writes model.zip, best_model.zip, checkpoints/, "
                        "evaluations.csv and config.json into --out.")
    tr.add_argument("--algo", required=True, choices=ALGORITHMS)
    tr.add_argument("--conf", type=Path, metavar="FILE",
                    help="YAML file (default: the committed ALGO.yml that ships with "
                    "wmr-gym, agents/hyperparams/ in a clone)")
    tr.add_argument("--task", choices=list(TASKS), default="tracking",
                    help="the env: wmr_gym/UnicycleTracking-v0 (default) or "
                    "wmr_gym/UnicyclePosture-v0; the file's entry of that id is used")
    tr.add_argument("--env", default=None, metavar="ID", help="entry of the file "
                    "(default: the --task's id)")
    tr.add_argument("--out", type=Path, metavar="DIR", help="run directory (default "
                    "agents/runs/ALGO): new or empty, or the run that --resume continues")
    tr.add_argument("--n-timesteps", type=_COUNT, metavar="N", help="override the file's "
                    "n_timesteps [env steps]")
    tr.add_argument("--n-envs", type=_COUNT, metavar="N", help="override the file's n_envs")
    tr.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                    help="override entries of the file, e.g. learning_starts:100")
    tr.add_argument("--seed", type=_SEED, default=0, help="seed (default 0)")
    tr.add_argument("--action-mode", choices=["absolute", "residual"])
    tr.add_argument("--conditions", nargs="+", metavar="PRESET",
                    help="preset(s); several train on a mixture, e.g. realistic harsh")
    tr.add_argument("--resume", type=Path, metavar="CKPT", help="checkpoint .zip to "
                    "continue from (its run directory is --out)")
    tr.add_argument("--eval-freq", type=_COUNT, metavar="N",
                    help="env steps between held-out evaluations (default: 1/20 of the budget)")
    tr.add_argument("--eval-first", type=_COUNT, metavar="N",
                    help="env steps before the first evaluation; the gaps then double up "
                    "to --eval-freq, to time an early win (default: --eval-freq)")
    tr.add_argument("--no-time-to-beat", action="store_true",
                    help="skip the laws' run on the selection scenarios before training "
                    "(about 10 s a preset) and the time-to-beat lines")
    tr.add_argument("--eval-episodes", type=_COUNT, default=8, metavar="N",
                    help="episodes per held-out scenario (default 8)")
    tr.add_argument("--checkpoint-freq", type=_COUNT, metavar="N",
                    help="env steps between checkpoints (default: 1/5 of the budget)")
    tr.add_argument("--max-minutes", type=_positive(" [min]"), metavar="M",
                    help="wall-clock budget of training [min]")
    _add_threads_option(tr)
    tr.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    tr.add_argument("--no-tensorboard", action="store_true")


def _add_export(sub: Any) -> None:
    """The ``export`` subcommand's options."""
    ex = sub.add_parser("export", help="export an agent to ONNX (normalization inside)",
                        description="Write a trained agent as one ONNX graph from the raw "
                        "observation to the action, its VecNormalize statistics inside; run "
                        "it with wmr_gym.controllers.onnx_policy.OnnxPolicy (onnxruntime, no "
                        "torch). "
                        "Checks that its actions equal the SB3 model's on observations of "
                        "the agent's own env.")
    ex.add_argument("agent", type=Path, metavar="AGENT_DIR", help="agent directory")
    ex.add_argument("--model", default="best_model",
                    help="best_model (default), model (final) or a checkpoint stem")
    ex.add_argument("--out", type=Path, metavar="FILE",
                    help="the .onnx file to write (default: AGENT_DIR/MODEL.onnx)")
    ex.add_argument("--tolerance", type=_positive(), default=1e-5, metavar="TOL",
                    help="largest allowed difference of the actions (default 1e-5)")


def _add_leaderboard(sub: Any) -> None:
    """The ``leaderboard`` subcommand's options."""
    lb = sub.add_parser("leaderboard", help="write the leaderboard page from committed "
                        "results", description="A Markdown table of policies x conditions "
                        "presets (median position RMSE, CI, success) from report folders, "
                        "with the commit and the command of each row.")
    lb.add_argument("reports", nargs="*", type=Path, metavar="REPORT_DIR",
                    help="report folders (default: the committed reports that ship with "
                    "wmr-gym, baselines/report and agents/report in a clone)")
    lb.add_argument("--out", type=Path, metavar="FILE", default=Path("LEADERBOARD.md"),
                    help="the page to write (default: LEADERBOARD.md)")


def _add_bench(sub: Any) -> None:
    """The ``bench`` subcommand's options."""
    from wmr_gym.evaluation.bench import MODES

    be = sub.add_parser("bench", help="env throughput against Gymnasium's own envs",
                        description="Steps/s of the single env against Pendulum-v1 and of "
                        "the vector env against CartPoleVectorEnv, measured in the same run, "
                        "on a quiet machine and with one core busy.")
    be.add_argument("--seconds", type=_positive(" [s]"), default=1.0, metavar="S",
                    help="time per measurement [s] (default 1)")
    be.add_argument("--rounds", type=_COUNT, default=5, metavar="N",
                    help="alternations per comparison (default 5)")
    be.add_argument("--num-envs", type=_COUNT, default=4096, metavar="N",
                    help="rows of the vector envs (default 4096)")
    be.add_argument("--mode", choices=list(MODES), default="both",
                    help="quiet machine, one core busy, or both in one run (default)")
    be.add_argument("--json", type=Path, metavar="FILE",
                    help="also write the results to FILE (new, or a results file written "
                    "before), e.g. benchmarks/results/env_speed.json")


def _add_sweep(sub: Any) -> None:
    """The ``sweep`` subcommand's options."""
    from wmr_gym.controllers.agent import ALGORITHMS

    sw = sub.add_parser("sweep", help="sweeps on Ray: gains, training seeds, hyperparameters",
                        description="Sweeps on Ray Tune, one trial per core. gains: tune the "
                        "analytical laws' gains (Optuna), the same number of trials for every "
                        "law and preset, on the agents' model-selection scenarios with seeds "
                        "disjoint from the report's. seeds: train each --runs algorithm over its "
                        "seeds. hparams: an Optuna search of one algorithm's hyperparameters. "
                        "Starts a local Ray instance, or joins a cluster with --address; an "
                        "interrupted sweep resumes from --out. Needs the ray extra.")
    sw.add_argument("what", choices=["gains", "seeds", "hparams"], help="what to sweep")
    sw.add_argument("--laws", nargs="+", default=["linearized", "nonlinear", "point_b",
                                                  "kanayama"], metavar="LAW",
                    help="gains: laws to tune (default: the four feedback laws)")
    sw.add_argument("--conditions", nargs="+", metavar="PRESET",
                    help="gains: presets to tune for (default: all three); seeds, hparams: "
                    "the training preset(s), several a mixture (default: the file's)")
    sw.add_argument("--trials", type=_COUNT, default=40, metavar="N",
                    help="gains: Optuna trials per law and preset, the same for all (default "
                    "40); hparams: training runs (default 40)")
    sw.add_argument("--episodes", type=_COUNT, default=8, metavar="N",
                    help="gains: episodes per selection scenario and trial (default 8)")
    sw.add_argument("--runs", nargs="+", default=["ppo:5", "sac:3", "td3:3"],
                    metavar="ALGO:N", help="seeds: seeds per algorithm, from --first-seed "
                    "(default ppo:5 sac:3 td3:3)")
    sw.add_argument("--first-seed", type=_SEED, default=0, metavar="S",
                    help="seeds: the first training seed (default 0)")
    sw.add_argument("--algo", choices=ALGORITHMS, default="ppo",
                    help="hparams: the algorithm to search (default ppo)")
    sw.add_argument("--minutes", nargs="+", default=["20"], metavar="[ALGO:]M",
                    help="seeds, hparams: wall-clock budget per run [min], one for all or per "
                    "algorithm, e.g. 20 or ppo:20 sac:12 (default 20)")
    sw.add_argument("--eval-freq", type=_COUNT, metavar="N",
                    help="seeds, hparams: env steps between held-out evaluations (default: "
                    "1/20 of the budget)")
    sw.add_argument("--eval-first", type=_COUNT, metavar="N",
                    help="seeds, hparams: env steps before the first evaluation; the gaps "
                    "then double up to --eval-freq (default: --eval-freq)")
    sw.add_argument("--conf-dir", type=Path, default=None,
                    metavar="DIR", help="seeds, hparams: the ALGO.yml hyperparameter files "
                    "(default: the committed ones that ship with wmr-gym)")
    sw.add_argument("--runs-dir", type=Path, metavar="DIR",
                    help="seeds, hparams: parent of the run directories (default DIR/runs)")
    sw.add_argument("--out", type=Path, default=Path("wmr-gym-sweep"), metavar="DIR",
                    help="folder of the sweep's table and its Ray experiments "
                    "(default wmr-gym-sweep)")
    sw.add_argument("--gains-file", type=Path, metavar="FILE",
                    help="gains: where the tuned gains go (default DIR/tuned_gains.json; the "
                    "committed ones are wmr_gym/data/tuned_gains.json)")
    sw.add_argument("--continue-from", type=Path, metavar="CSV",
                    help="gains: go on with the searches of this earlier trials table (e.g. "
                    "baselines/tuning/trials_posture.csv): the sampler is told its trials, "
                    "--trials more run, and DIR/trials.csv holds both")
    sw.add_argument("--address", metavar="ADDR", help="join this Ray cluster "
                    "(e.g. auto or ray://head:10001) instead of starting a local one")


def build_parser() -> argparse.ArgumentParser:
    """The ``wmr-gym`` parser with its subcommands."""
    parser = argparse.ArgumentParser(prog="wmr-gym", description="The project's main jobs: "
                                     "benchmark reports, agent evaluation, training, speed.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    _add_report(sub)
    _add_evaluate(sub)
    _add_train(sub)
    _add_export(sub)
    _add_leaderboard(sub)
    _add_bench(sub)
    _add_sweep(sub)
    parser.subcommands = sub.choices  # type: ignore[attr-defined]
    return parser


def _command_line(argv: Sequence[str], prog: str) -> str:
    return (prog + " " + " ".join(shlex.quote(a) for a in argv)).strip()


def _onnx_exports(policies: Mapping[str, Any], folder: Path) -> dict[str, Any]:
    """The first training run of each tracking agent's algorithm exported to ONNX in
    ``folder`` (the frontier's ONNX points), where the ``onnx`` extra is installed."""
    import importlib.util

    if any(importlib.util.find_spec(m) is None for m in ("onnx", "onnxruntime")):
        return {}
    from wmr_gym import ENV_ID
    from wmr_gym.controllers.agent import Agent
    from wmr_gym.controllers.onnx_policy import OnnxPolicy
    from wmr_gym.evaluation.harness import policy_groups
    from wmr_gym.sb3.export import export_onnx

    trackers = [name for name, agent in policies.items()
                if isinstance(agent, Agent) and agent.env_id == ENV_ID]
    first = [policies[runs[0]] for runs in policy_groups(trackers).values()]
    return {f"{a.name} (ONNX)": OnnxPolicy(export_onnx(a, folder / f"{a.name}.onnx"))
            for a in first}


def _report(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: Sequence[str],
            prog: str) -> int:
    from wmr_gym.controllers import BASELINES
    from wmr_gym.core.outputs import check_output_dir
    from wmr_gym.evaluation.report import REPORT_KIND, generate_report, resolve_inputs

    if args.command == "evaluate" and args.policy:
        return _compare(args, parser, argv, prog)
    if args.command == "evaluate" and not args.agents:
        parser.error("give agent directories or --policy SPEC")
    args.out = args.out or Path("wmr-gym-report")
    try:  # everything is checked before any work starts
        check_output_dir(args.out, REPORT_KIND)  # first: it restores what a kill left
        if args.command == "report":
            dirs = [] if args.no_agents else (args.agents or _pretrained(args.pretrained))
            title = ("Evaluation report: analytical baselines"
                     + (" and SB3 agents" if dirs else ""))
            model = "best_model"
        else:
            dirs, model = args.agents, args.model
            title = "Agents against the analytical baselines"
        args.policies = args.policies or list(BASELINES)
        policies, suites = resolve_inputs(args.suites, args.policies, dirs, model)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        parser.error(str(exc))
    _use_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        # the frontier is the standard suite's: without it, nothing to export
        onnx = _onnx_exports(policies, Path(tmp)) if "standard" in suites else {}
        timings = generate_report(policies, suites, args.out, args.seed, not args.no_progress,
                                  title, _command_line(argv, prog), workers=args.workers,
                                  frontier_policies=onnx)
    print(f"report written to {args.out}/report.md ({sum(timings.values()):.1f} s of suites)")
    return 0


def _compare(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: Sequence[str],
             prog: str) -> int:
    from wmr_gym.core.outputs import check_output_dir, replace_output_dir
    from wmr_gym.core.package_data import REFERENCE_RESULTS, shown
    from wmr_gym.evaluation.compare import (
        EVALUATION_KIND,
        check_compared,
        check_reference,
        comparison_table,
        load_policy,
        read_results,
        write_results,
    )
    from wmr_gym.evaluation.harness import run_suite
    from wmr_gym.evaluation.runner import check_policy
    from wmr_gym.evaluation.suites import get_suite

    out = args.out or Path("wmr-gym-evaluation")
    reference_file = args.reference or REFERENCE_RESULTS
    try:  # everything is checked before any work starts
        check_output_dir(out, EVALUATION_KIND)  # first: it restores what a kill left
        if "posture" in args.suites:
            raise ValueError("--suites posture: --policy compares tracking policies with the "
                             "committed tracking results; run a posture policy with "
                             "wmr_gym.evaluation.run_posture_episodes or `wmr-gym report "
                             "--suites posture`")
        policies = {}
        for spec in [*args.policy, *map(str, args.agents)]:
            name, factory = load_policy(spec)
            if name in policies:
                raise ValueError(f"--policy {spec}: the name {name!r} is taken")
            policies[name] = factory
        suites = {s: get_suite(s) for s in args.suites}
        reference = read_results(reference_file)
        baselines = check_compared(args.policies, check_reference(reference, suites,
                                                                  args.seed),
                                   shown(reference_file))
        taken = sorted(set(policies) & set(baselines))
        if taken:
            raise ValueError(f"--policy: the name {taken[0]!r} is a reference policy's")
        for name, factory in policies.items():  # one decision each, before the suites
            check_policy(name, factory, next(iter(suites.values()))[0], args.seed)
    except (ValueError, FileNotFoundError, ImportError) as exc:
        parser.error(str(exc))
    _use_threads(args.threads)
    rows = []
    for suite, scenarios in suites.items():
        suite_rows, _ = run_suite(policies, scenarios, args.seed, suite=suite,
                                  progress=not args.no_progress, workers=args.workers)
        rows += suite_rows
        print(f"\n## {suite} suite: median position RMSE [m] (95% CI); reference: "
              f"{shown(reference_file)}\n")
        print(comparison_table(suite_rows, reference, list(policies), baselines))
    config = {"command": _command_line(argv, prog), "seed": args.seed,
              "policies": {n: s for n, s in zip(policies, [*args.policy,
                                                           *map(str, args.agents)],
                                                strict=True)},
              "suites": {s: [sc.to_dict() for sc in scs] for s, scs in suites.items()},
              "reference": shown(reference_file), "baselines": baselines}
    replace_output_dir(out, EVALUATION_KIND, lambda folder: write_results(folder, rows, config))
    print(f"\nresults written to {out}/results.csv and {out}/config.json")
    return 0


def _pretrained(folder: Path | None) -> list[Path]:
    """Agent directories in ``folder`` (default: the committed agents; none without the
    rl extra)."""
    from wmr_gym.core.package_data import PRETRAINED

    folder = PRETRAINED if folder is None else folder
    if not folder.is_dir():
        raise FileNotFoundError(f"--pretrained: not found at {folder}")
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        return []
    return sorted(p for p in folder.glob("*") if (p / "config.json").is_file())


def _train(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: Sequence[str],
           prog: str) -> int:
    try:
        import torch  # noqa: F401 - the rl extra
        import yaml

        from wmr_gym.sb3.hyperparams import override_entry, read_hyperparams
        from wmr_gym.sb3.training import check_resume, check_run_dir, train
    except ImportError as exc:
        parser.error(f"train needs the rl extra (pip install 'wmr-gym[rl]'): {exc}")
    from wmr_gym import POSTURE_ENV_ID
    from wmr_gym.core.outputs import portable_path
    from wmr_gym.core.package_data import HYPERPARAMS, require_file
    from wmr_gym.evaluation.runner import TASKS

    env_id = args.env or TASKS[args.task].env_id
    root = getattr(args, "agents_dir", None) or Path("agents")  # a clone's agents/ folder
    out = args.out or root / "runs" / args.algo
    conf = args.conf or HYPERPARAMS / f"{args.algo}.yml"
    try:  # before any work: an existing run is continued with --resume, never overwritten
        require_file(conf, "--conf")
        check_run_dir(out, args.resume)
        if args.env and args.task != "tracking":
            raise ValueError("--env and --task: give one of them")
        spec = read_hyperparams(conf, env_id)
        overrides = {}
        for item in args.hyperparams:
            key, sep, value = item.partition(":")
            if not sep:
                raise ValueError(f"--hyperparams: expected KEY:VALUE, got {item!r}")
            overrides[key] = yaml.safe_load(value)
        if args.action_mode and env_id == POSTURE_ENV_ID:
            raise ValueError("--action-mode: the posture task's actions are absolute")
        spec = override_entry(spec.raw, overrides, action_mode=args.action_mode,
                              conditions=args.conditions, n_timesteps=args.n_timesteps,
                              n_envs=args.n_envs)
        if args.resume is not None:
            check_resume(args.resume, args.algo, spec, env_id)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    _use_threads(args.threads)
    config = train(args.algo, spec, out, seed=args.seed, source=portable_path(conf),
                   resume=args.resume, eval_freq=args.eval_freq, eval_first=args.eval_first,
                   time_to_beat=not args.no_time_to_beat,
                   eval_episodes=args.eval_episodes, checkpoint_freq=args.checkpoint_freq,
                   max_seconds=60 * args.max_minutes if args.max_minutes else None,
                   progress_bar=not args.no_progress,
                   tensorboard=False if args.no_tensorboard else None,
                   command=_command_line(argv, prog), env_id=env_id)
    what = ("mean time to success (failures count twice the time limit)"
            if env_id == POSTURE_ENV_ID else "median position RMSE")
    cloned = config.get("pretrain")
    pretrained = f", {cloned['seconds']} s of it pretraining" if cloned else ""
    print(f"trained {config['trained_timesteps']} steps in {config['train_seconds']} s"
          f"{pretrained} ({config['steps_per_second']} steps/s of RL); best held-out {what} "
          f"{config['best_held_out_score']:.4f}; saved to {out}")
    return 0


def _export(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    try:
        import onnxruntime  # noqa: F401

        from wmr_gym.controllers.onnx_policy import OnnxPolicy
        from wmr_gym.sb3 import load_agent
        from wmr_gym.sb3.export import check_export_target, export_onnx
    except ImportError as exc:
        parser.error(f"export needs the rl and onnx extras (pip install 'wmr-gym[rl,onnx]'): "
                     f"{exc}")
    out = args.out or args.agent / f"{args.model}.onnx"
    try:
        if not (args.agent / "config.json").is_file():
            raise FileNotFoundError(f"AGENT_DIR: no agent config at {args.agent / 'config.json'}")
        check_export_target(out, "--out")
        agent = load_agent(args.agent, args.model)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    from wmr_gym.sb3.vec_env import make_sb3_vec_env

    env = make_sb3_vec_env(64, seed=0, env_id=agent.env_id, **agent.env_kwargs)
    obs = np.concatenate([env.reset(), *(env.step(np.random.default_rng(k).uniform(
        -1, 1, (64, 2)).astype(np.float32))[0] for k in range(3))])
    diffs: list[float] = []
    robots = env.groups[0]  # for the law of an agent with a prior

    def check(tmp: Path) -> None:
        diffs.append(float(np.max(np.abs(OnnxPolicy(tmp)(robots).predict(obs)[0]
                                         - agent(robots).predict(obs)[0]))))
        if diffs[-1] > args.tolerance:
            raise _ExportMismatch

    try:
        export_onnx(agent, out, check=check)
    except _ExportMismatch:
        kept = f"; {out} is as it was" if out.exists() else ""
        print(f"{parser.prog}: error: exported actions differ from the model's by "
              f"{diffs[-1]:.2e} > {args.tolerance:g}; nothing written{kept}", file=sys.stderr)
        return 1
    print(f"wrote {out}: actions equal the SB3 model's to {diffs[-1]:.1e} on {len(obs)} "
          f"observations of its env")
    return 0


class _ExportMismatch(Exception):
    """The exported graph's actions are further from the model's than ``--tolerance``."""


def _leaderboard(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from wmr_gym.core.outputs import atomic_write_text
    from wmr_gym.evaluation.leaderboard import DEFAULT_REPORTS, leaderboard_markdown

    reports = args.reports or list(DEFAULT_REPORTS)
    try:
        if args.out.exists() and not args.out.is_file():
            raise ValueError(f"--out: {args.out} is not a file")
        if args.out.is_file() and not args.out.read_text().startswith("# Leaderboard"):
            raise ValueError(f"--out: {args.out} is not a leaderboard page; not overwritten")
        text = leaderboard_markdown(reports)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    atomic_write_text(args.out, text)
    ranked = sum(1 for line in text.splitlines() if line[:3].strip("| ").isdigit())
    print(f"wrote {args.out} ({ranked} policies)")
    return 0


def _bench(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: Sequence[str],
           prog: str) -> int:
    from wmr_gym.core.outputs import check_benchmark_file, write_benchmark_results

    try:
        if args.json is not None:
            check_benchmark_file(args.json)
    except ValueError as exc:
        parser.error(str(exc))
    from wmr_gym.evaluation.bench import MODES, run

    records = []
    for contended in MODES[args.mode]:
        records += run(args.num_envs, args.seconds, args.rounds, contended)
    if args.json is not None:
        write_benchmark_results(args.json, "env_speed", _command_line(argv, prog), records)
        print(f"results written to {args.json}")
    return 0


def main(argv: Sequence[str] | None = None, prog: str = "wmr-gym",
         defaults: dict[str, object] | None = None) -> int:
    """Run ``wmr-gym`` with ``argv`` (default: the process's arguments).

    ``prog`` names the command in messages and in the reports' recorded
    command line; ``defaults`` overrides option defaults of the subcommand
    (the wrapper scripts pass the folders of a clone).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    _restore_output(argv)
    if argv and argv[0] in parser.subcommands:
        sub = parser.subcommands[argv[0]]
        sub.prog = prog if prog != "wmr-gym" else f"wmr-gym {argv[0]}"
        sub.set_defaults(**(defaults or {}))
    args = parser.parse_args(argv)
    sub = parser.subcommands[args.command]
    shown = argv[1:] if prog != "wmr-gym" else argv
    if args.command in ("report", "evaluate"):
        return _report(args, sub, shown, prog)
    if args.command == "train":
        return _train(args, sub, shown, prog)
    if args.command == "export":
        return _export(args, sub)
    if args.command == "leaderboard":
        return _leaderboard(args, sub)
    if args.command == "sweep":
        return _sweep(args, sub, shown, prog)
    return _bench(args, sub, shown, prog)


def _restore_output(argv: Sequence[str]) -> None:
    """Before parsing, undo what a killed ``report``/``evaluate`` left beside its
    ``--out`` folder (:func:`~wmr_gym.core.outputs.clean_stale_temporaries`):
    an old output a kill moved aside comes back even if this run is refused."""
    if not argv or argv[0] not in ("report", "evaluate"):
        return
    outs = [b for a, b in zip(argv, argv[1:], strict=False) if a == "--out"]
    outs += [a.split("=", 1)[1] for a in argv if a.startswith("--out=")]
    defaults = ["wmr-gym-report"] + (["wmr-gym-evaluation"] if argv[0] == "evaluate" else [])
    from wmr_gym.core.outputs import clean_stale_temporaries

    for out in outs or defaults:
        path = Path(out).resolve()
        if out and path.parent.is_dir():
            clean_stale_temporaries(path)


def _sweep(args: argparse.Namespace, parser: argparse.ArgumentParser, argv: Sequence[str],
           prog: str) -> int:
    try:
        import ray  # noqa: F401
        import ray.tune  # noqa: F401
    except ImportError as exc:
        parser.error(f"sweep needs the ray extra (pip install 'wmr-gym[ray]'): {exc}")
    from wmr_gym.robot.conditions import CONDITIONS

    bad = sorted(set(args.conditions or ()) - set(CONDITIONS))
    if bad:
        parser.error(f"--conditions: unknown preset(s) {bad}; choose from {sorted(CONDITIONS)}")
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out: {args.out} is a file")
    if args.what == "gains":
        return _sweep_gains(args, parser)
    try:
        from wmr_gym.controllers.agent import ALGORITHMS
        from wmr_gym.sweeps.training import sweep_hyperparams, sweep_seeds
    except ImportError as exc:
        parser.error(f"sweep {args.what} needs the rl extra too: {exc}")
    from wmr_gym.core.package_data import HYPERPARAMS, require_file

    runs_dir = args.runs_dir or args.out / "runs"
    try:
        runs = {}
        for item in args.runs:
            algo, sep, count = item.partition(":")
            if algo not in ALGORITHMS or not sep or not count.isdigit() or int(count) < 1:
                raise ValueError(f"--runs: expected ALGO:N with ALGO in {ALGORITHMS} and N >= 1, "
                                 f"got {item!r}")
            runs[algo] = range(args.first_seed, args.first_seed + int(count))
        minutes = _per_algo(args.minutes, list(runs) if args.what == "seeds" else [args.algo])
        conf_dir = args.conf_dir or HYPERPARAMS
        conf = {a: require_file(conf_dir / f"{a}.yml", "--conf-dir")
                for a in (runs if args.what == "seeds" else [args.algo])}
        evaluation = {key: getattr(args, key) for key in ("eval_freq", "eval_first")
                      if getattr(args, key) is not None}
        if args.what == "seeds":
            rows = sweep_seeds(runs, minutes, conf, runs_dir, args.out,
                               conditions=args.conditions, address=args.address,
                               command=_command_line(argv, prog), evaluation=evaluation)
        else:
            rows = sweep_hyperparams(args.algo, args.trials, minutes[args.algo],
                                     conf[args.algo], runs_dir, args.out, seed=args.first_seed,
                                     conditions=args.conditions, address=args.address,
                                     evaluation=evaluation)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    table = args.out / ("seeds.csv" if args.what == "seeds" else f"hparams-{args.algo}.csv")
    for row in rows:
        print(f"{row['algo']:4s} seed {row['seed']}: best held-out score "
              f"{row['best_held_out_score']} after {row['trained_timesteps']} steps "
              f"({row['status']}) in {row['run']}")
    print(f"{len(rows)} runs; table in {table}")
    return 0


def _per_algo(items: Sequence[str], algos: Sequence[str]) -> dict[str, float]:
    """``["20"]`` or ``["ppo:20", "sac:12"]`` as minutes per algorithm."""
    out: dict[str, float] = {}
    for item in items:
        algo, sep, value = item.rpartition(":")
        try:
            minutes = float(value)
        except ValueError:
            minutes = float("nan")
        if not minutes > 0 or (sep and algo not in algos):
            raise ValueError(f"--minutes: expected M > 0 or ALGO:M for ALGO in {list(algos)}, "
                             f"got {item!r}")
        for a in ([algo] if sep else algos):
            out[a] = minutes
    missing = sorted(set(algos) - set(out))
    if missing:
        raise ValueError(f"--minutes: no budget for {missing}")
    return out


def _sweep_gains(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from wmr_gym.controllers.gains import GAIN_SPACES
    from wmr_gym.sweeps.gains import check_sweep_outputs, earlier_trials, sweep_gains

    unknown = sorted(set(args.laws) - set(GAIN_SPACES))
    if unknown:
        parser.error(f"--laws: no gain space for {unknown}; tunable: {sorted(GAIN_SPACES)}")
    conditions = args.conditions or ["ideal", "realistic", "harsh"]
    try:
        check_sweep_outputs(args.out, args.gains_file)
        if args.continue_from is not None:
            earlier_trials(args.continue_from, args.laws, conditions, args.episodes)
    except ValueError as exc:
        parser.error(str(exc))
    result = sweep_gains(args.laws, conditions, args.trials, args.out,
                         episodes=args.episodes, address=args.address,
                         gains_file=args.gains_file, continue_from=args.continue_from)
    # this sweep's searches only: the file also keeps earlier sweeps' times
    seconds = sum(result["wall_time_s"][cond][law] for cond in conditions for law in args.laws)
    print(f"tuned gains written to {args.gains_file or args.out / 'tuned_gains.json'}; "
          f"trials in {args.out / 'trials.csv'} ({seconds:.0f} s of tuning)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
