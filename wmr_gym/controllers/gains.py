"""The laws' tunable gains: their search bounds and the committed tuned values.

:data:`GAIN_SPACES` bounds every gain that ``wmr-gym sweep gains``
(:mod:`wmr_gym.sweeps.gains`) tunes; :func:`tuned_gains` reads the committed result
(``wmr_gym/data/tuned_gains.json``), which ``Controller.for_env(env, gains="tuned",
conditions=...)`` loads by name.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from wmr_gym.core.package_data import TUNED_GAINS

__all__ = ["GAIN_SPACES", "TUNED_GAINS", "tuned_gains"]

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
}



@functools.lru_cache(maxsize=8)
def _read_gains(path: str, mtime_ns: int, size: int) -> dict[str, Any]:
    """The parsed gains file, once per version of it (a report builds a law for every
    scenario)."""
    return json.loads(Path(path).read_text())


def tuned_gains(law: str, conditions: str, path: Path | None = None) -> dict[str, float]:
    """The committed tuned gains of ``law`` (a :data:`~wmr_gym.controllers.BASELINES`
    name) for a conditions preset.

    Raises
    ------
    ValueError
        If the file holds no gains for that law and preset.
    """
    path = path or TUNED_GAINS
    if not path.is_file():
        raise ValueError(f"gains='tuned': no tuned gains at {path}; run `wmr-gym sweep gains`")
    stat = path.stat()
    data = _read_gains(str(path), stat.st_mtime_ns, stat.st_size)
    try:
        return dict(data["gains"][conditions][law])
    except KeyError:
        raise ValueError(f"gains='tuned': {path.name} has no gains of {law!r} for conditions "
                         f"{conditions!r} (it has {sorted(data.get('gains', {}))})") from None
