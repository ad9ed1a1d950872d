"""Train a PPO, SAC or TD3 agent on wmr_gym/UnicycleTracking-v0.

Examples
--------
    python agents/train.py --algo ppo                      # agents/hyperparams/ppo.yml
    python agents/train.py --algo sac --max-minutes 20 --out agents/pretrained/sac
    python agents/train.py --algo ppo --action-mode absolute --out agents/runs/ppo_abs
    python agents/train.py --algo ppo --resume agents/runs/ppo/checkpoints/rl_model_400000_steps.zip

Hyperparameters are read from rl-zoo3-format YAML files (the same files work
with ``python -m rl_zoo3.train --algo ppo --env wmr_gym/UnicycleTracking-v0
--gym-packages wmr_gym -conf agents/hyperparams/ppo.yml``). Command-line
options override the file's env options. Everything is written to ``--out``:
model.zip, vecnormalize.pkl, best_model.zip (+ _vecnormalize.pkl),
checkpoints/, evaluations.csv (held-out references), config.json, tb/.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from wmr_gym import ENV_ID
from wmr_gym.sb3.agent import ALGORITHMS

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", required=True, choices=ALGORITHMS)
    parser.add_argument("--conf", type=Path, help="YAML file (default agents/hyperparams/ALGO.yml)")
    parser.add_argument("--env", default=ENV_ID, help="entry of the file")
    parser.add_argument("--out", type=Path, help="run directory (default agents/runs/ALGO): new "
                        "or empty, or the run that --resume continues")
    parser.add_argument("--n-timesteps", type=int, help="override the file's n_timesteps")
    parser.add_argument("--n-envs", type=int, help="override the file's n_envs")
    parser.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                        help="override entries of the file, e.g. learning_starts:100")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--action-mode", choices=["absolute", "residual"])
    parser.add_argument("--conditions", nargs="+",
                        help="preset(s); several train on a mixture, e.g. realistic harsh")
    parser.add_argument("--resume", type=Path, help="checkpoint .zip to continue from")
    parser.add_argument("--eval-freq", type=int, help="env steps between held-out evaluations")
    parser.add_argument("--eval-episodes", type=int, default=8)
    parser.add_argument("--checkpoint-freq", type=int, help="env steps between checkpoints")
    parser.add_argument("--max-minutes", type=float, help="wall-clock budget of training")
    parser.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("--no-tensorboard", action="store_true")
    args = parser.parse_args(argv)

    import numba
    import torch
    import yaml

    from wmr_gym.sb3.hyperparams import parse_hyperparams, read_hyperparams
    from wmr_gym.sb3.training import check_run_dir, train

    out = args.out or HERE / "runs" / args.algo
    try:  # before any work: an existing run is continued with --resume, never overwritten
        check_run_dir(out, args.resume)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))

    torch.set_num_threads(args.threads)
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    conf = args.conf or HERE / "hyperparams" / f"{args.algo}.yml"
    spec = read_hyperparams(conf, args.env)
    entry = dict(spec.raw)
    for item in args.hyperparams:
        key, sep, value = item.partition(":")
        if not sep:
            parser.error(f"--hyperparams: expected KEY:VALUE, got {item!r}")
        entry[key] = yaml.safe_load(value)
    env_kwargs = dict(entry.get("env_kwargs") or {})
    if args.action_mode:
        env_kwargs["action_mode"] = args.action_mode
    if args.conditions:
        env_kwargs["conditions"] = (args.conditions[0] if len(args.conditions) == 1
                                    else list(args.conditions))
    entry["env_kwargs"] = env_kwargs
    if args.n_timesteps:
        entry["n_timesteps"] = args.n_timesteps
    if args.n_envs:
        entry["n_envs"] = args.n_envs
    spec = parse_hyperparams(entry)
    command = "python " + " ".join(shlex.quote(a) for a in [sys.argv[0], *(argv or sys.argv[1:])])
    config = train(args.algo, spec, out, seed=args.seed, source=str(conf), resume=args.resume,
                   eval_freq=args.eval_freq, eval_episodes=args.eval_episodes,
                   checkpoint_freq=args.checkpoint_freq,
                   max_seconds=60 * args.max_minutes if args.max_minutes else None,
                   progress_bar=not args.no_progress, tensorboard=False if args.no_tensorboard
                   else None, command=command)
    print(f"trained {config['trained_timesteps']} steps in {config['train_seconds']} s "
          f"({config['steps_per_second']} steps/s); best held-out median position RMSE "
          f"{config['best_held_out_rmse_median']:.4f} m; saved to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
