"""Finite differences of e along a simulated motion match docs/math.md §3."""

import numpy as np

from wmr_gym.references.analytic import FigureEightReference
from wmr_gym.robot.kinematics import error_dynamics, tracking_error, unicycle_step


def test_error_derivative_matches_closed_form():
    ref = FigureEightReference(size=2.0, speed=0.6)
    h = 1e-4
    t = np.arange(0, 10, h)
    tab = ref.sample(t)
    pose = np.array([0.3, -0.4, 1.0])
    rng = np.random.default_rng(0)
    errors = []
    for k in range(0, t.size - 1, 2000):
        v, w = rng.uniform(0.2, 1.0), rng.uniform(-1, 1)
        # central difference over +-h around step k with constant (v, w)
        p_minus = unicycle_step(pose, v, w, -h)
        p_plus = unicycle_step(pose, v, w, h)
        e_minus = tracking_error(p_minus, tab[k - 1, :3] if k else tab[k, :3])
        e_plus = tracking_error(p_plus, tab[k + 1, :3])
        if k == 0:
            de = (e_plus - tracking_error(pose, tab[k, :3])) / h
            tol = 1e-3
        else:
            de = (e_plus - e_minus) / (2 * h)
            tol = 1e-6
        e = tracking_error(pose, tab[k, :3])
        expected = error_dynamics(e, v, w, tab[k, 3], tab[k, 4])
        errors.append(np.max(np.abs(de - expected)) / tol)
        pose = unicycle_step(pose, v, w, 2000 * h)
    assert max(errors) < 1.0
