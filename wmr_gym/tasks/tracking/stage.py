"""The trajectory-tracking task's stage of the step kernel: what it computes from the
pose after the robot has moved (:class:`~wmr_gym.sim.kernel.TaskStage`).

``observe`` writes the measured tracking error, the feedforward and the preview
into the observation; ``outcome`` the reward (:mod:`wmr_gym.tasks.tracking.reward`),
its terms, and the episode's end (track lost or reference over); ``start`` has nothing
to do beyond the kernel's reset.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_gym.core.jit import borrowing_jit
from wmr_gym.robot.kinematics import tracking_error_cs_scalar
from wmr_gym.sim.kernel import TaskStage, measure, observe_error
from wmr_gym.sim.state import O, P, S, TaskSpec
from wmr_gym.tasks.tracking.reward import REWARD_TERMS, reward_scalar

__all__ = ["TRACKING", "TRACKING_STAGE", "TRACKING_PARAMS", "observe", "outcome", "start"]

#: The kernel parameters that only this stage (and the reset's random start) reads.
TRACKING_PARAMS = ("max_position_error", "reward_scale", "reward_heading", "reward_effort",
                   "reward_smooth", "reward_smooth_gain", "obs_feedforward", "obs_preview",
                   "v_d_bound", "omega_d_bound", "preview_bound", "start_position_min",
                   "start_position_max", "start_heading_max")

#: The trajectory-tracking task: its reward terms and parameters.
TRACKING = TaskSpec("tracking", REWARD_TERMS, TRACKING_PARAMS)


@borrowing_jit(inline="always")
def observe(i, k, c, s, st, ref, r, par, out):
    """The tracking task's observation of row ``i`` at step ``k`` (see
    :func:`measure`); returns ``cos e3`` (true)."""
    cos_e3, m1, m2, m3, mx, my, mth, mc, ms = measure(i, k, c, s, st, ref, r, par, out)
    last, mask = int(par[P.ref_last]), int(par[P.ref_mask])
    kk = np.uint64(min(k, last) & mask)
    obs = out[O.obs]
    observe_error(obs, i, par, m1, m2, m3)
    col = int(par[P.obs_feedforward])
    obs[i, col] = min(par[P.v_d_bound], max(-par[P.v_d_bound], ref[r, kk, 3]))
    obs[i, col + 1] = min(par[P.omega_d_bound], max(-par[P.omega_d_bound], ref[r, kk, 4]))
    col = int(par[P.obs_preview])
    pb = par[P.preview_bound]
    stride = int(par[P.preview_stride])
    for j in range(1, int(par[P.preview_steps]) + 1):
        idx = np.uint64(min(k + j * stride, last) & mask)
        p1, p2, p3 = tracking_error_cs_scalar(mx, my, mc, ms, mth, ref[r, idx, 0],
                                              ref[r, idx, 1], ref[r, idx, 2])
        obs[i, col], obs[i, col + 1] = min(pb, max(-pb, p1)), min(pb, max(-pb, p2))
        obs[i, col + 2] = p3
        col += 3
    return cos_e3


@borrowing_jit(inline="always")
def outcome(i, k, v, w, vd, wd, cos_e3, n_steps, st, par, out):
    """The tracking task's reward, terms and episode end of row ``i`` after step
    ``k``: ``(v, w)`` is the applied command, ``(vd, wd)`` the feedforward."""
    e1, e2 = out[O.error][i, 0], out[O.error][i, 1]
    vmax, wmax = par[P.v_max], par[P.omega_max]
    prev_cmd, terms = st[S.prev_cmd], out[O.terms]
    rw, t1, t2, t3, t4 = reward_scalar(
        e1, e2, cos_e3, (v - vd) / vmax, (w - wd) / wmax, (v - prev_cmd[i, 0]) / vmax,
        (w - prev_cmd[i, 1]) / wmax, par[P.reward_scale], par[P.reward_heading],
        par[P.reward_effort], par[P.reward_smooth], par[P.reward_smooth_gain])
    out[O.reward][i] = rw
    terms[0, i], terms[1, i], terms[2, i], terms[3, i] = t1, t2, t3, t4
    lost = math.sqrt(e1 * e1 + e2 * e2) > par[P.max_position_error]
    out[O.terminated][i] = lost
    out[O.truncated][i] = (not lost) and k >= n_steps
    out[O.success][i] = False


@borrowing_jit(inline="always")
def start(i, st, ref, r, par, out):  # pragma: no cover - compiled
    """The tracking task has nothing to start beyond :func:`_reset_rows`."""


#: The trajectory-tracking task's stage.
TRACKING_STAGE = TaskStage(observe, outcome, start)
