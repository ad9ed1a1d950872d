"""The trajectory-tracking task: follow a reference ``(x_d, y_d, theta_d, v_d, omega_d)``.

Its config (:mod:`~wmr_gym.tasks.tracking.config`), observation layout, reward,
kernel stage and simulator; the envs are :mod:`wmr_gym.envs.env` and
:mod:`wmr_gym.envs.vector_env` (``wmr_gym/UnicycleTracking-v0``).
"""

from wmr_gym.tasks.tracking.simulator import TrackingSimulator
from wmr_gym.tasks.tracking.stage import TRACKING, TRACKING_STAGE

__all__ = ["TRACKING", "TRACKING_STAGE", "TrackingSimulator"]
