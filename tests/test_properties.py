"""Property tests: random configurations and actions stay finite and in the space."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from wmr_gym import FAMILIES, UnicycleTrackingEnv

conditions = st.fixed_dictionaries({
    "wheel_limits": st.booleans(),
    "accel_limits": st.booleans(),
    "lag_tau": st.floats(0, 0.5),
    "delay_steps": st.integers(0, 4),
    "slip_v": st.floats(0, 0.5),
    "slip_omega": st.floats(0, 0.5),
    "process_noise_v": st.floats(0, 0.3),
    "process_noise_omega": st.floats(0, 0.5),
    "loc_noise_xy": st.floats(0, 0.2),
    "loc_noise_theta": st.floats(0, 0.2),
    "substeps": st.integers(1, 4),
})


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cond=conditions,
    family=st.sampled_from(sorted(set(FAMILIES))),
    dt=st.sampled_from([0.01, 0.05, 0.1]),
    mode=st.sampled_from(["absolute", "residual"]),
    init=st.sampled_from(["none", "small", "large"]),
    preview=st.integers(0, 3),
    prev=st.booleans(),
    seed=st.integers(0, 2**31 - 1),
    actions=st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=60),
)
def test_observations_finite_and_inside_the_space(cond, family, dt, mode, init, preview, prev,
                                                  seed, actions):
    env = UnicycleTrackingEnv(trajectory=family, conditions=cond, dt=dt, action_mode=mode,
                              initial_error=init, warn_infeasible=False,
                              observation={"preview_steps": preview, "previous_action": prev})
    obs, _ = env.reset(seed=seed)
    assert env.observation_space.contains(obs)
    for a in actions:
        obs, r, term, trunc, info = env.step(np.array(a, np.float32))
        assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
        assert 0.0 <= r <= 1.0
        assert np.all(np.isfinite(info["pose"]))
        if term or trunc:
            obs, _ = env.reset()
