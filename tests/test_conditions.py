"""The conditions presets: which of them disturb the nominal unicycle."""

import dataclasses

import pytest

from wmr_gym.robot.conditions import CONDITIONS, DISTURBANCES, Conditions


def test_the_ideal_preset_and_pure_limits_are_undisturbed():
    assert not CONDITIONS["ideal"].disturbed
    assert not Conditions(wheel_limits=True, accel_limits=True, substeps=4).disturbed
    assert CONDITIONS["realistic"].disturbed and CONDITIONS["harsh"].disturbed


@pytest.mark.parametrize("field", DISTURBANCES)
def test_each_disturbance_alone_disturbs(field):
    value = 1 if field == "delay_steps" else 0.01
    assert Conditions(**{field: value}).disturbed


def test_every_field_is_a_limit_a_setting_or_a_disturbance():
    fields = {f.name for f in dataclasses.fields(Conditions)}
    assert fields - set(DISTURBANCES) == {"wheel_limits", "accel_limits", "substeps"}


def test_the_gains_preset_is_the_preset_named_or_equalled_else_realistic():
    from wmr_gym.robot.conditions import gains_preset

    for name, preset in CONDITIONS.items():
        assert gains_preset(name) == name
        assert gains_preset(dataclasses.replace(preset)) == name  # equal, not the same object
    assert gains_preset(dataclasses.replace(CONDITIONS["harsh"], delay_steps=2)) == "realistic"
    assert gains_preset({"delay_steps": 2}) == "realistic"
    assert gains_preset("wet") == "realistic"
    assert gains_preset(None) == "realistic"
