"""Scenarios and suites of the benchmark protocol."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

from wmr_gym.controllers import BASELINES
from wmr_gym.core.validation import check_integer, check_positive, from_mapping, require
from wmr_gym.references.families import FAMILIES
from wmr_gym.robot.conditions import get_conditions, get_initial_error, mixture
from wmr_gym.robot.profiles import get_robot

__all__ = ["Scenario", "ROBUSTNESS_AXES", "SELECTION_FAMILIES", "check_scenario",
           "standard_suite", "caveats_suite", "robustness_suite", "robustness_axis",
           "robustness_label", "ROBUSTNESS_UNITS",
           "scenario_from_dict", "selection_scenarios"]


def check_scenario(sc: Any, resolvers: tuple[tuple[str, Callable[[Any], Any]], ...]) -> None:
    """The checks every scenario class shares: a name, the episodes, duration and
    ``dt``, the preset fields (each resolved by its resolver) and ``gains`` a
    mapping. Errors name the class and the field."""
    owner = type(sc).__name__
    require(isinstance(sc.name, str) and bool(sc.name), owner, "name",
            f"must be a non-empty string, got {sc.name!r}")
    check_integer(owner, "episodes", sc.episodes, 1, 1 << 20)
    check_positive(owner, "duration", sc.duration)
    check_positive(owner, "dt", sc.dt)
    for field, resolve in resolvers:
        try:
            resolve(getattr(sc, field))
        except ValueError as exc:
            raise ValueError(f"{owner}.{field}: {exc}") from None
    require(isinstance(sc.gains, Mapping), owner, "gains",
            f"must be a dict of policy name to gains, got {type(sc.gains).__name__}")


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One cell of the protocol: a reference under given conditions.

    Parameters
    ----------
    name
        Unique label.
    trajectory
        Family name (see :data:`~wmr_gym.references.families.FAMILIES`).
    conditions
        Preset name or dict of :class:`~wmr_gym.robot.conditions.Conditions` fields.
    initial_error
        Preset name or dict of :class:`~wmr_gym.robot.conditions.InitialError` fields.
    robot
        Robot profile name.
    duration
        Episode length [s].
    episodes
        Episodes (seeds ``seed .. seed + episodes - 1``), run as one batch.
    trajectory_kwargs
        Extra arguments of the family.
    dt
        Control period [s].
    point_b
        Point-B controllers track ``p_d`` with B itself (a path for B).
    gains
        Per-policy gain overrides, e.g. ``{"linearized": {"a": 1.0}}``.
    v_max, omega_max
        Override of the robot's limits [m/s, rad/s] (``None``: the profile's).
    """

    name: str
    trajectory: str = "random"
    conditions: Any = "realistic"
    initial_error: Any = "small"
    robot: str = "pioneer3dx"
    duration: float = 20.0
    episodes: int = 16
    trajectory_kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    dt: float = 0.05
    point_b: bool = False
    gains: Mapping[str, Mapping[str, Any]] = dataclasses.field(default_factory=dict)
    v_max: float | None = None
    omega_max: float | None = None

    def __post_init__(self) -> None:
        # everything a suite run would fail on later is checked here, at construction
        check_scenario(self, (("conditions", get_conditions),
                              ("initial_error", get_initial_error), ("robot", get_robot)))
        require(isinstance(self.trajectory, str) and self.trajectory in FAMILIES, "Scenario",
                "trajectory", f"unknown family {self.trajectory!r}; choose from "
                f"{sorted(FAMILIES)}")
        for field in ("v_max", "omega_max"):
            if getattr(self, field) is not None:
                check_positive("Scenario", field, getattr(self, field))
        require(isinstance(self.trajectory_kwargs, Mapping), "Scenario", "trajectory_kwargs",
                f"must be a dict, got {type(self.trajectory_kwargs).__name__}")
        for policy, gains in self.gains.items():
            require(policy in BASELINES, "Scenario", "gains",
                    f"unknown policy {policy!r}; choose from {sorted(BASELINES)}")
            names = _gain_names(BASELINES[policy])
            unknown = sorted(set(gains) - set(names))
            require(not unknown, "Scenario", "gains",
                    f"unknown gain(s) {unknown} of {policy!r}; valid: {sorted(names)}")
        require(isinstance(self.point_b, bool), "Scenario", "point_b",
                f"must be True or False, got {self.point_b!r}")

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the env for this scenario.

        A spline's duration is set by its waypoints and speed, not ``duration``.
        """
        timing = {} if self.trajectory == "spline" else {"duration": self.duration}
        return {"trajectory": self.trajectory, "conditions": self.conditions,
                "initial_error": self.initial_error, "robot": self.robot, "dt": self.dt,
                "trajectory_kwargs": {**timing, **self.trajectory_kwargs},
                "v_max": self.v_max, "omega_max": self.omega_max, "warn_infeasible": False}

    def row_fields(self) -> dict[str, str]:
        """The columns that describe this scenario in a results table."""
        return {"trajectory": self.trajectory, "conditions": str(self.conditions),
                "initial_error": str(self.initial_error)}

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _gain_names(cls: Any) -> tuple[str, ...]:
    """The gains of a controller class (:meth:`~wmr_gym.controllers.Controller.gain_defaults`)."""
    return tuple(cls.gain_defaults())


def scenario_from_dict(data: Mapping[str, Any]) -> Scenario:
    """A scenario from a mapping; unknown fields raise ``ValueError``."""
    return from_mapping(Scenario, data)


def standard_suite() -> list[Scenario]:
    out = []
    for family in ("line", "circle", "figure_eight", "sinusoid", "square", "spline",
                   "stop_and_go", "random"):
        for cond in ("ideal", "realistic", "harsh"):
            for init in ("small", "large"):
                out.append(Scenario(f"{family}/{cond}/{init}", family, cond, init,
                                    point_b=family == "square"))
    return out


def caveats_suite() -> list[Scenario]:
    return [
        # the linear design is local: from far away, with a = 1 close to |omega_d|
        # and no saturation to hide it, it degrades where the nonlinear law converges
        Scenario("far_start", "figure_eight", "ideal", {"position_min": 2.0, "position_max": 2.5,
                                                        "heading_max": 3.0},
                 trajectory_kwargs={"speed": 0.8, "size": 1.0},
                 gains={"linearized": {"a": 1.0}}, v_max=50.0, omega_max=50.0),
        Scenario("fast_varying", "figure_eight", "ideal", "small",
                 trajectory_kwargs={"speed": 1.0, "size": 0.8}),
        Scenario("stop_and_go", "stop_and_go", "ideal", "small"),
        Scenario("reverse", "circle", "ideal", "large", trajectory_kwargs={"reverse": True}),
        Scenario("square_corners", "square", "ideal", "small", point_b=True),
    ]


def robustness_suite() -> list[Scenario]:
    out = []
    sweeps = {
        "loc_noise": [{"loc_noise_xy": x, "loc_noise_theta": x} for x in (0, .01, .03, .06, .1)],
        "delay": [{"delay_steps": d} for d in (0, 1, 2, 4, 6)],
        "lag": [{"lag_tau": t, "substeps": 4} for t in (0, .05, .1, .2, .4)],
        "slip": [{"slip_v": s, "slip_omega": 2 * s} for s in (0, .05, .1, .2, .3)],
    }
    for sweep, levels in sweeps.items():
        for level, cond in enumerate(levels):
            out.append(Scenario(f"{sweep}/{level}", "random", cond, "small"))
    for level, r in enumerate((0.0, 0.5, 1.0, 2.0, 3.0)):
        out.append(Scenario(f"initial_error/{level}", "random", "ideal",
                            {"position_min": r, "position_max": r, "heading_max": min(3.0, r)}))
    return out


#: The physical axis of each robustness sweep: its label, the value of a scenario, and
#: the value's unit in a table's header.
ROBUSTNESS_UNITS = {"loc_noise": "m", "delay": "ms", "lag": "s", "slip": "%",
                    "initial_error": "m"}
ROBUSTNESS_AXES: Mapping[str, tuple[str, Any]] = {
    "loc_noise": ("localization noise σ [m] (and [rad])",
                  lambda sc: float(sc.conditions["loc_noise_xy"])),
    "delay": ("input delay [ms]", lambda sc: 1000.0 * sc.dt * sc.conditions["delay_steps"]),
    "lag": ("velocity-loop lag τ [s]", lambda sc: float(sc.conditions["lag_tau"])),
    "slip": ("slip on v [%] (on ω: twice)", lambda sc: 100.0 * sc.conditions["slip_v"]),
    "initial_error": ("initial position error [m]",
                      lambda sc: float(sc.initial_error["position_max"])),
}


def robustness_axis(scenario: Scenario) -> tuple[str, str, float]:
    """``(sweep, axis label, physical value)`` of a robustness scenario."""
    sweep = scenario.name.split("/")[0]
    label, value = ROBUSTNESS_AXES[sweep]
    return sweep, label, value(scenario)


def robustness_label(scenario: Scenario) -> str:
    """A robustness scenario's column header with its physical value, e.g.
    ``loc_noise 0.03 m`` or ``delay 100 ms``."""
    sweep, _, value = robustness_axis(scenario)
    return f"{sweep} {value:g} {ROBUSTNESS_UNITS[sweep]}"


#: Reference families and initial errors of the held-out suite: no agent trains on them
#: (training draws ``"random"`` references from ``"large"`` errors), none is selected on
#: them and no gain is tuned on them (:data:`SELECTION_FAMILIES`, small and large errors).
HOLDOUT_FAMILIES = ("lissajous", "spiral")
HOLDOUT_INITIAL_ERRORS = ("medium",)


def holdout_suite(episodes: int = 32) -> list[Scenario]:
    """The held-out suite: :data:`HOLDOUT_FAMILIES` x ideal/realistic/harsh x
    :data:`HOLDOUT_INITIAL_ERRORS`, ``episodes`` each (64 a preset), with the report's
    seeds. The headline's comparison is repeated on it."""
    return [Scenario(f"{fam}/{cond}/{init}", fam, cond, init, episodes=episodes)
            for fam in HOLDOUT_FAMILIES for cond in ("ideal", "realistic", "harsh")
            for init in HOLDOUT_INITIAL_ERRORS]


#: Reference families of the agents' model selection and of the laws' gain tuning
#: (training draws from the ``"random"`` family only).
SELECTION_FAMILIES = ("figure_eight", "square", "spline", "stop_and_go")


def selection_scenarios(conditions: Any, episodes: int = 8, duration: float = 20.0
                        ) -> list[Scenario]:
    """The scenarios agents are model-selected on and the laws' gains are tuned on:
    :data:`SELECTION_FAMILIES` x ``conditions`` (a preset or a list) x small and
    large initial errors. Their seeds must differ from the report's."""
    mix = mixture(conditions)
    return [Scenario(f"{fam}/{c}/{init}", fam, c, init, episodes=episodes, duration=duration,
                     point_b=fam == "square")
            for fam in SELECTION_FAMILIES for c in mix for init in ("small", "large")]


#: The selection family the agents' model selection also drives in reverse.
REVERSE_SELECTION_FAMILY = "spline"


def reverse_selection_scenarios(conditions: Any, episodes: int = 8, duration: float = 20.0
                                ) -> list[Scenario]:
    """The agents' model selection's reverse scenarios: the
    :data:`REVERSE_SELECTION_FAMILY` driven backwards (``v_d < 0``) x ``conditions`` x
    small and large initial errors, so that a checkpoint that cannot reverse is not
    selected. (The laws' gain tuning keeps the forward scenarios.)"""
    mix = mixture(conditions)
    fam = REVERSE_SELECTION_FAMILY
    return [Scenario(f"{fam}/{c}/{init}/reverse", fam, c, init, episodes=episodes,
                     duration=duration, trajectory_kwargs={"reverse": True})
            for c in mix for init in ("small", "large")]
