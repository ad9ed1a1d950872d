import warnings

import pytest

import wmr_gym  # noqa: F401  (registers the env)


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
