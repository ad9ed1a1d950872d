"""Analytical controllers usable as policies (SB3's ``predict``): the trajectory
trackers (:data:`BASELINES`: the laws and nonlinear MPC), the posture-regulation
laws (:mod:`wmr_gym.controllers.posture`) and posture MPC
(:mod:`wmr_gym.controllers.mpc_posture`)."""

from wmr_gym.controllers.base import Controller
from wmr_gym.controllers.laws import (
    FeedforwardController,
    KanayamaController,
    LinearizedController,
    NonlinearController,
    PointBController,
    sinc,
)
from wmr_gym.controllers.mpc import NMPCAwareTracker, NMPCTracker
from wmr_gym.controllers.mpc_posture import NMPCRegulator
from wmr_gym.controllers.posture import (
    CartesianRegulator,
    MoveToPoseController,
    PolarRegulator,
    PostureController,
)

__all__ = [
    "BASELINES",
    "CartesianRegulator",
    "Controller",
    "FeedforwardController",
    "KanayamaController",
    "LinearizedController",
    "MoveToPoseController",
    "NMPCAwareTracker",
    "NMPCRegulator",
    "NMPCTracker",
    "NonlinearController",
    "PointBController",
    "PolarRegulator",
    "PostureController",
    "sinc",
]

#: The baseline rows of the reports, by name: the laws, then nonlinear MPC (the upper
#: reference row, ``Controller.predictive``).
BASELINES = {law.name: law for law in (FeedforwardController, LinearizedController,
                                        NonlinearController, PointBController,
                                        KanayamaController, NMPCTracker, NMPCAwareTracker)}
