"""Train PPO on wmr_gym/UnicycleTracking-v0 with Ray RLlib (new API stack).

    make rllib                                    # .venv-rllib: RLlib pins gymnasium 1.2.2
    .venv-rllib/bin/python agents/rllib_ppo.py --iterations 20 --envs 64

Two details make the env work in RLlib's env runners:

* the env is named ``"wmr_gym:wmr_gym/UnicycleTracking-v0"`` (``module:Id``):
  the runners are fresh processes, where ``"wmr_gym/UnicycleTracking-v0"``
  alone fails with ``NamespaceNotFound`` because nothing imported ``wmr_gym``
  there to register it; the ``wmr_gym:`` prefix makes gymnasium import it first;
* ``gym_env_vectorize_mode="vector_entry_point"``: each runner steps its
  ``--envs`` robots through the native vector env (one compiled kernel), not a
  ``SyncVectorEnv`` of single envs.

``env_config`` holds the env's keyword arguments (here the residual action mode
and a realistic/harsh mixture is not available: one preset per run). Prints one
line per iteration: env steps so far and the mean episode return.
"""

import argparse
import sys

ENV = "wmr_gym:wmr_gym/UnicycleTracking-v0"


def build_config(envs: int, conditions: str, batch: int, runners: int = 0):
    """The PPOConfig of this example (``runners=0``: sample in the driver process)."""
    from ray.rllib.algorithms.ppo import PPOConfig

    return (PPOConfig()
            .environment(ENV, env_config={"conditions": conditions, "action_mode": "residual",
                                          "trajectory": "random", "initial_error": "large"})
            .env_runners(num_env_runners=runners, num_envs_per_env_runner=envs,
                         gym_env_vectorize_mode="vector_entry_point",
                         rollout_fragment_length=max(1, batch // (envs * max(1, runners))))
            .training(train_batch_size_per_learner=batch, minibatch_size=min(batch, 1024),
                      num_epochs=4, lr=3e-4, gamma=0.98)
            .debugging(seed=0))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=20, help="training iterations")
    parser.add_argument("--envs", type=int, default=64, help="robots per env runner")
    parser.add_argument("--runners", type=int, default=0,
                        help="remote env runners (default 0: sample in this process)")
    parser.add_argument("--batch", type=int, default=4096, help="env steps per iteration")
    parser.add_argument("--conditions", default="realistic", help="conditions preset")
    args = parser.parse_args(argv)
    if min(args.iterations, args.envs, args.batch) < 1 or args.runners < 0:
        parser.error("--iterations, --envs, --batch must be >= 1 and --runners >= 0")
    try:
        import ray
    except ImportError:
        parser.error("needs Ray RLlib: make rllib (a venv of its own, .venv-rllib)")
    from wmr_gym.robot.conditions import CONDITIONS

    if args.conditions not in CONDITIONS:
        parser.error(f"--conditions: choose from {sorted(CONDITIONS)}")
    ray.init(include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    algo = build_config(args.envs, args.conditions, args.batch, args.runners).build_algo()
    for i in range(args.iterations):
        result = algo.train()
        runners = result["env_runners"]
        print(f"iteration {i + 1}: {runners['num_env_steps_sampled_lifetime']} env steps, "
              f"mean episode return {runners.get('episode_return_mean', float('nan')):.1f}",
              flush=True)
    algo.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main())
