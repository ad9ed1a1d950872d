"""Ray RLlib's new API stack trains on the env through its ``module:Id`` name and the
native vector env. RLlib pins its own gymnasium, so this runs in ``.venv-rllib``
(``make rllib``; ``make test`` runs it there); elsewhere it skips."""

import math
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray.rllib")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "agents"))
import rllib_ppo  # noqa: E402

#: Episodes of 2 s (40 periods), so that a couple of iterations finish some.
SHORT = {"trajectory_kwargs": {"duration": 2.0}}


@pytest.fixture(scope="module")
def ray_local():
    import ray

    ray.init(include_dashboard=False, log_to_driver=False, num_cpus=2)
    yield
    ray.shutdown()


def _config(env=rllib_ppo.ENV):
    config = rllib_ppo.build_config(8, "realistic", 640, runners=1)
    return config.environment(env, env_config={**config.env_config, **SHORT})


@pytest.mark.slow
def test_ppo_trains_in_remote_runners_on_the_native_vector_env(ray_local):
    algo = _config().build_algo()
    try:
        results = [algo.train() for _ in range(2)]
        runners = results[-1]["env_runners"]
        assert runners["num_env_steps_sampled_lifetime"] == 2 * 640
        kinds = algo.env_runner_group.foreach_env_runner(
            lambda r: type(r.env.unwrapped).__name__, local_env_runner=False)
        assert kinds == ["UnicycleTrackingVectorEnv"]  # one kernel, not a SyncVectorEnv
        # each step earns a reward in [0, 1]: a 40-period episode returns at most 40
        ret = runners["episode_return_mean"]
        assert math.isfinite(ret) and 0.0 <= ret <= 40.0
    finally:
        algo.stop()
