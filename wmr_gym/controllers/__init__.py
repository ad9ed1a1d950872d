"""Analytical controllers usable as policies (SB3's ``predict``): the trajectory
trackers (:data:`BASELINES`: the laws and nonlinear MPC), the posture-regulation
laws (:mod:`wmr_gym.controllers.posture`) and posture MPC
(:mod:`wmr_gym.controllers.mpc_posture`; :data:`POSTURE_BASELINES`)."""

from collections.abc import Mapping
from typing import Any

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
    "POSTURE_BASELINES",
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

#: The posture baselines of the report, by name: ``(class, fixed gains)``: the laws,
#: then nonlinear MPC (the upper reference row, ``predictive``).
POSTURE_BASELINES: Mapping[str, tuple[type[Controller], dict[str, Any]]] = {
    "cartesian": (CartesianRegulator, {}),
    "cartesian_2dir": (CartesianRegulator, {"both_directions": True}),
    "polar": (PolarRegulator, {}),
    "polar_2dir": (PolarRegulator, {"both_directions": True}),
    "move_to_pose": (MoveToPoseController, {}),
    "nmpc": (NMPCRegulator, {}),
}
