"""The benchmark's suites by name: the tracking suites of :mod:`~wmr_gym.evaluation.scenarios`
and the posture suite of :mod:`~wmr_gym.evaluation.posture`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from wmr_gym.evaluation.posture import posture_suite
from wmr_gym.evaluation.scenarios import (
    caveats_suite,
    holdout_suite,
    robustness_suite,
    standard_suite,
)

__all__ = ["SUITES", "get_suite"]

#: Suites by name; ``"posture"`` holds :class:`~wmr_gym.evaluation.posture.PostureScenario`\ s.
SUITES: Mapping[str, Any] = {"standard": standard_suite, "holdout": holdout_suite,
                             "caveats": caveats_suite, "robustness": robustness_suite,
                             "posture": posture_suite}


def get_suite(name: str) -> list[Any]:
    """The scenarios of a suite (``"standard"``, ``"holdout"``, ``"caveats"``,
    ``"robustness"``, ``"posture"``)."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; choose from {sorted(SUITES)}")
    return SUITES[name]()
