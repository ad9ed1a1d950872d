"""Compile the package's numba kernels into their disk cache, once, before the tests.

``python tests/warm_numba_cache.py PART ...`` (:data:`PARTS`; all without one) steps each
build that the tests load on a few steps: the serial and the multi-threaded kernels,
both autoreset modes, the streamed random family, the posture task and the gufuncs
behind the laws. In a fresh clone the cache is empty; without this, the
two xdist workers and every subprocess that a test starts (training, the report, the
command line) compile the same kernels side by side, which took about 110 s of a CI run's
510 s of tests. ``tests/conftest.py`` runs the two parts side by side in the xdist
controller, before the workers start. It checks nothing: the tests do.
"""

from __future__ import annotations

import sys

import gymnasium as gym

import wmr_gym
from wmr_gym.controllers import BASELINES, POSTURE_BASELINES

#: Rows of the large vector envs: at least ``PARALLEL_MIN_ROWS`` (the threaded builds).
LARGE = 512
STEPS = 3
LAWS = [law for law in BASELINES.values() if not law.predictive]


def _drive(env, controller, steps: int = STEPS) -> None:
    """Reset ``env`` and step it with ``controller``'s actions."""
    observation, _ = env.reset(seed=0)
    for _ in range(steps):
        action, _ = controller.predict(observation)
        observation, *_ = env.step(action)


def _tracking(trajectory: str) -> None:
    """A single env and both autoreset modes of a large vector env, ideal and harsh."""
    for conditions in ("ideal", "harsh"):
        env = gym.make(wmr_gym.ENV_ID, trajectory=trajectory, conditions=conditions)
        for law in LAWS:
            _drive(env, law.for_env(env))
        for mode in ("next_step", "same_step"):
            venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=LARGE, trajectory=trajectory,
                                conditions=conditions, autoreset_mode=mode,
                                vectorization_mode="vector_entry_point")
            _drive(venv, LAWS[1].for_env(venv))


def posture_single() -> None:
    """The posture task's single env and every posture law."""
    env = gym.make(wmr_gym.POSTURE_ENV_ID, conditions="harsh")
    for cls, gains in POSTURE_BASELINES.values():
        if not cls.predictive:
            _drive(env, cls.for_env(env, **gains))


def posture_vector() -> None:
    """Both autoreset modes of a large posture vector env."""
    cls, gains = POSTURE_BASELINES["polar"]
    for mode in ("next_step", "same_step"):
        venv = gym.make_vec(wmr_gym.POSTURE_ENV_ID, num_envs=LARGE, autoreset_mode=mode,
                            vectorization_mode="vector_entry_point")
        _drive(venv, cls.for_env(venv, **gains))


#: The parts by name: the tracking kernels of tabulated (circle, spline) and streamed
#: (random) references, the posture task. Not nonlinear MPC: its model functions compile
#: in every process that builds one (``fresh_jit``), cached or not.
PARTS = {"circle": lambda: _tracking("circle"), "spline": lambda: _tracking("spline"),
         "random": lambda: _tracking("random"), "posture_single": posture_single,
         "posture_vector": posture_vector}
#: Two groups of parts that take about as long as each other in a fresh clone, for two
#: processes side by side (``tests/conftest.py``).
GROUPS = (("circle", "spline", "posture_vector"), ("random", "posture_single"))

if __name__ == "__main__":
    for part in sys.argv[1:] or PARTS:
        PARTS[part]()
