"""The laws' tunable gains: their search bounds and the committed tuned values.

:data:`GAIN_SPACES` bounds every gain that ``wmr-gym sweep gains``
(:mod:`wmr_gym.sweeps.gains`) tunes; :func:`tuned_gains` reads the committed result
(``wmr_gym/data/tuned_gains.json``), which ``Controller.for_env(env, gains="tuned",
conditions=...)`` loads by name.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from wmr_gym.core.package_data import TUNED_GAINS
from wmr_gym.core.validation import is_real
from wmr_gym.robot.conditions import CONDITIONS

__all__ = ["GAIN_SPACES", "OBJECTIVES", "POSTURE_GAIN_LAWS", "POSTURE_GAIN_SPACES", "TUNED_GAINS",
           "check_gains_file", "check_preset_gains", "objective_unit", "tuned_gains"]

#: The posture laws' singularity guard: ``rho_min`` [m], ``k_turn`` [1/s].
_GUARD = {"rho_min": (0.005, 0.15, True), "k_turn": (0.3, 8.0, True)}
#: Cartesian regulation's gains [1/s] and guard distance [m].
_CARTESIAN = {"k1": (0.2, 5.0, True), "k2": (0.5, 10.0, True), "rho_min": (0.005, 0.15, True)}
#: Polar regulation's k1, k2 [1/s], k3 [-] and guard.
_POLAR = {"k1": (0.2, 5.0, True), "k2": (0.5, 10.0, True), "k3": (0.2, 10.0, True), **_GUARD}

#: The posture laws' bounds: the law's gains and the singularity guard, ``rho_min`` [m]
#: (turn in place below it) and ``k_turn`` [1/s]; a heading-free law does not turn, so
#: has no ``k_turn``; move to pose keeps its ``k_alpha`` (15 [1/s]) above ``k_rho``.
POSTURE_GAIN_SPACES: Mapping[str, Mapping[str, tuple[float, float, bool]]] = {
    "cartesian": _CARTESIAN,
    "cartesian_2dir": _CARTESIAN,
    "polar": _POLAR,
    "polar_2dir": _POLAR,
    "move_to_pose": {"k_rho": (0.3, 9.0, True), "k_beta": (0.3, 10.0, True), **_GUARD},
}

#: Bounds of every tuned gain: ``(low, high, log scale)``, in the gain's units.
GAIN_SPACES: Mapping[str, Mapping[str, tuple[float, float, bool]]] = {
    # damping (-), natural frequency a [rad/s]: poles -2 zeta a, -zeta a +- j a sqrt(1 - zeta^2)
    "linearized": {"zeta": (0.3, 0.95, False), "a": (0.5, 6.0, True)},
    # damping (-), b [rad^2/m^2]: k1 = k3 = 2 zeta sqrt(omega_d^2 + b v_d^2), k2 = b
    "nonlinear": {"zeta": (0.3, 0.95, False), "b": (0.5, 60.0, True)},
    # offset of B [m] (a robot's size), gains [1/s] below the 20 Hz sampling rate
    "point_b": {"b": (0.05, 0.8, False), "k1": (0.3, 8.0, True), "k2": (0.3, 8.0, True)},
    # kx [1/s], ky [1/m^2], ktheta [1/m]
    "kanayama": {"kx": (0.3, 8.0, True), "ky": (0.5, 40.0, True), "ktheta": (0.5, 12.0, True)},
    # MPC's weights relative to r_v = 1 [s^2/m^2] (only their ratios matter): position
    # [1/m^2], heading [-], turn rate [s^2/rad^2], the terminal factor [-]
    "nmpc": {"q_p": (10.0, 1e4, True), "q_theta": (0.1, 100.0, True),
             "r_omega": (0.005, 5.0, True), "terminal": (1.0, 100.0, True)},
    "nmpc_aware": {"q_p": (10.0, 1e4, True), "q_theta": (0.1, 100.0, True),
                   "r_omega": (0.005, 5.0, True), "terminal": (1.0, 100.0, True)},
    **POSTURE_GAIN_SPACES,
}

#: The posture laws among them (tuned on the posture task, :mod:`wmr_gym.sweeps.gains`).
POSTURE_GAIN_LAWS = tuple(POSTURE_GAIN_SPACES)


#: What a search minimizes, by the unit of its law's objective
#: (:func:`objective_unit`).
OBJECTIVES = {
    "m": "tracking laws: the median position RMSE [m] over the selection scenarios "
         "(figure-eight, square, spline, stop-and-go x small and large initial errors), a "
         "lost episode counted as infinite",
    "s": "posture laws: the mean time to success [s] over the posture suite's goal "
         "distributions (any, behind, lateral, rotation), an episode without success "
         "counted as twice the time limit",
}


def objective_unit(law: str) -> str:
    """The unit of ``law``'s tuning objective: ``"s"`` (a posture law: the mean time to
    success) or ``"m"`` (a tracking law: the median position RMSE)."""
    return "s" if law in POSTURE_GAIN_LAWS else "m"



@functools.lru_cache(maxsize=8)
def _read_gains(path: str, mtime_ns: int, size: int) -> dict[str, Any]:
    """The checked gains file, once per version of it (a report builds a law for every
    scenario)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable gains file ({type(exc).__name__}: {exc})"
                         ) from None
    if not isinstance(data, dict) or not isinstance(data.get("gains"), dict):
        raise ValueError(f"{path}: expected a JSON object with a 'gains' object (preset -> "
                         f"law -> gain -> value), got {type(data).__name__}")
    for preset, laws in data["gains"].items():
        check_preset_gains(path, preset, laws)
    return data


def check_preset_gains(path: str, preset: str, laws: Any) -> None:
    """One preset's entry of a gains file (``path`` names where it is): a conditions
    preset, known laws, their gains, positive finite values; ``ValueError`` naming each."""
    where = f"{path}: gains.{preset}"
    if preset not in CONDITIONS:
        raise ValueError(f"{where}: unknown conditions preset; choose from {sorted(CONDITIONS)}")
    if not isinstance(laws, dict):
        raise ValueError(f"{where}: expected an object of laws, got {type(laws).__name__}")
    for law, gains in laws.items():
        if law not in GAIN_SPACES:
            raise ValueError(f"{where}.{law}: unknown law; tuned laws are {sorted(GAIN_SPACES)}")
        if not isinstance(gains, dict):
            raise ValueError(f"{where}.{law}: expected an object of gains, got "
                             f"{type(gains).__name__}")
        for gain, value in gains.items():
            if gain not in GAIN_SPACES[law]:
                raise ValueError(f"{where}.{law}.{gain}: unknown gain; {law} has "
                                 f"{sorted(GAIN_SPACES[law])}")
            if not (is_real(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"{where}.{law}.{gain}: must be a positive number, got "
                                 f"{value!r}")


def check_gains_file(path: Path | None = None) -> dict[str, Any]:
    """Read and check a tuned-gains file (default: the committed one); returns it.

    Every preset is a conditions preset, every law a tuned law of
    :data:`GAIN_SPACES`, every gain one of that law's, every value a positive
    finite number.

    Raises
    ------
    ValueError
        Naming the file, the preset, the law and the gain.
    """
    path = path or TUNED_GAINS
    if not path.is_file():
        raise ValueError(f"gains='tuned': no tuned gains at {path}; run `wmr-gym sweep gains`")
    stat = path.stat()
    return _read_gains(str(path), stat.st_mtime_ns, stat.st_size)


def tuned_gains(law: str, conditions: str, path: Path | None = None) -> dict[str, float]:
    """The committed tuned gains of ``law`` (a :data:`~wmr_gym.controllers.BASELINES`
    name) for a conditions preset.

    Raises
    ------
    ValueError
        If the file is not a valid gains file (:func:`check_gains_file`) or holds
        no gains for that law and preset.
    """
    path = path or TUNED_GAINS
    data = check_gains_file(path)
    try:
        return dict(data["gains"][conditions][law])
    except KeyError:
        raise ValueError(f"gains='tuned': {path.name} has no gains of {law!r} for conditions "
                         f"{conditions!r} (it has {sorted(data.get('gains', {}))})") from None
