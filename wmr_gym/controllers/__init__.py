"""Analytical trajectory trackers usable as policies (SB3's ``predict``)."""

from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.laws import (
    FeedforwardController,
    KanayamaController,
    LinearizedController,
    NonlinearController,
    PointBController,
    sinc,
)

__all__ = [
    "BASELINES",
    "Controller",
    "FeedforwardController",
    "KanayamaController",
    "LinearizedController",
    "NonlinearController",
    "PointBController",
    "sinc",
]

#: The baseline rows of the reports, by name.
BASELINES = {
    "feedforward": FeedforwardController,
    "linearized": LinearizedController,
    "nonlinear": NonlinearController,
    "point_b": PointBController,
    "kanayama": KanayamaController,
}
