"""The LiPo pack: voltage curve, loaded voltage, charge and energy counting, an empty pack."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_model import battery as bat
from vehicle_model.battery import BatteryParams
from vehicle_model.boat import AMPS, CHARGE_AH, ENERGY_WH, SOC, THRUST_LEFT, VOLTS, Boat


def test_open_circuit_voltage_of_a_4s_pack():
    assert bat.open_circuit_voltage(4.0, 1.0) == pytest.approx(16.8)
    assert bat.open_circuit_voltage(4.0, 0.0) == pytest.approx(13.08)
    assert bat.open_circuit_voltage(4.0, 0.55) == pytest.approx(4 * 0.5 * (3.84 + 3.87))
    curve = [bat.open_circuit_voltage(4.0, s) for s in np.linspace(0, 1, 101)]
    assert np.all(np.diff(curve) > 0)
    assert bat.open_circuit_voltage(4.0, 1.5) == bat.open_circuit_voltage(4.0, 1.0)


def test_terminal_voltage_satisfies_ohms_law_and_the_power_draw():
    ocv, resistance = 16.0, 0.02
    for power in (0.0, 50.0, 400.0, 1500.0):
        v = bat.terminal_voltage(ocv, power, resistance)
        current = power / v
        assert v == pytest.approx(ocv - current * resistance)
    assert bat.terminal_voltage(ocv, 1e6, resistance) == pytest.approx(ocv / 2)


def test_charge_and_energy_are_the_integrals_of_current_and_power():
    boat = Boat(dt_s=0.01)
    charge = energy = 0.0
    for _ in range(500):
        boat.step(0.5, 0.3)
        charge += boat.state[AMPS] * 0.01 / 3600
        energy += boat.state[AMPS] * boat.state[VOLTS] * 0.01 / 3600
    assert boat.state[CHARGE_AH] == pytest.approx(charge, rel=1e-12)
    assert boat.state[ENERGY_WH] == pytest.approx(energy, rel=1e-12)
    assert boat.state[SOC] == pytest.approx(1.0 - charge / 18.0, rel=1e-12)
    assert boat.state[AMPS] > 20.0 / 16.8  # thrusters draw on top of the hotel load


def test_an_empty_pack_stops_the_thrusters():
    boat = Boat(battery=BatteryParams(initial_soc=0.0))
    boat.step(1.0, 1.0, n_steps=200)
    assert boat.state[THRUST_LEFT] == 0.0 and boat.ground_velocity_mps == (0.0, 0.0)
    assert boat.state[AMPS] == 0.0 and boat.state[SOC] == 0.0


def test_voltage_sags_under_load_and_with_discharge():
    fresh, half = Boat(), Boat(battery=BatteryParams(initial_soc=0.5))
    idle = fresh.state[VOLTS]
    fresh.step(1.0, 1.0, n_steps=100)
    half.step(1.0, 1.0, n_steps=100)
    assert fresh.state[VOLTS] < idle - 0.5
    assert half.state[VOLTS] < fresh.state[VOLTS] - 1.0
