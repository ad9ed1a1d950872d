import warnings

import numpy as np
import pytest

import wmr_gym  # noqa: F401  (registers the env)
from wmr_gym.references.base import Reference, ReferenceDistribution


def _expected_seconds(item):
    """What a test is expected to take: ``@pytest.mark.slow(seconds=S)``, 5 s for
    another slow test, 0 for the rest."""
    slow = item.get_closest_marker("slow")
    return 0.0 if slow is None else float(slow.kwargs.get("seconds", 5.0))


def pytest_collection_modifyitems(config, items):
    """The longest tests first (a stable sort: files keep their order otherwise):
    with two xdist workers the longest start at once, and the short ones fill in
    around them, instead of a long one starting last."""
    items.sort(key=_expected_seconds, reverse=True)


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


class _BatchedCircle(Reference):
    """Circles of radii ``(B,)`` [m] at 0.3 m/s, in closed form."""

    def __init__(self, radius, duration):
        super().__init__(duration)
        self.radius = np.asarray(radius, dtype=float)

    def _param_batch_shape(self):
        return self.radius.shape

    def local_flat_outputs(self, t):
        r = self.radius[..., None]
        ph = 0.3 / r * t
        p = np.stack([r * np.sin(ph), r * (1 - np.cos(ph))], -1)
        dp = np.stack([0.3 * np.cos(ph), 0.3 * np.sin(ph)], -1)
        return p, dp, np.stack([-0.09 / r * np.sin(ph), 0.09 / r * np.cos(ph)], -1)


class CircleTables(ReferenceDistribution):
    """A user's distribution that is not streamed: a circle of radius 1 + 2u [m]
    per episode (tabulated at each reset)."""

    n_uniforms = 1

    def __init__(self, duration=6.0):
        self.duration = duration

    def from_uniforms(self, u):
        return _BatchedCircle(1.0 + 2.0 * np.asarray(u)[:, 0], self.duration)


@pytest.fixture
def circle_tables():
    """:class:`CircleTables` (a distribution that is tabulated, not streamed)."""
    return CircleTables
