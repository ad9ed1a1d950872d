"""Evaluate your own tracker against the committed baseline results.

``wmr-gym evaluate --policy my_pkg.my_module:MyTracker --suites standard``
runs a policy on the same scenarios and seeds as the committed baselines and
compares it with their results (the committed reference, ``baselines/report/results.csv``
in a clone, shipped with the package as :data:`wmr_gym.core.package_data.REFERENCE_RESULTS`):
every law with default and tuned gains and the pretrained agents, without running them
again.

A policy is named by one of:

* ``module:attr`` (the module imported from the current folder first, as
  ``python -m`` would): a class with ``for_env(env)`` (like the controllers of
  :mod:`wmr_gym.controllers`), a class or object with ``predict(obs)``
  (returning ``(action, state)`` as in SB3), or a function ``f(env)`` that
  returns such an object;
* a directory written by ``wmr-gym train`` (an SB3 agent);
* an ``.onnx`` file written by ``wmr-gym export``.

The results format (what :func:`write_results` writes and a user can send to
compare with someone else's): ``results.csv``, one row per episode (columns
``suite, policy, scenario, trajectory, conditions, initial_error, episode,
seed`` and the metrics of :data:`~wmr_gym.evaluation.metrics.METRICS`), and
``config.json`` (the policies, suites, seed, reference, command and the
versions of Python, numpy, numba, gymnasium, torch, SB3 and the CPU model).
"""

from __future__ import annotations

import csv
import importlib
import inspect
import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from wmr_gym.core.outputs import software_versions
from wmr_gym.evaluation.harness import PolicyFactory, is_law, is_predictive, policy_group
from wmr_gym.evaluation.metrics import METRICS, median_ci
from wmr_gym.evaluation.scenarios import Scenario

__all__ = ["load_policy", "read_results", "check_reference", "comparison_table",
           "write_results", "check_compared", "EVALUATION_KIND", "CROSS_CPU_RTOL", "metrics_agree",
           "reference_rtol"]

#: The kind of output folder an evaluation is (:mod:`wmr_gym.core.outputs`).
EVALUATION_KIND = "evaluation"

#: Columns of the results table before the metrics.
KEY_COLUMNS = ("suite", "policy", "scenario", "trajectory", "conditions", "initial_error",
               "episode", "seed")


#: Relative tolerance within which the laws' metrics agree across CPUs
#: (docs/reproducibility.md): numpy's and numba's code paths differ in the last bits
#: (measured: at most 5.8e-15 between an AVX-512 and an AVX2 machine).
CROSS_CPU_RTOL = 1e-12


def metrics_agree(row: Mapping[str, Any], reference: Mapping[str, Any],
                  metrics: Sequence[str], rtol: float = CROSS_CPU_RTOL) -> list[str]:
    """The ``metrics`` in which ``row`` and ``reference`` differ by more than
    ``rtol`` relative (values as numbers or as their CSV text; ``inf`` equals ``inf``).

    ``rtol=0`` asks for the same numbers bit for bit, as on one CPU and software stack.
    """
    differ = []
    for key in metrics:
        a, b = float(row[key]), float(reference[key])
        if a != b and not abs(a - b) <= rtol * max(abs(a), abs(b)):
            differ.append(key)
    return differ


#: What must match for two result tables to agree bit for bit: the same CPU model, code
#: paths (:func:`wmr_gym.core.outputs.code_paths`) and numeric software.
SAME_STACK_KEYS = ("cpu", "numpy_simd", "numba_cpu", "python", "numpy", "numba")


def reference_rtol(versions: Mapping[str, Any], rtol: float = CROSS_CPU_RTOL,
                   here: Mapping[str, Any] | None = None) -> float:
    """0 (bit for bit) where ``versions`` (a results ``config.json``'s) name the CPU,
    code paths and software of ``here`` (another table's versions; default: this
    machine's, :func:`~wmr_gym.core.outputs.software_versions`), else ``rtol``."""
    here = software_versions() if here is None else here
    return 0.0 if all(versions.get(k) == here.get(k) for k in SAME_STACK_KEYS) else rtol


def _from_object(obj: Any, spec: str) -> PolicyFactory:
    if inspect.isclass(obj):
        if hasattr(obj, "for_env"):
            return lambda env, sc: obj.for_env(env)
        if hasattr(obj, "predict"):
            try:
                instance = obj()
            except TypeError as exc:
                raise ValueError(f"--policy {spec}: {obj.__name__}() needs arguments; give "
                                 f"it a for_env(env) classmethod or name a factory ({exc})"
                                 ) from None
            except Exception as exc:  # a user's constructor may raise anything
                raise ValueError(f"--policy {spec}: {obj.__name__}() raised "
                                 f"{type(exc).__name__}: {exc}") from None
            return lambda env, sc: instance
    elif hasattr(obj, "predict"):
        return lambda env, sc: obj
    elif callable(obj):  # the runner checks that what it returns has predict
        return lambda env, sc: obj(env)
    raise ValueError(f"--policy {spec}: a {type(obj).__name__} is neither a class with "
                     f"for_env or predict, an object with predict, nor a factory f(env)")


def load_policy(spec: str) -> tuple[str, PolicyFactory]:
    """``(name, factory)`` of a policy named as the module docstring says.

    Raises
    ------
    ValueError
        If the module, attribute or file cannot be loaded (the message names it).
    """
    path = Path(spec)
    if path.suffix == ".onnx":
        from wmr_gym.controllers.onnx_policy import OnnxPolicy

        policy = OnnxPolicy(path)
        return policy.name, policy
    if path.is_dir():
        from wmr_gym.controllers.agent import load_agent

        agent = load_agent(path)
        return agent.name, agent
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"--policy {spec}: expected module:attr, an agent directory or an "
                         f".onnx file")
    here = os.getcwd()
    if here not in sys.path and "" not in sys.path:  # as `python -m` would: the current folder
        sys.path.insert(0, here)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"--policy {spec}: cannot import {module_name!r} ({exc})") from None
    except Exception as exc:  # a module that does not compile or raises on import
        where = f" (line {exc.lineno})" if isinstance(exc, SyntaxError) else ""
        raise ValueError(f"--policy {spec}: importing {module_name!r} raised "
                         f"{type(exc).__name__}{where}: {exc}") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"--policy {spec}: {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return attr.split(".")[-1], _from_object(obj, spec)


def read_results_config(path: str | Path) -> dict[str, Any]:
    """A results folder's ``config.json``: a JSON object whose ``command``, if
    present, is a string.

    Raises
    ------
    FileNotFoundError
        If there is no file at ``path``.
    ValueError
        Naming the file: not JSON, not an object, a ``command`` that is no string.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"report config not found at {path}")
    try:
        config = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable report config ({type(exc).__name__}: {exc})"
                         ) from None
    if not isinstance(config, dict):
        raise ValueError(f"{path}: expected a JSON object, got {type(config).__name__}")
    if not isinstance(config.get("command", ""), str):
        raise ValueError(f"{path}: 'command' must be a string, got "
                         f"{type(config['command']).__name__}")
    return config


def read_results(path: str | Path) -> list[dict[str, Any]]:
    """The rows of a ``results.csv`` (metrics and numbers as floats and ints)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"results table not found at {path}")
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in (*KEY_COLUMNS, "position_rmse")
                       if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: not a wmr-gym results table (no {missing})")
            return [_parsed_row(row, path, line) for line, row in enumerate(reader, start=2)]
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a readable results table ({exc})") from None


def _parsed_row(row: dict[str, Any], path: Path, line: int) -> dict[str, Any]:
    """One row of a results table with its metrics as floats and its episode and seed as
    ints; ``ValueError`` naming the file, the line and the column of a bad cell (a NaN
    metric included: a comparison with it would rank nonsense)."""
    short = [k for k, v in row.items() if v is None]
    if short or None in row:  # csv's marks for too few and too many cells
        have = len(row) - len(short) - (None in row)
        raise ValueError(f"{path}: line {line}: {'too few' if short else 'too many'} cells "
                         f"for the {have + len(short)} columns of the header"
                         f"{' (the file may be cut)' if short else ''}")
    for key in (*METRICS, "episode", "seed"):
        if key not in row:
            continue
        text = row[key]
        try:
            value = int(text) if key in ("episode", "seed") else float(text)
        except (TypeError, ValueError):
            raise ValueError(f"{path}: line {line}, column {key}: not a number "
                             f"({text!r})") from None
        if value != value:  # NaN
            raise ValueError(f"{path}: line {line}, column {key}: NaN")
        row[key] = value
    return row


def check_reference(reference: Sequence[Mapping[str, Any]],
                    suites: Mapping[str, Sequence[Scenario]], seed: int) -> list[str]:
    """The policies of the reference that it holds for every scenario and seed of
    ``suites``: laws with default and tuned gains, and agents, each training run of a
    seed sweep pooled into its algorithm (``ppo_s0`` ... into ``ppo``). The laws come
    first. ``ValueError`` naming the first scenario with no law's results."""
    have: dict[tuple[str, str, int], set[str]] = {}
    for r in reference:
        have.setdefault((r["suite"], r["scenario"], int(r["seed"])), set()).add(
            policy_group(r["policy"]))
    common: set[str] | None = None
    for suite, scenarios in suites.items():
        for sc in scenarios:
            for k in range(sc.episodes):
                got = have.get((suite, sc.name, seed + k), set())
                if not any(is_law(p) for p in got):
                    raise ValueError(f"--reference: no baseline results for {suite}/{sc.name} "
                                     f"with seed {seed + k}; run the baselines on these suites "
                                     f"and seed, or choose another reference")
                common = got if common is None else common & got
    return sorted(common or (), key=lambda p: (not is_law(p), p))


def check_compared(names: Sequence[str] | None, available: Sequence[str],
                   reference: str) -> list[str]:
    """The reference policies to compare with: ``names`` (``--policies``), each one of
    ``available``, or all of them; ``ValueError`` naming the first unknown one."""
    if names is None:
        return list(available)
    for name in names:
        if name not in available:
            raise ValueError(f"--policies: {name!r} has no results in {reference} for "
                             f"these suites and seed; choose from {list(available)}")
    return list(dict.fromkeys(names))


def comparison_table(rows: Sequence[Mapping[str, Any]], reference: Sequence[Mapping[str, Any]],
                     policies: Sequence[str], baselines: Sequence[str],
                     metric: str = "position_rmse") -> str:
    """Markdown table: median ``metric`` (95% CI) of each policy and each reference
    policy per conditions preset, and each policy's ratio to the best law and to the
    best agent among ``baselines`` there.

    ``baselines`` name laws (default or tuned gains) and agents of ``reference``; an
    agent's training runs ``<algo>_s<seed>`` are pooled (:func:`policy_group`).
    """
    scen = {(r["suite"], r["scenario"], r["seed"]) for r in rows}
    ref = [{**r, "policy": policy_group(r["policy"])} for r in reference
           if policy_group(r["policy"]) in baselines
           and (r["suite"], r["scenario"], r["seed"]) in scen]
    everything = [*rows, *ref]
    conditions = [c for c in ("ideal", "realistic", "harsh")
                  if any(r["conditions"] == c for r in everything)]
    conditions += sorted({r["conditions"] for r in everything} - set(conditions))
    lines = [f"| policy | {' | '.join(conditions)} |", "|---" * (len(conditions) + 1) + "|"]
    med: dict[tuple[str, str], float] = {}
    for p in [*policies, *baselines]:
        cells = []
        for c in conditions:
            values = [r[metric] for r in everything if r["policy"] == p and r["conditions"] == c]
            if values:
                m, lo, hi = median_ci(values)
                med[(p, c)] = m
                cells.append(f"{m:.3f} [{lo:.3f}, {hi:.3f}]")
            else:
                cells.append("–")
        lines.append(f"| {p}{'' if p in policies else ' (reference)'} | {' | '.join(cells)} |")
    groups = (("best law", [b for b in baselines if is_law(b) and b != "feedforward"
                            and not is_predictive(b)]),
              ("best MPC", [b for b in baselines if is_predictive(b)]),
              ("best agent", [b for b in baselines if not is_law(b)]))
    for p in policies:
        for label, members in groups:
            if not members:
                continue
            cells = []
            for c in conditions:
                best = min((b for b in members if (b, c) in med), key=lambda b: med[(b, c)],
                           default=None)
                cells.append("–" if best is None or (p, c) not in med else
                             f"{med[(p, c)] / med[(best, c)]:.2f} vs {best}")
            lines.append(f"| {p} / {label} | {' | '.join(cells)} |")
    return "\n".join(lines)


def write_results(folder: Path, rows: Sequence[Mapping[str, Any]],
                  config: Mapping[str, Any]) -> None:
    """Write ``results.csv`` and ``config.json`` (the results format) into ``folder``."""
    with (folder / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (folder / "config.json").write_text(json.dumps({**config, "versions": software_versions()},
                                                   indent=1, default=str))
