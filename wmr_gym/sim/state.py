"""One declaration of the simulator's arrays, its info and its kernel parameters.

Everything that the compiled kernel (:mod:`wmr_gym.sim.kernel`) reads or writes
is declared here once, and every list of it is derived from these
declarations:

* :data:`STATE_SPECS`: the per-row state that carries over from step to step,
  bundled as a :class:`State` named tuple (the kernel's ``st`` argument);
* :data:`OUTPUT_SPECS`: what a step or reset writes for the caller, bundled as
  :class:`Outputs` (the kernel's ``out``);
* :data:`INFO_SPECS`: the ``info`` keys, each a view of one output; the
  single env's info is row ``i`` of :func:`batch_info` (:func:`row_info`);
* :class:`KernelParams`: the scalars of the task, built by name (a missing or
  unknown one raises) into a vector that the kernel reads as ``par[P.<name>]``.

The kernel takes the state and the outputs as plain tuples (numba dispatches
those faster than named tuples) and indexes them with the constants
:data:`S` and :data:`O` (``st[S.pose]``, ``out[O.obs]``).

Adding an effect means adding its state or output here, its parameter to
:class:`KernelParams` and its value in
:meth:`~wmr_gym.tasks.tracking.simulator.TrackingSimulator.kernel_params`, and using them in
the kernel; allocation, copies, infos and argument lists follow.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections import namedtuple
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["ArraySpec", "TaskSpec", "TASKS", "InfoSpec", "InfoPlan", "info_plan",
           "STATE_SPECS", "OUTPUT_SPECS", "INFO_SPECS", "State", "Outputs", "KernelParams", "S",
           "O", "P", "LAYOUT_DIGEST", "index_namespace", "allocate", "array_shape", "batch_info",
           "row_info", "make_params"]


@dataclasses.dataclass(frozen=True)
class ArraySpec:
    """A per-row array of the simulator.

    Parameters
    ----------
    name : str
        Attribute name (in :class:`State` or :class:`Outputs`).
    shape : tuple of int or str
        Shape of one row's entry; a ``str`` names a size of the task (see
        :func:`array_shape`).
    dtype : type
        numpy dtype.
    doc : str
        Meaning and units.
    rows_last : bool
        Lay out as ``(*shape, num_envs)`` (one contiguous row per entry)
        instead of ``(num_envs, *shape)``.
    names : tuple of str, or str
        Names of the entries of a 1-d per-row shape (an info of it is a dict
        by these names); a ``str`` names the :class:`TaskSpec` field that
        holds them (the reward terms differ by task).
    task : str, optional
        The task that owns the array (its stage alone reads and writes it); another
        task's simulator allocates it with no rows. ``None``: every task's.
    """

    name: str
    shape: tuple[int | str, ...]
    dtype: type
    doc: str
    rows_last: bool = False
    names: tuple[str, ...] | str = ()
    task: str | None = None


#: State carried from step to step, one entry per row.
STATE_SPECS: tuple[ArraySpec, ...] = (
    ArraySpec("pose", (3,), np.float64, "true pose (x [m], y [m], theta [rad], unwrapped)"),
    ArraySpec("heading", (2,), np.float64, "cos, sin of the true heading"),
    ArraySpec("vel", (2,), np.float64, "state of the low-level velocity loop (v [m/s], "
              "omega [rad/s])"),
    ArraySpec("delay", ("delay_steps", 2), np.float64, "input delay line, oldest first"),
    ArraySpec("k", (), np.int64, "control periods since the reset"),
    ArraySpec("slip", (2,), np.float64, "this episode's slip factors on (v, omega)"),
    ArraySpec("keys", (), np.uint64, "this episode's noise key (wmr_gym.robot.noise)"),
    ArraySpec("prev_cmd", (2,), np.float64, "previous applied command (v [m/s], omega [rad/s])"),
    ArraySpec("prev_act", (2,), np.float64, "previous normalized action, clipped"),
    ArraySpec("held", (), np.int64, "control periods the goal tolerance has held",
              task="posture"),
    ArraySpec("potential", (), np.float64, "the reward's potential after the last step or "
              "reset", task="posture"),
    ArraySpec("odometry", (7,), np.float64, "odometry (wmr_gym.robot.odometry): the estimate "
              "(x [m], y [m], theta [rad], cos and sin of theta; the true pose while the "
              "effect is off) and this episode's errors (scale error epsilon [-], "
              "heading-bias rate r [rad/s])"),
)

#: Outputs of a step or reset, overwritten for the rows it touches.
OUTPUT_SPECS: tuple[ArraySpec, ...] = (
    ArraySpec("obs", ("obs_size",), np.float32, "observation (ObservationLayout)"),
    ArraySpec("reward", (), np.float64, "reward in [0, 1]"),
    ArraySpec("terminated", (), np.bool_, "the true position error left max_position_error"),
    ArraySpec("truncated", (), np.bool_, "the reference ended"),
    ArraySpec("meas", (3,), np.float64, "measured pose (x [m], y [m], theta [rad])"),
    ArraySpec("command", (2,), np.float64, "applied command, saturated (v [m/s], omega [rad/s])"),
    ArraySpec("executed", (2,), np.float64, "executed velocity (v [m/s], omega [rad/s])"),
    ArraySpec("error", (3,), np.float64, "true tracking error (e1 [m], e2 [m], e3 [rad])"),
    ArraySpec("terms", ("n_terms",), np.float64, "reward terms (the task's TaskSpec.terms)",
              rows_last=True, names="terms"),
    ArraySpec("ref_now", (5,), np.float64, "reference (x_d, y_d, theta_d, v_d, omega_d)"),
    ArraySpec("pose_now", (3,), np.float64, "true pose at the output's time"),
    ArraySpec("time", (), np.float64, "time since the reset [s]"),
    ArraySpec("success", (), np.bool_, "posture: the goal tolerance held for the dwell time "
              "(tracking: False)"),
)

State = namedtuple("State", [s.name for s in STATE_SPECS])  # type: ignore[misc]
State.__doc__ = "The per-row state arrays (:data:`STATE_SPECS`); the kernel's ``st``."
Outputs = namedtuple("Outputs", [s.name for s in OUTPUT_SPECS])  # type: ignore[misc]
Outputs.__doc__ = "The output arrays (:data:`OUTPUT_SPECS`); the kernel's ``out``."



def index_namespace(name: str, fields: tuple[str, ...]) -> types.ModuleType:
    """A namespace of the index of each field: numba folds a module's integer
    attributes into constants (it does not fold a named tuple's), so the
    kernel can index a heterogeneous tuple with ``st[S.pose]``."""
    space = types.ModuleType(f"{__name__}.{name}", f"Index of each field of {name}.")
    for index, field in enumerate(fields):
        setattr(space, field, index)
    return space


#: Index of each state array in the kernel's ``st`` tuple (``st[S.pose]``).
S = index_namespace("S", State._fields)
#: Index of each output array in the kernel's ``out`` tuple (``out[O.obs]``).
O = index_namespace("O", Outputs._fields)  # noqa: E741


def array_shape(spec: ArraySpec, num_envs: int, sizes: Mapping[str, int]) -> tuple[int, ...]:
    """Full shape of ``spec`` for ``num_envs`` rows; ``sizes`` resolves named sizes."""
    try:
        row = tuple(sizes[d] if isinstance(d, str) else d for d in spec.shape)
    except KeyError as exc:
        raise ValueError(f"{spec.name}: no size given for {exc.args[0]!r}") from None
    return (*row, num_envs) if spec.rows_last else (num_envs, *row)


def allocate(cls: Callable[..., Any], specs: tuple[ArraySpec, ...], num_envs: int,
             sizes: Mapping[str, int], make: Callable[..., NDArray[Any]] = np.zeros,
             task: str | None = None) -> Any:
    """A ``cls`` (:class:`State` or :class:`Outputs`) of fresh arrays made by ``make``
    for ``task`` (another task's arrays, :attr:`ArraySpec.task`, get no rows)."""
    return cls(*(make(array_shape(s, num_envs if s.task in (None, task) else 0, sizes),
                      dtype=s.dtype) for s in specs))


@dataclasses.dataclass(frozen=True)
class InfoSpec:
    """An ``info`` entry: a view of one output.

    Parameters
    ----------
    key : str
        The ``info`` key.
    output : str
        Name of the output in :data:`OUTPUT_SPECS`.
    columns : slice, optional
        Columns of the output (all when ``None``).
    doc : str
        Meaning and units.
    tasks : tuple of str, optional
        The tasks whose info has this key (all when ``None``).
    """

    key: str
    output: str
    columns: slice | None
    doc: str
    tasks: tuple[str, ...] | None = None


#: The info keys of the envs; ``reward_terms`` maps the task's reward terms to floats.
INFO_SPECS: tuple[InfoSpec, ...] = (
    InfoSpec("pose", "pose_now", None, "true pose (x [m], y [m], theta [rad])"),
    InfoSpec("measured_pose", "meas", None, "pose the observation was computed from"),
    InfoSpec("reference_pose", "ref_now", slice(0, 3), "(x_d [m], y_d [m], theta_d [rad])"),
    InfoSpec("reference_velocity", "ref_now", slice(3, 5), "(v_d [m/s], omega_d [rad/s])"),
    InfoSpec("command", "command", None, "applied command, saturated (v [m/s], omega [rad/s])"),
    InfoSpec("velocity", "executed", None, "executed velocity (v [m/s], omega [rad/s])"),
    InfoSpec("error", "error", None, "true tracking error (e1 [m], e2 [m], e3 [rad])"),
    InfoSpec("time", "time", None, "time since the reset [s]"),
    InfoSpec("reward_terms", "terms", None, "reward terms by name (TaskSpec.terms)"),
    InfoSpec("is_success", "success", None, "the goal was reached and held (SB3 reads it)",
             tasks=("posture",)),
)


_OUTPUTS = {o.name: o for o in OUTPUT_SPECS}

#: ``(key, output index, columns, scalar, entry names)`` of each info entry of a task.
InfoPlan = tuple[tuple[str, int, "slice | None", bool, tuple[str, ...]], ...]


def info_plan(task: TaskSpec) -> InfoPlan:
    """The info entries of ``task``, derived once per simulator from :data:`INFO_SPECS`."""
    plan = []
    for spec in INFO_SPECS:
        if spec.tasks is not None and task.name not in spec.tasks:
            continue
        output = _OUTPUTS[spec.output]
        names = getattr(task, output.names) if isinstance(output.names, str) else output.names
        plan.append((spec.key, Outputs._fields.index(spec.output), spec.columns,
                     output.shape == (), tuple(names)))
    return tuple(plan)




def batch_info(out: tuple[NDArray[Any], ...], plan: InfoPlan) -> dict[str, Any]:
    """The batched info of :data:`INFO_SPECS` (the entries of ``plan``): views of the
    outputs ``out``, not copies."""
    info: dict[str, Any] = {}
    for key, index, columns, _, names in plan:
        value = out[index]
        if names:  # one contiguous row per named entry
            info[key] = dict(zip(names, value, strict=True))
        else:
            info[key] = value if columns is None else value[:, columns]
    return info


def row_info(out: tuple[NDArray[Any], ...], i: int, plan: InfoPlan) -> dict[str, Any]:
    """Row ``i`` of :func:`batch_info`: copies, scalars as Python floats (flags as bools)."""
    info: dict[str, Any] = {}
    for key, index, columns, scalar, names in plan:
        value = out[index]
        if columns is not None:
            info[key] = value[i, columns].copy()
        elif scalar:
            info[key] = value[i].item()
        elif names:
            info[key] = dict(zip(names, value[:, i].tolist(), strict=True))
        else:
            info[key] = value[i].copy()
    return info


class KernelParams(NamedTuple):
    """The scalars of a task that the kernel reads (``par[P.<name>]``), SI units.

    One vector serves every task: the fields that a task owns (:attr:`TaskSpec.params`,
    the comments' ``tracking:`` and ``posture:``) are 0 in another task's vector.

    :func:`make_params` builds the kernel's vector from a mapping that must
    name every field; :data:`P` holds each field's index.
    """

    dt: float  #: control period [s]
    substeps: int  #: actuator substeps per period
    lag_alpha: float  #: low-level loop's per-substep factor 1 - exp(-h / tau)
    dv_max: float  #: largest change of v per substep [m/s] (inf: no limit)
    dw_max: float  #: largest change of omega per substep [rad/s]
    rim_speed_max: float  #: wheel rim speed limit [m/s] (0: no diamond)
    track_width: float  #: wheel separation [m]
    v_max: float  #: driving-velocity limit [m/s]
    omega_max: float  #: steering-velocity limit [rad/s]
    residual: bool  #: residual action mode
    residual_scale: float  #: share of the limits that a residual action of 1 adds
    noise_v: float  #: process noise on v [m/s]
    noise_omega: float  #: process noise on omega [rad/s]
    noise_xy: float  #: localization noise on x and y [m]
    noise_theta: float  #: localization noise on theta [rad]
    odometry_scale: float  #: odometry: standard deviation of the scale error [-]
    odometry_drift: float  #: odometry: standard deviation of the heading-bias rate [rad/s]
    max_position_error: float  #: tracking: termination bound [m]
    reward_scale: float  #: tracking: sigma_p [m]
    reward_heading: float  #: tracking: w_h
    reward_effort: float  #: tracking: w_e
    reward_smooth: float  #: tracking: w_s
    reward_smooth_gain: float  #: tracking: 1 / s_s^2 of the smoothness penalty
    preview_steps: int  #: preview poses H
    preview_stride: int  #: periods between preview poses
    previous_action: bool  #: the observation ends with the previous action
    obs_error: int  #: first column of (e1, e2, e3)
    obs_feedforward: int  #: tracking: first column of (v_d, omega_d)
    obs_preview: int  #: tracking: first column of the preview
    obs_previous_action: int  #: first column of the previous action
    error_bound: float  #: bound on the observed |e1|, |e2| [m]
    v_d_bound: float  #: tracking: bound on the observed |v_d| [m/s]
    omega_d_bound: float  #: tracking: bound on the observed |omega_d| [rad/s]
    preview_bound: float  #: tracking: bound on the observed preview |dx|, |dy| [m]
    start_position_min: float  #: tracking: smallest initial position offset [m]
    start_position_max: float  #: tracking: largest initial position offset [m]
    start_heading_max: float  #: tracking: largest initial heading offset [rad]
    slip_v: float  #: slip on v, uniform in +-slip_v per episode
    slip_omega: float  #: slip on omega
    ref_last: int  #: index of the reference's last sample
    ref_mask: int  #: ring mask of streamed references (-1: whole tables)
    goal_tolerance_xy: float  #: posture: largest position error of success [m]
    goal_tolerance_theta: float  #: posture: largest heading error of success [rad]
    dwell_steps: int  #: posture: periods the tolerance must hold for success
    time_cost: float  #: posture: reward paid per period
    success_bonus: float  #: posture: reward of the period that reaches success
    precision_weight: float  #: posture: weight of the potential's logarithmic terms
    obs_near: int  #: posture: first column of the near-field features (-1: none)
    obs_polar: int  #: posture: first column of (rho, gamma, delta)
    obs_trig: int  #: posture: first column of (cos, sin) of gamma, delta and e3
    max_distance: float  #: posture: termination bound on the distance to the goal [m]
    progress_scale: float  #: posture: distance [m] whose progress is worth a reward of 1
    goal_heading_weight: float  #: posture: weight of |e3| in the potential [1/rad]
    goal_effort_weight: float  #: posture: weight of the effort penalty
    goal_smooth_weight: float  #: posture: weight of the smoothness penalty


#: Index of each parameter in the kernel's parameter vector (``par[P.dt]``).
P = index_namespace("P", KernelParams._fields)


#: A digest of the layout that compiled code indexes (the fields of :class:`State`,
#: :class:`Outputs` and :class:`KernelParams`, in order): bound into every kernel
#: build's cache name, so a build compiled for another layout is never loaded.
LAYOUT_DIGEST = __import__("hashlib").sha1(repr((State._fields, Outputs._fields,
                                                 KernelParams._fields)).encode()).hexdigest()


@dataclasses.dataclass(frozen=True)
class TaskSpec:
    """What a task declares on the shared simulator: its name, reward terms and the
    kernel parameters that only its stage reads.

    The robot, the actuators and the integration are the same for every task;
    a task's compiled stage (:class:`wmr_gym.sim.kernel.TaskStage`) turns the
    pose into observation, reward and episode end. Declaring one registers it in
    :data:`TASKS`.

    Parameters
    ----------
    name : str
        The task's name (``"tracking"``, ``"posture"``); :data:`INFO_SPECS` entries
        may be limited to some tasks by it.
    terms : tuple of str
        Names of the reward terms (``info["reward_terms"]`` keys, the rows of
        the ``terms`` output).
    params : tuple of str
        Fields of :class:`KernelParams` that only this task sets (0 in the others').
    """

    name: str
    terms: tuple[str, ...]
    params: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = sorted(set(self.params) - set(KernelParams._fields))
        if unknown:
            raise ValueError(f"TaskSpec {self.name!r}: unknown parameter(s) {unknown}")
        for other in TASKS.values():
            if other.name != self.name and set(other.params) & set(self.params):
                raise ValueError(f"TaskSpec {self.name!r}: parameter(s) "
                                 f"{sorted(set(other.params) & set(self.params))} belong to "
                                 f"{other.name!r}")
        TASKS[self.name] = self


#: Every declared task by name (a :class:`TaskSpec` registers itself).
TASKS: dict[str, TaskSpec] = {}


def make_params(values: Mapping[str, Any], task: TaskSpec) -> NDArray[np.float64]:
    """The kernel's parameter vector of ``task``: ``values[name]`` cast to the declared
    type of ``name`` (then to float) at index ``P.<name>``; the parameters that other
    tasks own are 0.

    Raises
    ------
    ValueError
        If a field that ``task`` reads is missing, or a field is unknown or another
        task's (no parameter silently stays 0).
    """
    fields = KernelParams._fields
    others = {f for t in TASKS.values() if t.name != task.name for f in t.params}
    missing = [f for f in fields if f not in values and f not in others]
    unknown = sorted(set(values) - set(fields))
    foreign = sorted(set(values) & others)
    if missing or unknown or foreign:
        raise ValueError(f"KernelParams of {task.name!r}: missing {missing}, unknown "
                         f"{unknown}, another task's {foreign}")
    return np.array([float(_FIELD_TYPES[f](values[f])) if f in values else 0.0 for f in fields])


#: The declared type (float, int or bool) of each field of :class:`KernelParams`.
_FIELD_TYPES: dict[str, type] = typing.get_type_hints(KernelParams)
