"""Env throughput against Gymnasium's own envs, measured in the same run.

``wmr-gym bench`` (or ``python benchmarks/env_speed.py``) prints steps/s of
the single env (default config, through ``gym.make``) against
``Pendulum-v1``, and env-steps/s of the native vector env at ``num_envs``
rows against ``CartPoleVectorEnv`` of the same size, both with uniformly
random actions and autoreset included. Numba compilation is warmed up first
and not timed.

Shared machines are noisy, and the noise drifts over seconds: each
comparison is measured in ``rounds`` rounds that alternate the two envs
(``seconds`` each), and the ratio is reported per round, as the median and
the range over the rounds. With ``contended=True`` the same comparisons run
while a busy process (a Python loop, started and stopped here) occupies one
core, as a learner or another job would in real use, and a last line checks that
the vector env does not collapse then: its step at ``num_envs`` rows with one core
busy against its serial step (one thread) on the quiet machine, alternated in the
same run (target: at most :data:`COLLAPSE_LIMIT` times).

Targets: single env >= 1.0x ``Pendulum-v1``; vector env, default config, quiet
>= 0.6x ``CartPoleVectorEnv``; no collapse with one core busy. The contended ratio
to CartPole is printed without a target (one core of a two-core machine with the
other busy cannot reach the former 0.5x without changing the numbers).
"""

from __future__ import annotations

import contextlib
import statistics
import subprocess
import sys
import time
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv

import wmr_gym

__all__ = ["MODES", "COLLAPSE_LIMIT", "run", "busy_core", "collapse_check"]

#: Most a vector-env step may take with one core busy, in units of its quiet serial step.
COLLAPSE_LIMIT = 1.15

#: What each ``--mode`` measures: quiet (``False``), with one core busy (``True``), or both.
MODES: dict[str, tuple[bool, ...]] = {"quiet": (False,), "contended": (True,),
                                      "both": (False, True)}


def single_rate(env: gym.Env, actions: np.ndarray, seconds: float) -> float:
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += len(actions)
    return n / (time.perf_counter() - t0)


def vector_rate(env, actions: np.ndarray, seconds: float) -> float:
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            env.step(a)
        n += len(actions) * actions.shape[1]
    return n / (time.perf_counter() - t0)


def compare(ours, theirs, rounds: int) -> tuple[list[float], list[float]]:
    """Alternate the two measurements ``rounds`` times; returns both rates."""
    a, b = [], []
    for _ in range(rounds):
        a.append(ours())
        b.append(theirs())
    return a, b


def result(what: str, mode: str, rates: list[float], refs: list[float], reference: str,
           target: str | None) -> dict[str, Any]:
    """One comparison as a record of the results file: rates [1/s], the ratio's median
    and range over the rounds, and the target (``">= 0.6"``, or None)."""
    ratios = sorted(r / q for r, q in zip(rates, refs, strict=True))
    return {"what": what, "mode": mode, "rate": statistics.median(rates),
            "reference": reference, "reference_rate": statistics.median(refs),
            "ratio": statistics.median(ratios), "ratio_range": [ratios[0], ratios[-1]],
            "rounds": len(ratios), "target": target}


def summary(record: dict[str, Any]) -> str:
    """A comparison's printed line."""
    goal = "no target" if record["target"] is None else f"target {record['target']}"
    low, high = record["ratio_range"]
    return (f"{record['what']:33s}: {record['rate']:12,.0f} /s (median), ratio median "
            f"{record['ratio']:.2f}, range {low:.2f}-{high:.2f} over {record['rounds']} "
            f"rounds ({goal})")


@contextlib.contextmanager
def busy_core(enabled: bool):
    """A process that keeps one core busy while the block runs (when ``enabled``)."""
    if not enabled:
        yield
        return
    proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)  # let it start
        yield
    finally:
        proc.kill()
        proc.wait()


def run(num_envs: int = 4096, seconds: float = 1.0, rounds: int = 5,
        contended: bool = False) -> list[dict[str, Any]]:
    """Print the comparisons (see the module docstring), quiet or with one core busy;
    returns them as records (:func:`result`, :func:`collapse_check`)."""
    rng = np.random.default_rng(0)
    print(f"=== {'contended: one core busy with another process' if contended else 'quiet'} ===",
          flush=True)
    with busy_core(contended):
        records = _measure(rng, num_envs, seconds, rounds, contended)
    if contended:
        records.append(collapse_check(num_envs, seconds, rounds))
        print(collapse_line(records[-1]), flush=True)
    return records


def collapse_check(num_envs: int = 4096, seconds: float = 1.0, rounds: int = 5
                   ) -> dict[str, Any]:
    """The no-collapse record: the default-config vector env's step [us] with one core
    busy (the package's thread choice, in its steady state: after a warm-up with the core
    busy) against its serial step on the quiet machine (one thread), alternated
    ``rounds`` times in this run."""
    rng = np.random.default_rng(1)
    venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=num_envs)
    acts = rng.uniform(-1, 1, (64, num_envs, 2)).astype(np.float32)
    vector_rate(venv, acts[:8], 0.5)  # warm-up
    before = wmr_gym.threads()
    quiet, busy = [], []
    try:
        for _ in range(rounds):
            wmr_gym.set_threads(1)
            quiet.append(num_envs / vector_rate(venv, acts, seconds) * 1e6)
            wmr_gym.set_threads(before)
            with busy_core(True):
                # the kernel's choice (FastestOf) first meets the busy core: the steady
                # state is measured, after a warm-up of the same length as a probe cycle
                vector_rate(venv, acts, min(0.5, seconds))
                busy.append(num_envs / vector_rate(venv, acts, seconds) * 1e6)
    finally:
        wmr_gym.set_threads(before)
        venv.close()
    ratios = sorted(b / q for b, q in zip(busy, quiet, strict=True))
    return {"what": f"no collapse, vector env ({num_envs}), default config",
            "mode": "contended", "busy_step_us": statistics.median(busy),
            "quiet_serial_step_us": statistics.median(quiet),
            "ratio": statistics.median(ratios), "ratio_range": [ratios[0], ratios[-1]],
            "rounds": len(ratios), "target": f"<= {COLLAPSE_LIMIT}"}


def collapse_line(record: dict[str, Any]) -> str:
    """The no-collapse record's printed line."""
    low, high = record["ratio_range"]
    return (f"{record['what']}: step with one core busy {record['busy_step_us']:.1f} us vs "
            f"serial step quiet {record['quiet_serial_step_us']:.1f} us (medians), ratio "
            f"median {record['ratio']:.2f}, range {low:.2f}-{high:.2f} over "
            f"{record['rounds']} rounds (target {record['target']})")


def _measure(rng: np.random.Generator, n: int, sec: float, rounds: int,
             contended: bool) -> list[dict[str, Any]]:
    mode = "contended" if contended else "quiet"
    records = []
    ours = gym.make(wmr_gym.ENV_ID)
    pend = gym.make("Pendulum-v1")
    single_actions = rng.uniform(-1, 1, (512, 2)).astype(np.float32)
    pend_actions = rng.uniform(-2, 2, (512, 1)).astype(np.float32)
    single_rate(ours, single_actions, 0.5)  # warm-up (numba cache)
    r_ours, r_pend = compare(lambda: single_rate(ours, single_actions, sec),
                             lambda: single_rate(pend, pend_actions, sec), rounds)
    print(f"Pendulum-v1 (single env): {statistics.median(r_pend):12,.0f} steps/s (median)")
    records.append(result("single env, default config", mode, r_ours, r_pend, "Pendulum-v1",
                          ">= 1.0"))
    print(summary(records[-1]))

    cart = CartPoleVectorEnv(num_envs=n)
    cart_acts = rng.integers(0, 2, (64, n))
    print(f"CartPoleVectorEnv(num_envs={n}) is the reference of each vector comparison")
    for label, opts in (("default config", {}),
                        ("ideal, circle", {"conditions": "ideal", "trajectory": "circle"})):
        venv = gym.make_vec(wmr_gym.ENV_ID, num_envs=n, **opts)
        acts = rng.uniform(-1, 1, (64, n, 2)).astype(np.float32)
        vector_rate(venv, acts[:8], 1.0)  # warm-up
        rates, refs = compare(lambda venv=venv, acts=acts: vector_rate(venv, acts, sec),
                              lambda: vector_rate(cart, cart_acts, sec), rounds)
        print(f"  CartPoleVectorEnv: {statistics.median(refs):12,.0f} env-steps/s (median)")
        target = ">= 0.6" if label == "default config" and not contended else None
        records.append(result(f"vector env ({n}), {label}", mode, rates, refs,
                              f"CartPoleVectorEnv({n})", target))
        print(summary(records[-1]))
        venv.close()
    return records
