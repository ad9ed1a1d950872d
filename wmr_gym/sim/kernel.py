"""The fused, batched simulation step shared by the single and the vector env.

It composes the scalar functions of :mod:`wmr_gym.robot.kinematics`,
:mod:`wmr_gym.robot.actions` and :mod:`wmr_gym.robot.noise` with a task's stage into
one compiled loop over the environments, so both envs run the same physics.

Per control period and environment:

1. clip the action and map it to ``(v, omega)`` (absolute or residual);
2. saturate it, curvature kept, into the box and (optionally) the wheel
   diamond: the *applied command*;
3. push it through the input delay (a FIFO of ``delay_steps`` periods);
4. on each substep: the first-order lag and acceleration limits of the
   low-level loop, then slip factors and process noise give the executed
   velocity, and the exact ZOH step advances the true pose;
5. the true error gives reward and termination; the measured pose (true pose
   plus localization noise) gives the observation.

The reference is read from ``ref``: a whole table per row (or one shared by
all rows), or, for a streamed random reference
(:mod:`wmr_gym.references.random_smooth`), a ring of ``ref_mask + 1`` samples per row.
A step runs over blocks of ``_BLOCK`` rows; in each block it first emits the
sample that the observation's preview reaches after the step (``k + 1 +
horizon``): by the family's block emitter (``StreamEmitter.rows``, vectorized
passes over the slab) when the block's rows are a run, as the envs' always
are, and row by row (``StreamEmitter.sample``) when they have gaps. The ring
holds at least ``horizon + 2`` samples, so the sample ``k`` of the feedforward
is still there. Sample ``n`` lies at
``ref[r, n & ref_mask]`` (``ref_mask = -1`` for tables); ``ref_last`` is the
last sample of the reference. Steps 1-4 then run on a slab, a
``(SLAB_COLUMNS, _BLOCK)`` array that holds the block's rows by column: a
loop gathers them, the command and each substep are loops over the columns
(the compiler vectorizes them; a half turn beyond the polynomials' range is
stepped again with libm), and a last loop scatters the slab back and runs
step 5 row by row.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import prange

from wmr_gym.core.jit import PARALLEL_MIN_ROWS, borrowing_jit, parallel_jit, rebind_globals
from wmr_gym.core.schedule import FastestOf, limit_to_usable_cores, threads
from wmr_gym.core.trig import SMALL_ANGLE, sinc_cos_poly_scalar, sinc_cos_scalar
from wmr_gym.references.base import (
    EMIT_GO,
    EMIT_SAMPLE,
    EMIT_SCRATCH,
    EMIT_SCRATCH_COLUMNS,
    EMIT_TIME,
    REF_COLUMNS,
    StreamEmitter,
)
from wmr_gym.robot.actions import action_to_command_scalar, command_to_action_scalar
from wmr_gym.robot.kinematics import (
    saturation_factor_scalar,
    tracking_error_cs_scalar,
    unicycle_step_cs_scalar,
    unicycle_turn_scalar,
    wrap_angle_scalar,
)
from wmr_gym.robot.noise import NOISE_CHANNELS, normal_scalar
from wmr_gym.robot.odometry import odometry_errors_scalar, odometry_step_scalar
from wmr_gym.sim import autoreset as _autoreset
from wmr_gym.sim.state import LAYOUT_DIGEST, O, P, S, index_namespace

__all__ = ["REF_COLUMNS", "SLAB_COLUMNS", "NO_STREAM", "StepKernel", "TaskStage",
           "step_kernel", "measure", "observe_error", "kernel_table", "no_stream", "work_slabs",
           "RESET_UNIFORMS"]

#: Uniforms per row that a reset (:func:`_reset_rows`) reads, before the reference's own.
RESET_UNIFORMS = 6


_CH_V, _CH_W, _CH_X, _CH_Y, _CH_TH = (NOISE_CHANNELS.index(c)
                                      for c in ("v", "omega", "x", "y", "theta"))

#: Rows per block of the step kernel: its streams and physics stay in cache in between.
_BLOCK = 256

#: What each column of a thread's slab (``work[thread]``, ``(SLAB_COLUMNS, _BLOCK)``) holds
#: for a block's rows, gathered from the state: its column index is ``W.<name>``.
SLAB_FIELDS = (
    ("action_v", "the action's first entry, as given"),
    ("action_omega", "the action's second entry"),
    ("v_d", "feedforward v_d of this period [m/s]"),
    ("omega_d", "feedforward omega_d [rad/s]"),
    ("command_v", "applied command v, saturated [m/s]"),
    ("command_omega", "applied command omega [rad/s]"),
    ("released_v", "command v that the delay line releases this period [m/s]"),
    ("released_omega", "command omega the delay line releases [rad/s]"),
    ("noise_v", "process noise on v this period [m/s]"),
    ("noise_omega", "process noise on omega [rad/s]"),
    ("x", "true x [m]"),
    ("y", "true y [m]"),
    ("theta", "true heading, unwrapped [rad]"),
    ("cos", "cos of the true heading"),
    ("sin", "sin of the true heading"),
    ("loop_v", "state of the low-level velocity loop, v [m/s]"),
    ("loop_omega", "state of the velocity loop, omega [rad/s]"),
    ("slip_v", "this episode's slip factor on v"),
    ("slip_omega", "slip factor on omega"),
    ("executed_v", "executed v of the last substep [m/s]"),
    ("executed_omega", "executed omega of the last substep [rad/s]"),
)
#: Index of each slab column (``w[W.x, j]``): folded into constants like ``S``, ``O``, ``P``.
W = index_namespace("W", tuple(name for name, _ in SLAB_FIELDS))
#: Columns of the step kernel's work slab.
SLAB_COLUMNS = len(SLAB_FIELDS)


@borrowing_jit
def no_stream(state, i, t, out, r, n, first):  # pragma: no cover - compiled
    """The sample emitter of references that are whole tables: nothing to emit."""


@borrowing_jit
def _no_stream_rows(state, i0, m, w):  # pragma: no cover - compiled
    """The block emitter of references that are whole tables: nothing to emit."""


@borrowing_jit
def _no_stream_start(u, rows, args):  # pragma: no cover - compiled
    """The stream starter of references that are whole tables: nothing to start."""


#: The stream emitters of references that are whole tables.
NO_STREAM = StreamEmitter(no_stream, _no_stream_rows, _no_stream_start)

#: The stream emitters that :func:`_step_block` calls; :class:`StepKernel` binds them per
#: family (these defaults are the tables', which emit nothing).
emit_stream, emit_stream_rows, _ = NO_STREAM

#: Runs of fewer rows are emitted row by row (the passes' set-up would cost more).
_RUN_MIN = 8

_REF_WIDTH = len(REF_COLUMNS)  # a ring's columns, and a sample's in the block emitter's slab
if SLAB_COLUMNS < EMIT_SCRATCH + EMIT_SCRATCH_COLUMNS:
    raise ImportError("the step kernel's slab has fewer columns than a block emitter uses")


@borrowing_jit(inline="always")  # numba-IR inlined into the row loops
def measure(i, k, c, s, st, ref, r, par, out):
    """Measured pose and true error of row ``i`` at step ``k``, for every task;
    ``(c, s)`` are the cosine and sine of the true heading.

    Writes ``out[O.ref_now]``, ``out[O.pose_now]``, ``out[O.time]`` (``k dt``
    [s]), ``out[O.error]`` (true) and ``out[O.meas]``. Returns ``cos e3``
    (true), the measured error ``(m1, m2, m3)`` and the measured pose
    ``(mx, my, mth)`` with its heading's cosine and sine ``(mc, ms)``."""
    last, mask = int(par[P.ref_last]), int(par[P.ref_mask])
    kk = np.uint64(min(k, last) & mask)
    xd, yd, thd = ref[r, kk, 0], ref[r, kk, 1], ref[r, kk, 2]
    for col in range(5):
        out[O.ref_now][i, col] = ref[r, kk, col]
    x, y, th = st[S.pose][i, 0], st[S.pose][i, 1], st[S.pose][i, 2]
    out[O.pose_now][i, 0], out[O.pose_now][i, 1], out[O.pose_now][i, 2] = x, y, th
    out[O.time][i] = k * par[P.dt]
    e1, e2, e3 = tracking_error_cs_scalar(x, y, c, s, th, xd, yd, thd)
    cos_e3 = c * ref[r, kk, 5] + s * ref[r, kk, 6]  # cos(theta_d - theta)
    out[O.error][i, 0], out[O.error][i, 1], out[O.error][i, 2] = e1, e2, e3
    odometry = par[P.odometry_scale] > 0.0 or par[P.odometry_drift] > 0.0
    if odometry:  # the dead-reckoning estimate (wmr_gym.robot.odometry)
        odom = st[S.odometry]
        mx, my, mth, mc, ms = odom[i, 0], odom[i, 1], odom[i, 2], odom[i, 3], odom[i, 4]
    else:
        mx, my, mth, mc, ms = x, y, th, c, s
    key = st[S.keys][i]
    if par[P.noise_xy] > 0.0:
        mx += par[P.noise_xy] * normal_scalar(key, k, _CH_X)
        my += par[P.noise_xy] * normal_scalar(key, k, _CH_Y)
    if par[P.noise_theta] > 0.0:
        turn = par[P.noise_theta] * normal_scalar(key, k, _CH_TH)
        sinc, ct = sinc_cos_scalar(turn)
        sn = turn * sinc
        mth += turn
        mc, ms = mc * ct - ms * sn, ms * ct + mc * sn
    out[O.meas][i, 0], out[O.meas][i, 1], out[O.meas][i, 2] = mx, my, mth
    if par[P.noise_xy] > 0.0 or par[P.noise_theta] > 0.0 or odometry:
        m1, m2, m3 = tracking_error_cs_scalar(mx, my, mc, ms, mth, xd, yd, thd)
    else:
        m1, m2, m3 = e1, e2, e3
    return cos_e3, m1, m2, m3, mx, my, mth, mc, ms


@borrowing_jit(inline="always")
def observe_error(obs, i, par, m1, m2, m3):
    """Write the measured error ``(m1, m2, m3)`` at the columns ``par[P.obs_error]``,
    ``|m1|, |m2|`` clipped to ``par[P.error_bound]`` (every task observes it)."""
    bound = par[P.error_bound]
    col = int(par[P.obs_error])
    obs[i, col] = min(bound, max(-bound, m1))
    obs[i, col + 1] = min(bound, max(-bound, m2))
    obs[i, col + 2] = m3


class TaskStage(NamedTuple):
    """The compiled functions of a task, bound into the kernel by :class:`StepKernel`.

    Attributes
    ----------
    observe : compiled ``(i, k, c, s, st, ref, r, par, out) -> aux``
        Observation of row ``i`` after step ``k`` (or at a reset), from
        :func:`measure`; ``aux`` (a float) is handed to ``outcome``.
    outcome : compiled ``(i, k, v, w, vd, wd, aux, n_steps, st, par, out)``
        Reward, reward terms, termination, truncation and success of row
        ``i`` after step ``k``; ``st[S.prev_cmd]`` still holds the previous command.
    start : compiled ``(i, st, ref, r, par, out)``
        Task state of a row that a reset has just observed.
    """

    observe: Any
    outcome: Any
    start: Any


def _bound_per_build(*args: object) -> None:
    """A name of the kernel's source that every build binds anew (:class:`StepKernel`,
    through :func:`~wmr_gym.core.jit.rebind_globals`): never called as it is."""
    raise NotImplementedError("bound by StepKernel for each stream emitter and task stage")


#: The task stage that the kernel's source calls (:class:`TaskStage`'s fields) and the
#: compiled kernels that call each other; :class:`StepKernel` binds each per build.
task_observe = task_outcome = task_start = _bound_per_build
step_block = observe_rows = _bound_per_build


def _observe_rows(rows, st, ref, par, out):  # pragma: no cover - compiled per task
    """Fill observation, measured pose and true error for the given rows (the
    task's ``task_observe``, bound by :class:`StepKernel`)."""
    shared = ref.shape[0] == 1
    for n in range(rows.size):
        i = rows[n]
        heading = st[S.heading]
        task_observe(i, st[S.k][i], heading[i, 0], heading[i, 1], st, ref,
                     0 if shared else i, par, out)
        if par[P.previous_action] > 0.0:
            col = int(par[P.obs_previous_action])
            out[O.obs][i, col], out[O.obs][i, col + 1] = st[S.prev_act][i, 0], st[S.prev_act][i, 1]


def _reset_rows(rows, u, poses, given, st, ref, par, out):  # pragma: no cover - compiled
    """Start new episodes in ``rows`` from the uniforms ``u`` ``(m, >= RESET_UNIFORMS)``.

    ``u[:, 0:3]``: initial offset radius, direction and heading; ``u[:, 3:5]``:
    slip on v and omega; ``u[:, 5]``: the 53-bit noise key. With ``given``
    the start poses are ``poses`` ``(m, 3)`` instead of the random offset.
    The velocity loop, the delay line and the previous command start at the
    saturated feedforward, the previous action at its normalized value. The
    task's ``task_start`` (bound by :class:`StepKernel`) runs last, on the
    first observation.
    """
    shared = ref.shape[0] == 1
    depth = st[S.delay].shape[1]
    for n in range(rows.size):
        i = rows[n]
        r = 0 if shared else i
        st[S.keys][i] = np.uint64(u[n, 5] * 2.0**53)
        if given:
            x, y, th = poses[n, 0], poses[n, 1], poses[n, 2]
        else:
            radius = par[P.start_position_min] + (par[P.start_position_max]
                                               - par[P.start_position_min]) * u[n, 0]
            angle = 2.0 * math.pi * u[n, 1]
            x = ref[r, 0, 0] + radius * math.cos(angle)
            y = ref[r, 0, 1] + radius * math.sin(angle)
            th = wrap_angle_scalar(ref[r, 0, 2] + par[P.start_heading_max] * (2.0 * u[n, 2] - 1.0))
        st[S.pose][i, 0], st[S.pose][i, 1], st[S.pose][i, 2] = x, y, th
        st[S.heading][i, 0], st[S.heading][i, 1] = math.cos(th), math.sin(th)
        odom = st[S.odometry]  # the odometry starts at the true pose
        odom[i, 0], odom[i, 1], odom[i, 2] = x, y, th
        odom[i, 3], odom[i, 4] = st[S.heading][i, 0], st[S.heading][i, 1]
        odom[i, 5], odom[i, 6] = odometry_errors_scalar(
            st[S.keys][i], par[P.odometry_scale], par[P.odometry_drift])
        st[S.slip][i, 0] = 1.0 + par[P.slip_v] * (2.0 * u[n, 3] - 1.0)
        st[S.slip][i, 1] = 1.0 + par[P.slip_omega] * (2.0 * u[n, 4] - 1.0)
        vd, wd = ref[r, 0, 3], ref[r, 0, 4]
        f = saturation_factor_scalar(vd, wd, par[P.v_max], par[P.omega_max], par[P.rim_speed_max],
                                     par[P.track_width])
        v0, w0 = f * vd, f * wd
        st[S.vel][i, 0], st[S.vel][i, 1] = v0, w0
        for j in range(depth):
            st[S.delay][i, j, 0], st[S.delay][i, j, 1] = v0, w0
        st[S.prev_cmd][i, 0], st[S.prev_cmd][i, 1] = v0, w0
        out[O.command][i, 0], out[O.command][i, 1] = v0, w0
        out[O.executed][i, 0], out[O.executed][i, 1] = v0, w0
        a_v, a_w = command_to_action_scalar(v0, w0, vd, wd, par[P.v_max], par[P.omega_max],
                                            par[P.residual] > 0.0, par[P.residual_scale])
        st[S.prev_act][i, 0], st[S.prev_act][i, 1] = np.float32(a_v), np.float32(a_w)
        st[S.k][i] = 0
        out[O.reward][i] = 0.0
        out[O.terminated][i] = False
        out[O.truncated][i] = False
        out[O.success][i] = False
        for j in range(out[O.terms].shape[0]):
            out[O.terms][j, i] = 0.0
    observe_rows(rows, st, ref, par, out)
    for n in range(rows.size):
        task_start(rows[n], st, ref, 0 if shared else rows[n], par, out)


@borrowing_jit(inline="always")
def _velocity_loop(lv, lw, j, par, w):
    """One substep of the low-level velocity loop of slab column ``j`` from its
    state ``(lv, lw)``: the first-order lag and acceleration limits towards the
    command the delay line released, then slip and process noise. Returns the
    new state and the executed velocity ``(ev, ew)`` [m/s, rad/s]."""
    lv += min(par[P.dv_max], max(-par[P.dv_max], par[P.lag_alpha] * (w[W.released_v, j] - lv)))
    lw += min(par[P.dw_max], max(-par[P.dw_max], par[P.lag_alpha] * (w[W.released_omega, j] - lw)))
    return (lv, lw, lv * w[W.slip_v, j] + w[W.noise_v, j],
            lw * w[W.slip_omega, j] + w[W.noise_omega, j])


@borrowing_jit(inline="always")
def _gather(lo, m, rows, actions, st, ref, par, w):
    """Stage 1, the inputs: the block's ``m`` rows from ``rows[lo]`` into the slab's
    columns (action, feedforward, true pose, velocity loop, slip, the command the
    delay line releases) and this period's process noise."""
    shared = ref.shape[0] == 1
    depth = st[S.delay].shape[1]
    last, mask = int(par[P.ref_last]), int(par[P.ref_mask])
    pose, heading, vel, delay, k = st[S.pose], st[S.heading], st[S.vel], st[S.delay], st[S.k]
    slip, keys = st[S.slip], st[S.keys]
    noisy = par[P.noise_v] > 0.0 or par[P.noise_omega] > 0.0
    for j in range(m):
        i = np.uint64(rows[lo + j])
        kk = np.uint64(min(k[i], last) & mask)
        r = np.uint64(0) if shared else i
        w[W.action_v, j], w[W.action_omega, j] = actions[i, 0], actions[i, 1]
        w[W.v_d, j], w[W.omega_d, j] = ref[r, kk, 3], ref[r, kk, 4]
        w[W.x, j], w[W.y, j], w[W.theta, j] = pose[i, 0], pose[i, 1], pose[i, 2]
        w[W.cos, j], w[W.sin, j] = heading[i, 0], heading[i, 1]
        w[W.loop_v, j], w[W.loop_omega, j] = vel[i, 0], vel[i, 1]
        w[W.slip_v, j], w[W.slip_omega, j] = slip[i, 0], slip[i, 1]
        if depth > 0:
            w[W.released_v, j], w[W.released_omega, j] = delay[i, 0, 0], delay[i, 0, 1]
        nv = 0.0
        nw = 0.0
        if noisy:
            nv = par[P.noise_v] * normal_scalar(keys[i], k[i], _CH_V)
            nw = par[P.noise_omega] * normal_scalar(keys[i], k[i], _CH_W)
        w[W.noise_v, j], w[W.noise_omega, j] = nv, nw


@borrowing_jit(inline="always")
def _actuators(m, depth, par, w):
    """Stage 2, the command: each action mapped to ``(v, omega)`` (absolute or
    residual) and saturated into the box and the wheel diamond, curvature kept (a
    vectorized loop over the slab); without a delay line it is also what the
    velocity loop receives."""
    vmax, wmax = par[P.v_max], par[P.omega_max]
    residual = par[P.residual] > 0.0
    for j in range(m):
        v, om = action_to_command_scalar(w[W.action_v, j], w[W.action_omega, j], w[W.v_d, j],
                                         w[W.omega_d, j], vmax, wmax, residual,
                                         par[P.residual_scale])
        f = saturation_factor_scalar(v, om, vmax, wmax, par[P.rim_speed_max], par[P.track_width])
        w[W.command_v, j], w[W.command_omega, j] = v * f, om * f
        if depth == 0:
            w[W.released_v, j], w[W.released_omega, j] = v * f, om * f


@borrowing_jit(inline="always")
def _kinematics(lo, m, rows, st, par, w):
    """Stage 3, the motion: per substep the velocity loop (lag, acceleration limits,
    slip, process noise) and the exact ZOH step of the true pose, each a vectorized
    loop over the slab; rows that turned beyond the polynomials' range are stepped
    again from the state with libm."""
    n_sub = int(par[P.substeps])
    h = par[P.dt] / n_sub
    big = False
    for _ in range(n_sub):
        for j in range(m):
            lv, lw, ev, ew = _velocity_loop(w[W.loop_v, j], w[W.loop_omega, j], j, par, w)
            half = 0.5 * ew * h
            big |= abs(half) > SMALL_ANGLE  # those rows are stepped again below, with libm
            sinc, ch = sinc_cos_poly_scalar(half)
            w[W.x, j], w[W.y, j], w[W.cos, j], w[W.sin, j] = unicycle_turn_scalar(
                w[W.x, j], w[W.y, j], w[W.cos, j], w[W.sin, j], ev, h, half, sinc, ch)
            w[W.theta, j] += ew * h
            w[W.loop_v, j], w[W.loop_omega, j] = lv, lw
            w[W.executed_v, j], w[W.executed_omega, j] = ev, ew
    if big:  # a turn beyond the polynomials' range: those rows anew, from the state
        pose, heading, vel = st[S.pose], st[S.heading], st[S.vel]
        for j in range(m):
            i = np.uint64(rows[lo + j])
            x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
            c, s = heading[i, 0], heading[i, 1]
            lv, lw = vel[i, 0], vel[i, 1]
            redo = False
            ev = 0.0
            ew = 0.0
            for _ in range(n_sub):
                lv, lw, ev, ew = _velocity_loop(lv, lw, j, par, w)
                redo |= abs(0.5 * ew * h) > SMALL_ANGLE
                x, y, c, s = unicycle_step_cs_scalar(x, y, c, s, ev, ew, h)
                th += ew * h
            if redo:
                w[W.x, j], w[W.y, j], w[W.theta, j], w[W.cos, j], w[W.sin, j] = x, y, th, c, s
                w[W.executed_v, j], w[W.executed_omega, j] = ev, ew


def _step_block(blk, rows, actions, st, ref, streams, n_steps, par, w, out):  # pragma: no cover
    """Advance the rows ``rows[blk * _BLOCK : (blk + 1) * _BLOCK]`` by one control
    period through the slab ``w`` ``(SLAB_COLUMNS, _BLOCK)``, which no other thread
    uses meanwhile (see the module docstring).

    First the reference samples that the preview reaches after this step
    (``streams`` holds the rows' streams when ``ref`` is a ring; ``emit_stream`` and
    ``emit_stream_rows`` are bound per family), then the robot's stages
    (:func:`_gather`, :func:`_actuators`, :func:`_kinematics`, then the scatter of the
    slab into the state), then, row by row, the task's (``task_observe``,
    ``task_outcome``, bound per task).
    """
    last = int(par[P.ref_last])
    mask = int(par[P.ref_mask])
    horizon = int(par[P.preview_steps]) * int(par[P.preview_stride])
    k, prev_cmd, prev_act = st[S.k], st[S.prev_cmd], st[S.prev_act]
    obs = out[O.obs]
    lo = blk * _BLOCK
    hi = min(rows.size, lo + _BLOCK)
    m = hi - lo  # the block's rows go through the slab w, (SLAB_COLUMNS, _BLOCK)
    i0 = rows[lo]
    if mask >= 0 and m >= _RUN_MIN and rows[hi - 1] - i0 == m - 1:  # first the samples
        for j in range(m):  # that the preview reaches after this step; a run of rows: in passes
            ahead = k[np.uint64(i0 + j)] + 1 + horizon
            w[EMIT_TIME, j] = ahead * par[P.dt]
            w[EMIT_GO, j] = 1.0 if ahead <= last else 0.0
        emit_stream_rows(streams, i0, m, w)
        for j in range(m):  # into the rings of the rows that emitted
            if w[EMIT_GO, j] > 0.0:
                i = np.uint64(i0 + j)
                slot = np.uint64((k[i] + 1 + horizon) & mask)
                for col in range(_REF_WIDTH):
                    ref[i, slot, col] = w[EMIT_SAMPLE + col, j]
    elif mask >= 0:  # rows with gaps between them: one by one
        for n in range(lo, hi):
            i = rows[n]
            ahead = k[i] + 1 + horizon
            if ahead <= last:
                emit_stream(streams, i, ahead * par[P.dt], ref, i, ahead & mask, False)
    odometry = par[P.odometry_scale] > 0.0 or par[P.odometry_drift] > 0.0
    _gather(lo, m, rows, actions, st, ref, par, w)
    _actuators(m, st[S.delay].shape[1], par, w)
    _kinematics(lo, m, rows, st, par, w)
    shared = ref.shape[0] == 1
    delay, vel, heading, pose = st[S.delay], st[S.vel], st[S.heading], st[S.pose]
    depth = delay.shape[1]
    for j in range(m):  # stage 4, the state: the slab back into the rows, then the task's
        i = np.uint64(rows[lo + j])  # observation and outcome
        r = np.uint64(0) if shared else i
        v, om = w[W.command_v, j], w[W.command_omega, j]
        out[O.command][i, 0], out[O.command][i, 1] = v, om
        if depth > 0:  # a shift register, oldest first (no modulo on the hot path)
            for q in range(depth - 1):
                delay[i, q, 0], delay[i, q, 1] = delay[i, q + 1, 0], delay[i, q + 1, 1]
            delay[i, depth - 1, 0], delay[i, depth - 1, 1] = v, om
        vel[i, 0], vel[i, 1] = w[W.loop_v, j], w[W.loop_omega, j]
        if odometry:  # dead reckoning of this period's true motion, from the old pose
            odom = st[S.odometry]
            (odom[i, 0], odom[i, 1], odom[i, 2], odom[i, 3],
             odom[i, 4]) = odometry_step_scalar(
                odom[i, 0], odom[i, 1], odom[i, 2], odom[i, 3], odom[i, 4], pose[i, 0],
                pose[i, 1], pose[i, 2], heading[i, 0], heading[i, 1], w[W.x, j], w[W.y, j],
                w[W.theta, j], odom[i, 5], odom[i, 6] * par[P.dt])
        c, s = w[W.cos, j], w[W.sin, j]
        norm = 1.5 - 0.5 * (c * c + s * s)  # one Newton step back to |(c, s)| = 1
        c *= norm
        s *= norm
        heading[i, 0], heading[i, 1] = c, s
        out[O.executed][i, 0], out[O.executed][i, 1] = w[W.executed_v, j], w[W.executed_omega, j]
        pose[i, 0], pose[i, 1], pose[i, 2] = w[W.x, j], w[W.y, j], w[W.theta, j]
        k[i] += 1
        aux = task_observe(i, k[i], c, s, st, ref, r, par, out)
        a_v = min(1.0, max(-1.0, w[W.action_v, j]))
        a_w = min(1.0, max(-1.0, w[W.action_omega, j]))
        if par[P.previous_action] > 0.0:
            col = int(par[P.obs_previous_action])
            obs[i, col], obs[i, col + 1] = a_v, a_w
        task_outcome(i, k[i], v, om, w[W.v_d, j], w[W.omega_d, j], aux, n_steps, st, par,
                     out)
        prev_cmd[i, 0], prev_cmd[i, 1] = v, om
        prev_act[i, 0], prev_act[i, 1] = a_v, a_w


def _step_rows_serial(rows, actions, st, ref, streams, n_steps, par, work, out):  # pragma: no cover
    """Every block of ``rows`` on the calling thread."""
    for blk in range(-(-rows.size // _BLOCK)):
        step_block(blk, rows, actions, st, ref, streams, n_steps, par, work[0],
                   out)


def _step_rows_team(rows, actions, st, ref, streams, n_steps, par, work, out):  # pragma: no cover
    """Every block of ``rows`` on numba's thread team: ``work.shape[0]`` runs of
    consecutive blocks (fewer for few blocks), each with its own slab.

    ``step_block`` is the serial build's compiled block, called (not inlined at
    numba-IR level: the parallel passes over the whole inlined block took about
    twice as long to compile, for no faster kernel), so both builds run the same
    machine code per block."""
    blocks = -(-rows.size // _BLOCK)
    parts = min(blocks, work.shape[0])  # a run of blocks and a slab of its own for each
    for t in prange(parts):
        for blk in range(t * blocks // parts, (t + 1) * blocks // parts):
            step_block(blk, rows, actions, st, ref, streams, n_steps, par,
                       work[t], out)


class StepKernel:
    """The step and reset kernels of one stream emitter and one task stage.

    ``kernel(n_rows, rows, actions, st, ref, streams, n_steps, par, work, out)``
    advances ``rows`` by one period. Small batches run on the calling thread
    (:meth:`serial`); from :data:`PARALLEL_MIN_ROWS` rows on, the blocks run
    on numba's thread team (:meth:`team`) or serially, whichever
    :class:`~wmr_gym.core.schedule.FastestOf` has measured to be faster lately
    (the team is, unless another process occupies a core). Both give the
    same numbers, bit for bit (``tests/test_schedule.py``).
    :meth:`reset_rows` starts episodes (see :func:`_reset_rows`), :meth:`reset_where`
    those of the rows that ended, with their draws (:mod:`wmr_gym.sim.autoreset`).
    """

    def __init__(self, emitter: StreamEmitter, stage: TaskStage) -> None:
        self.emitter = emitter
        self.stage = stage
        names = {"emit_stream": emitter.sample, "emit_stream_rows": emitter.rows,
                 "task_observe": stage.observe,
                 "task_outcome": stage.outcome, "_layout": LAYOUT_DIGEST}
        # the block divides only by nonzero numbers where a quotient is used: numpy's
        # error model, no zero tests in the loops that should vectorize (see lane_jit)
        block = borrowing_jit(rebind_globals(_step_block, **names), error_model="numpy")
        self._serial = borrowing_jit(rebind_globals(_step_rows_serial, step_block=block))
        self._team = parallel_jit(rebind_globals(_step_rows_team, step_block=block),
                                  _nrt=False, error_model="numpy")
        self.choice = FastestOf((self.team, self.serial))
        observe = borrowing_jit(rebind_globals(_observe_rows, task_observe=stage.observe,
                                               _layout=LAYOUT_DIGEST))
        self._reset = borrowing_jit(rebind_globals(_reset_rows, observe_rows=observe,
                                                   task_start=stage.start,
                                                   _layout=LAYOUT_DIGEST))
        self._reset_where = borrowing_jit(rebind_globals(
            _autoreset.reset_where, stream_start=emitter.start, reset_rows=self._reset))

    def serial(self, rows: np.ndarray, *args: object) -> None:
        """Every block on the calling thread."""
        self._serial(rows, *args)

    def team(self, rows: np.ndarray, *args: object) -> None:
        """The blocks on numba's thread team."""
        self._team(rows, *args)

    def reset_rows(self, rows: np.ndarray, *args: object) -> None:
        """Start new episodes in ``rows`` (:func:`_reset_rows`'s arguments)."""
        self._reset(rows, *args)

    def reset_where(self, done: np.ndarray, *args: object) -> int:
        """Draw for and start the rows where ``done`` in one compiled call
        (:func:`wmr_gym.sim.autoreset.reset_where`'s arguments); returns their number."""
        return self._reset_where(done, *args)

    def __call__(self, n_rows: int, rows: np.ndarray, *args: object) -> None:
        if n_rows >= PARALLEL_MIN_ROWS and threads() > 1:
            self.choice(rows, *args)
        else:
            self._serial(rows, *args)


limit_to_usable_cores()

#: The step kernels built so far, one per stream emitter and task stage.
_STEP_KERNELS: dict[tuple[StreamEmitter, TaskStage], StepKernel] = {}


def step_kernel(emitter: StreamEmitter, stage: TaskStage) -> StepKernel:
    """The step kernel whose streamed references are emitted by ``emitter`` (a
    family's :class:`~wmr_gym.references.base.StreamEmitter`; :data:`NO_STREAM` for
    tables) and whose task stage is ``stage``."""
    key = (emitter, stage)
    kernel = _STEP_KERNELS.get(key)
    if kernel is None:
        kernel = _STEP_KERNELS[key] = StepKernel(emitter, stage)
    return kernel


def work_slabs(num_rows: int) -> np.ndarray:
    """The step kernel's scratch for ``num_rows`` rows (the argument ``work``; a
    simulator owns one): a slab ``(SLAB_COLUMNS, _BLOCK)`` for each of the most
    threads numba may run, and no more than the rows have blocks (one for a
    single env)."""
    slabs = min(numba.config.NUMBA_NUM_THREADS, -(-num_rows // _BLOCK))
    return np.zeros((max(1, slabs), SLAB_COLUMNS, _BLOCK))


def kernel_table(table: np.ndarray) -> np.ndarray:
    """Reference samples ``(..., L, 7)`` (:data:`REF_COLUMNS`) from a table
    ``(..., L, 5)`` of :meth:`~wmr_gym.references.base.Reference.sample`."""
    theta = table[..., 2:3]
    return np.ascontiguousarray(np.concatenate([table, np.cos(theta), np.sin(theta)], axis=-1))
