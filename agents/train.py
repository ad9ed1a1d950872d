"""Train a PPO, SAC or TD3 agent on wmr_gym/UnicycleTracking-v0.

Examples
--------
    python agents/train.py --algo ppo                      # agents/hyperparams/ppo.yml
    python agents/train.py --algo sac --max-minutes 20 --out agents/runs/sac
    python agents/train.py --algo ppo --action-mode absolute --out agents/runs/ppo_abs
    python agents/train.py --algo ppo --resume agents/runs/ppo/checkpoints/rl_model_400000_steps.zip

The same as ``wmr-gym train`` with this clone's folders as defaults
(``agents/hyperparams/ALGO.yml``, ``agents/runs/ALGO``). Hyperparameters are
read from rl-zoo3-format YAML files (the same files work
with ``python -m rl_zoo3.train --algo ppo --env wmr_gym/UnicycleTracking-v0
--gym-packages wmr_gym -conf agents/hyperparams/ppo.yml``). Command-line
options override the file's env options. Everything is written to ``--out``:
model.zip, vecnormalize.pkl, best_model.zip (+ _vecnormalize.pkl),
checkpoints/, evaluations.csv (held-out references), config.json, tb/.
"""

import sys
from pathlib import Path

from wmr_gym.cli import main

HERE = Path(__file__).resolve().parent

if __name__ == "__main__":
    sys.exit(main(["train", *sys.argv[1:]], prog="python agents/train.py",
                  defaults={"agents_dir": HERE}))
