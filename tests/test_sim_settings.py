"""The simulation's settings reject bad input with the package's exception, naming the value."""

import math

import pytest

from wholebody_cwc import InvalidInputError, WholeBodyCwcError
from wholebody_cwc.sim import ControllerGains, Push, SimulationSettings


@pytest.mark.parametrize(("field", "value"), [
    ("com_kp", -1.0), ("com_kd", math.nan), ("foot_kp", math.inf), ("w_com", -0.1),
    ("w_posture", "high"), ("w_force", 0.0), ("w_regularization", 0.0), ("torque_scale", 0.0),
    ("limit_horizon", -0.05), ("eps_abs", 0.0), ("friction_safety", 1.5),
    ("friction_safety", 0.0), ("min_normal_force", -5.0), ("contact_kd", None),
])
def test_controller_gains_reject_bad_values(field, value):
    with pytest.raises(InvalidInputError) as error:
        ControllerGains(**{field: value})
    message = str(error.value)
    assert f"ControllerGains.{field} = {value!r}" in message
    assert "expected a finite number" in message


@pytest.mark.parametrize("facets", [2, 0, 8.5, True, "8"])
def test_controller_gains_reject_a_bad_pyramid(facets):
    with pytest.raises(InvalidInputError, match="friction_facets"):
        ControllerGains(friction_facets=facets)


@pytest.mark.parametrize("cap", [0, 2.5, True, "100"])
def test_controller_gains_reject_a_bad_iteration_cap(cap):
    for name in ("max_iterations", "max_inner_iterations"):
        with pytest.raises(InvalidInputError, match=f"ControllerGains.{name} = "):
            ControllerGains(**{name: cap})


def test_good_gains_are_accepted_as_floats():
    gains = ControllerGains(com_kp=50, contact_kp=0, friction_facets=6)
    assert gains.com_kp == 50.0 and isinstance(gains.com_kp, float)
    assert gains.friction_facets == 6


@pytest.mark.parametrize(("field", "value", "expected"), [
    ("dt", 0.0, "> 0"), ("dt", -0.001, "> 0"), ("dt", math.nan, "> 0"),
    ("control_period", 0.0, "> 0"), ("record_period", -1.0, "> 0"),
    ("friction_scale", 0.0, "> 0"), ("fall_drop", 0.0, "> 0"), ("unload_time", 0.0, "> 0"),
    ("settle_time", -0.1, ">= 0"), ("swing_clearance", math.inf, ">= 0"),
    ("late_descent_speed", -0.2, ">= 0"), ("early_contact_fraction", 1.5, "<= 1"),
    ("contact_threshold", -0.02, ">= 0"), ("duration", 0.0, "> 0"),
    ("duration", math.nan, "> 0"), ("stop_slip", 0.0, "> 0"),
    ("stop_com_deviation", 0.0, "> 0"), ("stop_com_deviation", -0.1, "> 0"),
    ("stop_com_deviation", math.nan, "> 0"), ("stop_com_deviation", "far", "> 0"),
])
def test_simulation_settings_reject_bad_values(field, value, expected):
    with pytest.raises(InvalidInputError) as error:
        SimulationSettings(**{field: value})
    message = str(error.value)
    assert f"SimulationSettings.{field} = {value!r}" in message and expected in message


def test_simulation_settings_reject_periods_and_objects_of_the_wrong_kind():
    with pytest.raises(InvalidInputError, match="control_period.*whole multiple of dt"):
        SimulationSettings(dt=0.001, control_period=0.0015)
    with pytest.raises(InvalidInputError, match="record_period"):
        SimulationSettings(dt=0.002, control_period=0.002, record_period=0.003)
    with pytest.raises(InvalidInputError, match="gains"):
        SimulationSettings(gains={"com_kp": 40.0})
    with pytest.raises(InvalidInputError, match="pushes"):
        SimulationSettings(pushes=((1.0, (0, 20, 0)),))
    with pytest.raises(InvalidInputError, match="contact"):
        SimulationSettings(contact="elliptic")
    settings = SimulationSettings(dt=0.002, control_period=0.004, pushes=[Push(1.0, (0, 5, 0))])
    assert settings.pushes == (Push(1.0, (0, 5, 0)),)  # a list becomes a tuple
    assert settings.steps(settings.control_period, "control_period") == 2


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"time": 1.0, "impulse": (0, 20)}, "Push.impulse"),
    ({"time": 1.0, "impulse": (0, math.nan, 0)}, "Push.impulse"),
    ({"time": 1.0, "impulse": "left"}, "Push.impulse"),
    ({"time": math.nan, "impulse": (0, 20, 0)}, "Push.time"),
    ({"time": 1.0, "impulse": (0, 20, 0), "duration": 0.0}, "Push.duration"),
    ({"time": 1.0, "impulse": (0, 20, 0), "duration": -0.1}, "Push.duration"),
])
def test_push_rejects_bad_input(kwargs, match):
    with pytest.raises(InvalidInputError, match=match) as error:
        Push(**kwargs)
    assert isinstance(error.value, WholeBodyCwcError) and isinstance(error.value, ValueError)


def test_the_swing_bump_rises_late_on_a_step_and_stays_symmetric_on_level_ground():
    import numpy as np

    from wholebody_cwc.sim.simulation import _swing_bump

    class Hold:
        def __init__(self, z):
            self.position = np.array([0.0, 0.0, z])

    class Swing:
        start, duration = 1.0, 0.9

        def __init__(self, z0, z1):
            self.lift_off, self.touch_down = Hold(z0), Hold(z1)

    settings = SimulationSettings()
    times = np.linspace(1.0, 1.9, 1801)
    for swing, height, peak in ((Swing(0.0, 0.0), 0.02, 0.5),
                                (Swing(0.15, 0.075), 0.02 + 0.4 * 0.075, 0.65)):
        values = np.array([_swing_bump(swing, t, settings) for t in times])
        np.testing.assert_allclose(values[[0, -1], :2], 0.0, atol=1e-9)  # height, rate
        assert values[:, 0].max() == pytest.approx(height, rel=1e-6)
        assert (times[values[:, 0].argmax()] - 1.0) / 0.9 == pytest.approx(peak, abs=1e-3)
        # the rate and acceleration are the height's derivatives
        np.testing.assert_allclose(np.gradient(values[:, 0], times)[2:-2], values[2:-2, 1],
                                   atol=2e-3)
        np.testing.assert_allclose(np.gradient(values[:, 1], times)[5:-5], values[5:-5, 2],
                                   atol=2e-2 * np.abs(values[:, 2]).max())
