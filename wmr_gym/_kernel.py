"""The fused, batched simulation step shared by the single and the vector env.

It composes the scalar functions of :mod:`wmr_gym.kinematics`,
:mod:`wmr_gym.actions`, :mod:`wmr_gym.reward` and :mod:`wmr_gym.noise` into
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
(:mod:`wmr_gym.random_reference`), a ring of ``ref_mask + 1`` samples per row.
A step runs over blocks of ``_BLOCK`` rows; in each block it first emits, in a
loop of its own, the sample that the observation's preview reaches after the
step (``k + 1 + horizon``), and then runs the physics in a second loop. The
ring holds at least ``horizon + 2`` samples, so the sample ``k`` of the
feedforward is still there. Sample ``n`` lies at ``ref[r, n & ref_mask]``
(``ref_mask = -1`` for tables); ``ref_last`` is the last sample of the
reference. Two short loops run faster than one long one here: the processor
overlaps more rows of each.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from wmr_gym._jit import batched, borrowing_jit
from wmr_gym._trig import sinc_cos_scalar
from wmr_gym.actions import action_to_command_scalar, command_to_action_scalar
from wmr_gym.kinematics import (
    saturation_factor_scalar,
    tracking_error_cs_scalar,
    unicycle_step_cs_scalar,
    wrap_angle_scalar,
)
from wmr_gym.noise import normal_scalar
from wmr_gym.random_reference import emit_sample
from wmr_gym.reference import TABLE_COLUMNS
from wmr_gym.reward import reward_scalar

__all__ = ["PARAMS", "N_PARAMS", "REF_COLUMNS", "step_rows", "observe_rows", "reset_rows",
           "kernel_table"]

#: Columns of the kernel's reference samples: the table's, then the cosine and
#: sine of ``theta_d`` (the reward's ``cos e3`` is a dot product with them).
REF_COLUMNS = (*TABLE_COLUMNS, "cos_theta_d", "sin_theta_d")

#: Index of each scalar in the kernel's parameter vector.
PARAMS = {
    name: i
    for i, name in enumerate(
        (
            "dt", "substeps", "lag_alpha", "dv_max", "dw_max", "rim_speed_max", "track_width",
            "v_max", "omega_max", "residual", "residual_scale", "noise_v", "noise_omega",
            "noise_xy", "noise_theta", "max_position_error", "reward_scale", "reward_heading",
            "reward_effort", "reward_smooth", "preview_steps", "preview_stride",
            "previous_action", "error_bound", "v_d_bound", "omega_d_bound", "preview_bound",
            "start_position_min", "start_position_max", "start_heading_max", "slip_v",
            "slip_omega", "ref_last", "ref_mask",
        )
    )
}
N_PARAMS = len(PARAMS)

_DT, _SUB, _ALPHA, _DV, _DW, _RIM, _TRACK, _VMAX, _WMAX, _RES, _RSCALE = range(11)
_NV, _NW, _NXY, _NTH, _MAXERR, _RWS, _RWH, _RWE, _RWS2, _PREV, _STRIDE = range(11, 22)
_PACT, _EBOUND, _VDB, _WDB, _PVB = 22, 23, 24, 25, 26
_PMIN, _PMAX, _HMAX, _SLIPV, _SLIPW, _LAST, _MASK = range(27, 34)

#: Rows per block of the step kernel: its streams and physics stay in cache in between.
_BLOCK = 256


@borrowing_jit(inline="always")  # numba-IR inlined into the row loops
def _observe(i, k, c, s, pose, keys, ref, r, par, meas, obs, error, ref_now, pose_now, time):
    """Measured pose, true error and observation of row ``i`` at step ``k``;
    ``(c, s)`` are the cosine and sine of the true heading. Returns the next
    free column of ``obs[i]`` and ``cos e3`` (true). ``pose_now`` and ``time``
    get the pose and ``k dt`` [s] for the info."""
    last = int(par[_LAST])
    mask = int(par[_MASK])
    kk = min(k, last) & mask
    xd, yd, thd = ref[r, kk, 0], ref[r, kk, 1], ref[r, kk, 2]
    for col in range(5):
        ref_now[i, col] = ref[r, kk, col]
    x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
    pose_now[i, 0], pose_now[i, 1], pose_now[i, 2] = x, y, th
    time[i] = k * par[_DT]
    e1, e2, e3 = tracking_error_cs_scalar(x, y, c, s, th, xd, yd, thd)
    cos_e3 = c * ref[r, kk, 5] + s * ref[r, kk, 6]  # cos(theta_d - theta)
    error[i, 0], error[i, 1], error[i, 2] = e1, e2, e3
    mx, my, mth, mc, ms = x, y, th, c, s
    if par[_NXY] > 0.0:
        mx += par[_NXY] * normal_scalar(keys[i], k, 2)
        my += par[_NXY] * normal_scalar(keys[i], k, 3)
    if par[_NTH] > 0.0:
        turn = par[_NTH] * normal_scalar(keys[i], k, 4)
        sinc, ct = sinc_cos_scalar(turn)
        st = turn * sinc
        mth += turn
        mc, ms = c * ct - s * st, s * ct + c * st
    meas[i, 0], meas[i, 1], meas[i, 2] = mx, my, mth
    if par[_NXY] > 0.0 or par[_NTH] > 0.0:
        m1, m2, m3 = tracking_error_cs_scalar(mx, my, mc, ms, mth, xd, yd, thd)
    else:
        m1, m2, m3 = e1, e2, e3
    bound = par[_EBOUND]
    obs[i, 0] = min(bound, max(-bound, m1))
    obs[i, 1] = min(bound, max(-bound, m2))
    obs[i, 2] = m3
    obs[i, 3] = min(par[_VDB], max(-par[_VDB], ref[r, kk, 3]))
    obs[i, 4] = min(par[_WDB], max(-par[_WDB], ref[r, kk, 4]))
    col = 5
    stride = int(par[_STRIDE])
    for j in range(1, int(par[_PREV]) + 1):
        idx = min(k + j * stride, last) & mask
        p1, p2, p3 = tracking_error_cs_scalar(mx, my, mc, ms, mth, ref[r, idx, 0],
                                              ref[r, idx, 1], ref[r, idx, 2])
        pb = par[_PVB]
        obs[i, col], obs[i, col + 1] = min(pb, max(-pb, p1)), min(pb, max(-pb, p2))
        obs[i, col + 2] = p3
        col += 3
    return col, cos_e3


@borrowing_jit
def observe_rows(rows, k, pose, heading, keys, prev_act, ref, par, meas, obs, error, ref_now,
                 pose_now, time):
    """Fill observation, measured pose and true error for the given rows."""
    shared = ref.shape[0] == 1
    for n in range(rows.size):
        i = rows[n]
        col, _ = _observe(i, k[i], heading[i, 0], heading[i, 1], pose, keys, ref,
                          0 if shared else i, par, meas, obs, error, ref_now, pose_now, time)
        if par[_PACT] > 0.0:
            obs[i, col], obs[i, col + 1] = prev_act[i, 0], prev_act[i, 1]


@borrowing_jit
def reset_rows(rows, u, poses, given, pose, heading, vel, delay, k, slip, keys, prev_cmd,
               prev_act, ref, par, meas, obs, reward, terminated, truncated, command, executed,
               error, terms, ref_now, pose_now, time):
    """Start new episodes in ``rows`` from the uniforms ``u`` ``(m, >= 6)``.

    ``u[:, 0:3]``: initial offset radius, direction and heading; ``u[:, 3:5]``:
    slip on v and omega; ``u[:, 5]``: the 53-bit noise key. With ``given``
    the start poses are ``poses`` ``(m, 3)`` instead of the random offset.
    The velocity loop, the delay line and the previous command start at the
    saturated feedforward, the previous action at its normalized value.
    """
    shared = ref.shape[0] == 1
    depth = delay.shape[1]
    for n in range(rows.size):
        i = rows[n]
        r = 0 if shared else i
        keys[i] = np.uint64(u[n, 5] * 2.0**53)
        if given:
            x, y, th = poses[n, 0], poses[n, 1], poses[n, 2]
        else:
            radius = par[_PMIN] + (par[_PMAX] - par[_PMIN]) * u[n, 0]
            angle = 2.0 * math.pi * u[n, 1]
            x = ref[r, 0, 0] + radius * math.cos(angle)
            y = ref[r, 0, 1] + radius * math.sin(angle)
            th = wrap_angle_scalar(ref[r, 0, 2] + par[_HMAX] * (2.0 * u[n, 2] - 1.0))
        pose[i, 0], pose[i, 1], pose[i, 2] = x, y, th
        heading[i, 0], heading[i, 1] = math.cos(th), math.sin(th)
        slip[i, 0] = 1.0 + par[_SLIPV] * (2.0 * u[n, 3] - 1.0)
        slip[i, 1] = 1.0 + par[_SLIPW] * (2.0 * u[n, 4] - 1.0)
        vd, wd = ref[r, 0, 3], ref[r, 0, 4]
        f = saturation_factor_scalar(vd, wd, par[_VMAX], par[_WMAX], par[_RIM], par[_TRACK])
        v0, w0 = f * vd, f * wd
        vel[i, 0], vel[i, 1] = v0, w0
        for j in range(depth):
            delay[i, j, 0], delay[i, j, 1] = v0, w0
        prev_cmd[i, 0], prev_cmd[i, 1] = v0, w0
        command[i, 0], command[i, 1] = v0, w0
        executed[i, 0], executed[i, 1] = v0, w0
        a_v, a_w = command_to_action_scalar(v0, w0, vd, wd, par[_VMAX], par[_WMAX],
                                            par[_RES] > 0.0, par[_RSCALE])
        prev_act[i, 0], prev_act[i, 1] = np.float32(a_v), np.float32(a_w)
        k[i] = 0
        reward[i] = 0.0
        terminated[i] = False
        truncated[i] = False
        for j in range(terms.shape[0]):
            terms[j, i] = 0.0
    observe_rows(rows, k, pose, heading, keys, prev_act, ref, par, meas, obs, error, ref_now,
                 pose_now, time)


@batched.borrowing
def _step_rows(rows, actions, pose, heading, vel, delay, k, slip, keys, prev_cmd, prev_act, ref,
               streams, n_steps, par, meas, obs, reward, terminated, truncated, command,
               executed, error, terms, ref_now, pose_now, time):
    """Advance the given rows by one control period (see the module docstring);
    ``streams`` holds the rows' reference streams when ``ref`` is a ring."""
    shared = ref.shape[0] == 1
    depth = delay.shape[1]
    n_sub = int(par[_SUB])
    h = par[_DT] / n_sub
    vmax, wmax = par[_VMAX], par[_WMAX]
    last = int(par[_LAST])
    mask = int(par[_MASK])
    horizon = int(par[_PREV]) * int(par[_STRIDE])
    n_blocks = (rows.size + _BLOCK - 1) // _BLOCK
    for blk in prange(n_blocks):  # one parallel region; two short loops per block
        lo = blk * _BLOCK
        hi = min(rows.size, lo + _BLOCK)
        if mask >= 0:  # first the samples that the preview reaches after this step
            for n in range(lo, hi):
                i = rows[n]
                ahead = k[i] + 1 + horizon
                if ahead <= last:
                    emit_sample(streams, i, ahead * par[_DT], ref, i, ahead & mask, False)
        for n in range(lo, hi):
            i = rows[n]
            r = 0 if shared else i
            kk = min(k[i], last) & mask
            vd, wd = ref[r, kk, 3], ref[r, kk, 4]
            a_v = float(actions[i, 0])
            a_w = float(actions[i, 1])
            v, w = action_to_command_scalar(a_v, a_w, vd, wd, vmax, wmax, par[_RES] > 0.0,
                                            par[_RSCALE])
            f = saturation_factor_scalar(v, w, vmax, wmax, par[_RIM], par[_TRACK])
            v *= f
            w *= f
            command[i, 0], command[i, 1] = v, w
            if depth > 0:  # a shift register, oldest first (no modulo on the hot path)
                uv, uw = delay[i, 0, 0], delay[i, 0, 1]
                for j in range(depth - 1):
                    delay[i, j, 0], delay[i, j, 1] = delay[i, j + 1, 0], delay[i, j + 1, 1]
                delay[i, depth - 1, 0], delay[i, depth - 1, 1] = v, w
            else:
                uv, uw = v, w
            nv = 0.0
            nw = 0.0
            if par[_NV] > 0.0 or par[_NW] > 0.0:
                nv = par[_NV] * normal_scalar(keys[i], k[i], 0)
                nw = par[_NW] * normal_scalar(keys[i], k[i], 1)
            ev = 0.0
            ew = 0.0
            x, y, th = pose[i, 0], pose[i, 1], pose[i, 2]
            c, s = heading[i, 0], heading[i, 1]
            lv, lw = vel[i, 0], vel[i, 1]
            for _ in range(n_sub):
                lv += min(par[_DV], max(-par[_DV], par[_ALPHA] * (uv - lv)))
                lw += min(par[_DW], max(-par[_DW], par[_ALPHA] * (uw - lw)))
                ev = lv * slip[i, 0] + nv
                ew = lw * slip[i, 1] + nw
                x, y, c, s = unicycle_step_cs_scalar(x, y, c, s, ev, ew, h)
                th += ew * h
            vel[i, 0], vel[i, 1] = lv, lw
            norm = 1.5 - 0.5 * (c * c + s * s)  # one Newton step back to |(c, s)| = 1
            c *= norm
            s *= norm
            heading[i, 0], heading[i, 1] = c, s
            executed[i, 0], executed[i, 1] = ev, ew
            pose[i, 0], pose[i, 1], pose[i, 2] = x, y, th
            k[i] += 1
            col, cos_e3 = _observe(i, k[i], c, s, pose, keys, ref, r, par, meas, obs, error,
                                   ref_now, pose_now, time)
            a_v = min(1.0, max(-1.0, a_v))
            a_w = min(1.0, max(-1.0, a_w))
            if par[_PACT] > 0.0:
                obs[i, col], obs[i, col + 1] = a_v, a_w
            e1, e2 = error[i, 0], error[i, 1]
            rw, t1, t2, t3, t4 = reward_scalar(
                e1, e2, cos_e3, (v - vd) / vmax, (w - wd) / wmax, (v - prev_cmd[i, 0]) / vmax,
                (w - prev_cmd[i, 1]) / wmax, par[_RWS], par[_RWH], par[_RWE], par[_RWS2])
            reward[i] = rw
            terms[0, i], terms[1, i], terms[2, i], terms[3, i] = t1, t2, t3, t4
            prev_cmd[i, 0], prev_cmd[i, 1] = v, w
            prev_act[i, 0], prev_act[i, 1] = a_v, a_w
            lost = math.sqrt(e1 * e1 + e2 * e2) > par[_MAXERR]
            terminated[i] = lost
            truncated[i] = (not lost) and k[i] >= n_steps


def kernel_table(table: np.ndarray) -> np.ndarray:
    """Reference samples ``(..., L, 7)`` (:data:`REF_COLUMNS`) from a table
    ``(..., L, 5)`` of :meth:`~wmr_gym.reference.Reference.sample`."""
    theta = table[..., 2:3]
    return np.ascontiguousarray(np.concatenate([table, np.cos(theta), np.sin(theta)], axis=-1))


def step_rows(rows, *args):
    """Run the kernel on ``rows``, multi-threaded when there are many."""
    return _step_rows(rows.size, rows, *args)


def new_params() -> np.ndarray:
    """A zeroed parameter vector of the kernel."""
    return np.zeros(N_PARAMS)
