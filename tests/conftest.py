import warnings

import pytest

import wmr_gym  # noqa: F401  (registers the env)


@pytest.fixture
def no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield
