import os
import re
import warnings
from pathlib import Path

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


#: Set to a file name, the bad-input tests (``tests/test_inputs_*.py``) write
#: the table of every input they tried and the message it got there (Markdown).
INPUTS_TABLE = os.environ.get("WMR_GYM_INPUTS_TABLE")
_TRIED: list[tuple[str, str, str]] = []


class Refusal:
    """``refusal(surface, given, call, match)``: ``call()`` raises ``ValueError``
    (or the ``exception`` given) whose one-line message matches ``match``;
    returns the message and records the row for :data:`INPUTS_TABLE`."""

    def __init__(self, tmp_path: Path) -> None:
        self.tmp_path = tmp_path

    def __call__(self, surface, given, call, match, exception=ValueError):
        with pytest.raises(exception, match=match) as info:
            call()
        message = str(info.value)
        assert "\n" not in message.strip(), f"not one line: {message!r}"
        if given is not None:
            self.record(surface, given, message)
        return message

    def record(self, surface, given, message):
        """Record a row whose message was checked by the caller (a command's stderr)."""
        text = message.replace(str(self.tmp_path), "<tmp>").strip()
        _TRIED.append((surface, given, re.sub(r"\s+", " ", text)))


@pytest.fixture
def refusal(tmp_path):
    return Refusal(tmp_path)


def pytest_sessionfinish(session, exitstatus):
    if INPUTS_TABLE and _TRIED:
        rows = ["| surface | input | message |", "|---|---|---|"]
        by_surface = sorted(_TRIED, key=lambda row: row[0])
        rows += [f"| {s} | {g} | {m.replace('|', '/')} |" for s, g, m in by_surface]
        Path(INPUTS_TABLE).write_text("\n".join(rows) + "\n")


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
