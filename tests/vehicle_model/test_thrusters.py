"""The T200 model against Blue Robotics' published bollard figures, and its kernels against numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_model import thrusters as t
from vehicle_model.boat import CMD_LEFT, Boat
from vehicle_model.thrusters import ThrusterParams

KGF = t.GRAVITY_MPS2


@pytest.mark.parametrize(("volts", "forward_kgf", "reverse_kgf"),
                         [(12.0, 3.71, 2.90), (14.0, 4.52, 3.52), (16.0, 5.25, 4.07), (18.0, 6.02, 4.59)])
def test_full_thrust_matches_the_published_curve(volts, forward_kgf, reverse_kgf):
    assert t.thrust_n(1.0, volts) == pytest.approx(forward_kgf * KGF)
    assert t.thrust_n(-1.0, volts) == pytest.approx(-reverse_kgf * KGF)
    assert 1.2 < forward_kgf / reverse_kgf < 1.35  # forward about 30 % stronger


def test_deadband_around_neutral():
    for volts in (12.0, 15.0, 18.0):
        for pwm in (1480.0, 1500.0, 1520.0):
            assert t.thrust_n(t.pwm_us_to_command(pwm), volts) == 0.0
            assert t.power_w(t.pwm_us_to_command(pwm), volts) == 0.0
        assert t.thrust_n(t.pwm_us_to_command(1560.0), volts) > 0.0
        assert t.thrust_n(t.pwm_us_to_command(1440.0), volts) < 0.0


def test_thrust_grows_with_command_and_voltage():
    commands = np.linspace(-1.0, 1.0, 201)
    for volts in np.linspace(12.0, 18.0, 13):
        thrust = np.array([t.thrust_n(c, volts) for c in commands])
        assert np.all(np.diff(thrust) >= -1e-12)
    for c in (-1.0, -0.5, 0.5, 1.0):
        magnitude = [abs(t.thrust_n(c, v)) for v in np.linspace(12.0, 18.0, 13)]
        assert np.all(np.diff(magnitude) > 0)


def _reference(table: np.ndarray, command: float, volts: float) -> float:
    pwm = 1500.0 + 400.0 * min(1.0, max(-1.0, command))
    per_volt = [np.interp(pwm, t.T200_PWM_US, row) for row in table]
    return float(np.interp(min(18.0, max(12.0, volts)), t.T200_VOLTS, per_volt))


def test_bilinear_lookup_matches_numpy_interp():
    rng = np.random.default_rng(4)
    for command, volts in zip(rng.uniform(-1.2, 1.2, 300), rng.uniform(10.0, 20.0, 300), strict=True):
        assert t.thrust_n(command, volts) == pytest.approx(_reference(t.T200_THRUST_N, command, volts), abs=1e-9)
        assert t.power_w(command, volts) == pytest.approx(_reference(t.T200_POWER_W, command, volts), abs=1e-9)


def test_command_saturates():
    assert t.thrust_n(3.0, 16.0) == t.thrust_n(1.0, 16.0)
    assert t.thrust_n(-3.0, 16.0) == t.thrust_n(-1.0, 16.0)
    assert t.command_to_pwm_us(2.0) == 1900.0 and t.command_to_pwm_us(-2.0) == 1100.0


def test_pwm_conversions():
    assert t.pwm_us_to_command(1900.0) == 1.0 and t.pwm_us_to_command(1300.0) == -0.5
    assert t.command_to_pwm_us(t.pwm_us_to_command(1620.0)) == pytest.approx(1620.0)
    with pytest.raises(ValueError, match="1100..1900"):
        t.pwm_us_to_command(2000.0)


def test_first_order_lag_step_response_is_exact():
    tau, dt = 0.1, 0.01
    boat = Boat(thruster=ThrusterParams(time_constant_s=tau), dt_s=dt)
    for k in range(1, 31):
        boat.step(0.6, 0.0)
        assert boat.state[CMD_LEFT] == pytest.approx(0.6 * (1.0 - math.exp(-k * dt / tau)), rel=1e-12)
