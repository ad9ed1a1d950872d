"""Flatness, continuity, reverse driving, stops and user references."""

import numpy as np
import pytest

from wmr_gym import FAMILIES, check_feasibility, make_reference
from wmr_gym.references.analytic import (
    CircleReference,
    LineReference,
    LissajousReference,
    RandomSmoothFamily,
    SinusoidReference,
    SpiralReference,
    SquareReference,
    StopAndGoReference,
)
from wmr_gym.references.base import flatness
from wmr_gym.references.splines import SplineReference
from wmr_gym.robot.kinematics import unicycle_step
from wmr_gym.robot.profiles import PIONEER_3DX, TURTLEBOT3_BURGER


def integrate_feedforward(tab, dt):
    pose = tab[0, :3].copy()
    out = [pose]
    for k in range(tab.shape[0] - 1):
        # midpoint inputs over the period: second-order accurate in dt
        v = 0.5 * (tab[k, 3] + tab[k + 1, 3])
        w = 0.5 * (tab[k, 4] + tab[k + 1, 4])
        pose = unicycle_step(pose, v, w, dt)
        out.append(pose)
    return np.array(out)


@pytest.mark.parametrize("family", sorted(set(FAMILIES) - {"random", "square"}))
def test_flatness_reproduces_the_path(family):
    ref = make_reference(family, PIONEER_3DX)
    dt = 0.002
    tab = ref.sample(ref.time_grid(dt))
    path = integrate_feedforward(tab, dt)
    err = np.linalg.norm(path[:, :2] - tab[:, :2], axis=1).max()
    assert err < 2e-3, f"{family}: open-loop integration drifts {err:.2e} m"
    assert np.abs(np.diff(tab[:, 2])).max() < 0.1  # theta_d continuous


def test_flatness_random_family_and_reverse():
    fam = RandomSmoothFamily(reverse_prob=0.5)
    ref = fam.draw([np.random.default_rng(s) for s in range(6)])
    dt = 0.002
    tab = ref.sample(ref.time_grid(dt))
    assert tab.shape[0] == 6
    assert np.any(tab[:, :, 3] < 0) and np.any(tab[:, :, 3] > 0)
    for row in tab:
        path = integrate_feedforward(row, dt)
        assert np.linalg.norm(path[:, :2] - row[:, :2], axis=1).max() < 2e-3


def test_square_corners_are_heading_steps():
    ref = SquareReference(side=2.0, speed=0.5)
    tab = ref.sample(ref.time_grid(0.05))
    steps = np.diff(tab[:, 2])
    assert np.isclose(steps.max(), np.pi / 2)
    assert np.count_nonzero(np.isclose(steps, np.pi / 2)) == 5  # 10 m of path: 5 sides of 2 m
    np.testing.assert_allclose(tab[:, 4], 0.0)


def test_closed_forms_of_circle_and_line():
    tab = CircleReference(radius=2.0, speed=0.5, direction=-1).sample([0.0, 1.0])
    np.testing.assert_allclose(tab[:, 3:], [[0.5, -0.25], [0.5, -0.25]])
    tab = LineReference(speed=0.7, start=(1, 2, np.pi / 2)).sample([2.0])
    np.testing.assert_allclose(tab[0], [1.0, 3.4, np.pi / 2, 0.7, 0.0], atol=1e-12)


def test_reverse_turns_heading_by_pi():
    fwd = SinusoidReference().sample(np.linspace(0, 5, 51))
    rev = SinusoidReference(reverse=True).sample(np.linspace(0, 5, 51))
    np.testing.assert_allclose(rev[:, 3], -fwd[:, 3])
    np.testing.assert_allclose(np.cos(rev[:, 2]), -np.cos(fwd[:, 2]), atol=1e-12)
    np.testing.assert_allclose(rev[:, 4], fwd[:, 4])


def test_theta_d_continuous_over_many_turns():
    tab = CircleReference(radius=0.5, speed=1.0, duration=30).sample(np.arange(0, 30, 0.05))
    np.testing.assert_allclose(np.diff(tab[:, 2]), 0.1, atol=1e-9)
    assert tab[-1, 2] > 50  # unwrapped, not in (-pi, pi]


def test_stop_and_go_stops_with_held_heading():
    ref = StopAndGoReference(period=5.0)
    tab = ref.sample(ref.time_grid(0.05))
    stops = np.isclose(tab[:, 3], 0.0, atol=1e-12)
    assert stops[0] and stops[100] and stops[200]
    assert np.all(np.isfinite(tab))
    assert np.abs(np.diff(tab[:, 2])).max() < 0.1
    assert not ref.persistent


def test_flatness_function_on_a_known_turn():
    theta, v, w = flatness([[1.0, 0.0], [0.0, 2.0]], [[0.0, 1.0], [-4.0, 0.0]])
    np.testing.assert_allclose(v, [1.0, 2.0])
    np.testing.assert_allclose(w, [1.0, 2.0])
    np.testing.assert_allclose(theta, [0.0, np.pi / 2])


def test_spline_through_waypoints_and_csv(tmp_path):
    wp = [(0, 0), (1, 1), (2, 0), (3, 1)]
    ref = SplineReference.from_waypoints(wp, speed=0.5)
    tab = ref.sample(ref.knots)
    np.testing.assert_allclose(tab[:, :2], wp, atol=1e-12)
    t = np.linspace(0, 8, 41)
    csv = tmp_path / "ref.csv"
    np.savetxt(csv, np.c_[t, np.cos(t / 2), np.sin(t / 2)], delimiter=",", header="t,x,y",
               comments="")
    ref = SplineReference.from_csv(csv)
    tab = ref.sample([4.0])
    np.testing.assert_allclose(tab[0, :2], [np.cos(2), np.sin(2)], atol=1e-4)
    np.testing.assert_allclose(tab[0, 3:], [0.5, 0.5], atol=1e-3)  # radius 1 at 0.5 rad/s


def test_bad_user_references(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x\n0,1\n")
    with pytest.raises(ValueError, match="need columns"):
        SplineReference.from_csv(bad)
    bad.write_text("t,x,y\n0,0,0\n1,1,1\n1,2,2\n")
    with pytest.raises(ValueError, match="increase strictly"):
        SplineReference.from_csv(bad)
    with pytest.raises(ValueError, match="coincide"):
        SplineReference.from_waypoints([(0, 0), (0, 0), (1, 1)])
    with pytest.raises(ValueError, match="radius"):
        CircleReference(radius=-1)


def test_feasibility_names_where_and_how_much():
    report = check_feasibility(CircleReference(radius=0.5, speed=0.3), TURTLEBOT3_BURGER)
    text = str(report)
    assert not report.ok and report.exceeds_limits
    assert "|v_d| reaches 0.3 m/s" in text and "36% above the limit 0.22 m/s" in text
    report = check_feasibility(StopAndGoReference(), PIONEER_3DX)
    assert report.stops and not report.exceeds_limits and "stops" in str(report)
    assert check_feasibility(CircleReference(), PIONEER_3DX).ok


@pytest.mark.parametrize("grid", [0.05 * np.arange(437), np.sort(np.random.default_rng(2).uniform(
    0, 20, 300))])
def test_fused_family_table_equals_the_reference_it_draws(grid):
    fam = RandomSmoothFamily(reverse_prob=0.5)
    u = np.random.default_rng(1).random((9, fam.n_uniforms))
    np.testing.assert_allclose(fam.table(u, grid), fam.from_uniforms(u).sample(grid),
                               rtol=0, atol=1e-12)
    # written in place into chosen rows of a larger table, the rest untouched
    big = np.full((12, grid.size, 5), 7.0)
    rows = np.array([11, 0, 5, 3, 8, 1, 10, 2, 6])
    assert fam.table(u, grid, out=big, rows=rows) is big
    np.testing.assert_array_equal(big[rows], fam.table(u, grid))
    np.testing.assert_array_equal(big[[4, 7, 9]], 7.0)
    with pytest.raises(ValueError, match="rows"):
        fam.table(u, grid, out=big, rows=rows[:3])


def test_user_distribution_is_tabulated_at_each_reset(circle_tables):
    from wmr_gym import UnicycleTrackingEnv

    Circles = circle_tables  # noqa: N806 - a class
    env = UnicycleTrackingEnv(trajectory=Circles(), conditions="ideal")
    sim = env.sim
    assert not sim.streamed
    drawn = []
    for seed in (0, 1):
        env.reset(seed=seed)
        drawn.append(float(sim.ref_u[0, 0]))
        table = Circles().from_uniforms(sim.ref_u[:1]).sample(sim._grid)[0]
        for _ in range(50):
            *_, info = env.step(np.zeros(2, np.float32))
            k = int(sim.k[0])
            np.testing.assert_array_equal(info["reference_pose"], table[k, :3])
        np.testing.assert_allclose(sim.ref_table[0, :, 5], np.cos(table[:, 2]), atol=1e-15)
        np.testing.assert_array_equal(sim.reference_path(0), table[: sim.n_steps + 1, :2])
    assert drawn[0] != drawn[1]  # a new reference per episode


def test_feasibility_and_make_reference_take_the_names_the_env_takes():
    from wmr_gym import check_feasibility, make_reference

    assert check_feasibility("figure_eight", "pioneer3dx").ok
    slow_robot = check_feasibility("figure_eight", "turtlebot3_burger",
                                   trajectory_kwargs={"speed": 0.5})
    assert not slow_robot.ok and "|v_d|" in str(slow_robot)
    assert type(make_reference("circle", "turtlebot3_burger")).__name__ == "CircleReference"
    with pytest.raises(ValueError, match="per episode"):
        check_feasibility("random", "pioneer3dx")
    with pytest.raises(ValueError, match="robot"):
        check_feasibility("circle", "r2d2")


def test_held_out_families_follow_their_closed_forms():
    spiral = SpiralReference(speed=0.5, radius=0.6, growth=0.06, duration=20.0)
    t = spiral.time_grid(0.05)
    _, dp, _ = spiral.flat_outputs(t)
    np.testing.assert_allclose(np.linalg.norm(dp, axis=-1), 0.5, rtol=1e-12)
    # constant speed, curvature k / (speed r) with r = radius + growth t
    tab = spiral.sample(t)
    np.testing.assert_allclose(tab[:, 3], 0.5, rtol=1e-12)
    curvature = tab[:, 4] / tab[:, 3]
    np.testing.assert_allclose(curvature, np.sqrt(0.25 - 0.06 ** 2) / (0.5 * (0.6 + 0.06 * t)),
                               rtol=1e-9)
    liss = LissajousReference(size=2.0, speed=0.5, duration=200.0)
    w = 0.5 / (2.0 * np.sqrt(6.5))
    period = np.linspace(0.0, 2 * np.pi / w, 20001)
    speed = liss.sample(period)[:, 3]
    assert np.sqrt(np.mean(speed ** 2)) == pytest.approx(0.5, rel=1e-3)
    assert 0.17 < speed.min() < 0.19 and speed.max() == pytest.approx(0.5 * np.sqrt(2), rel=1e-3)
    with pytest.raises(ValueError, match="growth"):
        SpiralReference(speed=0.05, growth=0.06)
