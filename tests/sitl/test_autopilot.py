"""The autopilot's command surface: arming, modes, missions, offboard, parameters, events, stepping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl import guidance as gd
from sitl.autopilot import Ack, Autopilot, AutopilotParams, FenceCircle, Mode, Waypoint
from vehicle_model.battery import BatteryParams


def kinds(ap) -> list[str]:
    return [e.kind for e in ap.pop_events()]


def test_starts_disarmed_in_hold_and_arms():
    ap = Autopilot(start=(3.0, 4.0, 1.0))
    s = ap.status()
    assert (s.armed, s.mode, s.goal, s.goal_reached, s.time_s) == (False, Mode.HOLD, None, True, 0.0)
    assert (s.x_m, s.y_m, s.heading_rad) == (3.0, 4.0, 1.0)
    assert ap.arm() == Ack(True, "accepted", "")
    assert ap.arm().reason == "already armed"
    assert kinds(ap) == ["armed"]
    assert ap.status().armed


def test_arming_is_denied_with_a_reason():
    low = Autopilot(battery=BatteryParams(initial_soc=0.05))
    ack = low.arm()
    assert (ack.ok, ack.result) == (False, "denied") and "battery critical" in ack.reason
    assert ack.reason == low.prearm_check()  # the same check feeds SYS_STATUS's pre-arm health bit
    assert low.arm(force=True).ok
    fenced = Autopilot()
    assert fenced.prearm_check() is None
    fenced.upload_fence([FenceCircle(0.0, 0.0, 3.0)])
    reason = fenced.arm().reason
    assert "inside exclusion circle 0" in reason and reason == fenced.prearm_check()


def test_moving_modes_need_a_target_and_reposition_needs_arming():
    ap = Autopilot()
    assert "disarmed" in ap.set_mode(Mode.REPOSITION).reason
    assert "disarmed" in ap.reposition(5.0, 0.0).reason
    assert ap.set_mode(Mode.MISSION).reason == "no mission uploaded"
    assert ap.set_mode(Mode.OFFBOARD).reason == "no offboard setpoint"
    assert ap.set_mode(Mode.HOLD).ok
    ap.arm()
    assert ap.set_mode(Mode.MISSION).reason == "no mission uploaded"
    assert "no reposition target" in ap.set_mode(Mode.REPOSITION).reason
    assert ap.set_mode(Mode.OFFBOARD).reason == "no offboard setpoint"
    assert ap.set_mode("AUTO").result == "unsupported"


def test_disarmed_boat_drifts_with_the_current():
    ap = Autopilot(current_fn=lambda t, x, y: (-1.0, 0.5))
    ap.step(60.0)
    s = ap.status()
    assert s.vx_mps == pytest.approx(-1.0, abs=1e-3) and s.vy_mps == pytest.approx(0.5, abs=1e-3)
    assert s.thrust_left_n == 0.0 and s.battery_current_a > 0.0  # the hotel load still draws


def test_reposition_reaches_the_goal_then_keeps_station():
    ap = Autopilot(current_fn=lambda t, x, y: (-1.5, 0.0))
    ap.arm()
    ap.pop_events()
    assert ap.reposition(-10.0, 10.0).ok
    s = ap.status()
    assert s.mode is Mode.REPOSITION and s.goal == (-10.0, 10.0) and not s.goal_reached
    ap.step(60.0)
    s = ap.status()
    assert s.goal_reached and s.mode is Mode.REPOSITION
    assert math.hypot(s.x_m + 10.0, s.y_m - 10.0) < 0.3
    assert kinds(ap) == ["mode_changed", "goal_reached"]


def test_set_speed_changes_the_ground_speed():
    ap = Autopilot()
    ap.arm()
    ap.reposition(200.0, 0.0)
    ap.step(20.0)
    assert ap.set_speed(1.2).ok
    ap.step(20.0)
    assert ap.status().vx_mps == pytest.approx(1.2, abs=0.05)
    assert "GND_SPEED_MAX" in ap.set_speed(3.0).reason and not ap.reposition(0, 0, speed_mps=-1).ok


def test_hold_stops_the_boat_where_it_is():
    ap = Autopilot(current_fn=lambda t, x, y: (0.0, 1.5))
    ap.arm()
    ap.reposition(0.0, -50.0)
    ap.step(20.0)
    assert ap.hold().ok
    here = ap.status()
    ap.step(60.0)
    s = ap.status()
    assert s.mode is Mode.HOLD and s.goal is None and s.goal_reached
    assert math.hypot(s.x_m - here.x_m, s.y_m - here.y_m) < 1.0


def test_mission_items_with_hold_times_and_speeds():
    ap = Autopilot()
    ap.arm()
    items = [Waypoint(10.0, 0.0, hold_s=5.0), Waypoint(10.0, 10.0, acceptance_radius_m=0.5, speed_mps=1.0),
             Waypoint(0.0, 10.0)]
    assert ap.upload_mission(items).ok and ap.mission_items == tuple(items)
    ap.start_mission()
    ap.step(120.0)
    events = [e for e in ap.pop_events() if e.kind in ("mission_item_reached", "mission_finished")]
    assert [(e.kind, e.seq) for e in events] == [("mission_item_reached", 0), ("mission_item_reached", 1),
                                                 ("mission_item_reached", 2), ("mission_finished", None)]
    leg = events[1].time_s - events[0].time_s
    assert 5.0 + 9.0 / 1.0 < leg < 5.0 + 10.0 / 0.5  # held 5 s, then flew at 1 m/s
    s = ap.status()
    assert (s.mission_count, s.mission_current, s.mission_finished, s.goal_reached) == (3, 2, True, True)


def test_mission_selected_while_disarmed_is_flown_on_arming_as_px4_does():
    ap = Autopilot()
    assert ap.upload_mission([Waypoint(6.0, 0.0)]).ok
    assert ap.set_mode(Mode.MISSION).ok
    ap.step(5.0)
    st = ap.status()
    assert st.mode is Mode.MISSION and not st.armed and math.hypot(st.x_m, st.y_m) < 0.05  # selected, not flown
    assert ap.arm().ok and ap.status().mode is Mode.MISSION
    ap.step(40.0)
    assert ap.status().mission_finished and ap.status().x_m > 5.0


def test_offboard_selected_while_disarmed_goes_on_arming():
    ap = Autopilot()
    ap.set_offboard_setpoint(0.0, 5.0)
    assert ap.set_mode(Mode.OFFBOARD).ok and ap.status().goal is None
    ap.arm()
    assert ap.status().mode is Mode.OFFBOARD and ap.status().goal == (0.0, 5.0)


def test_speeds_below_the_minimum_or_not_finite_are_refused():
    ap = Autopilot()
    ap.arm()
    for bad in (1e-30, 0.0, -1.0, math.nan, math.inf, 1e30):
        ack = ap.set_speed(bad)
        assert not ack.ok and "speed must be in [0.05, 2]" in ack.reason, bad
    assert ap.set_speed(0.05).ok


def test_px4_documented_parameter_ranges():
    ap = Autopilot()
    for name, bad in (("NAV_ACC_RAD", 1e30), ("NAV_ACC_RAD", 0.01), ("GND_SPEED_MAX", 41.0),
                      ("COM_DL_LOSS_T", 1.0), ("COM_OF_LOSS_T", 61.0), ("BAT_CAPACITY", 1e6)):
        before = ap.get_param(name)
        ack = ap.set_param(name, bad)
        assert not ack.ok and "out of range" in ack.reason and ap.get_param(name) == before, (name, bad)
    assert ap.set_param("NAV_ACC_RAD", 200.0).ok and ap.set_param("NAV_ACC_RAD", 0.05).ok


def test_mission_upload_is_validated_and_current_item_can_be_set():
    ap = Autopilot()
    assert "item 1" in ap.upload_mission([Waypoint(0, 0), Waypoint(1, math.nan)]).reason
    assert "item 0" in ap.upload_mission([Waypoint(0, 0, acceptance_radius_m=0.0)]).reason
    assert "item 0" in ap.upload_mission([(1.0, 2.0)]).reason
    ap.upload_mission([Waypoint(10, 0), Waypoint(20, 0), Waypoint(30, 0)])
    assert ap.set_mission_current(2).ok and ap.status().mission_current == 2
    assert not ap.set_mission_current(3).ok
    ap.arm()
    ap.start_mission()
    ap.step(90.0)
    assert [e.seq for e in ap.pop_events() if e.kind == "mission_item_reached"] == [2]
    ap.clear_mission()
    assert ap.status().mode is Mode.HOLD and ap.mission_items == ()


def test_offboard_position_setpoints():
    ap = Autopilot()
    ap.arm()
    ap.set_offboard_setpoint(0.0, 8.0)
    assert ap.set_mode(Mode.OFFBOARD).ok
    ap.step(30.0)
    assert ap.status().goal_reached and math.hypot(ap.status().x_m, ap.status().y_m - 8.0) < 0.3
    ap.set_offboard_setpoint(-8.0, 8.0)
    assert not ap.status().goal_reached
    ap.step(30.0)
    s = ap.status()
    assert s.goal == (-8.0, 8.0) and s.goal_reached and s.mode is Mode.OFFBOARD
    with pytest.raises(ValueError, match="finite"):
        ap.set_offboard_setpoint(math.inf, 0.0)


def test_failsafe_holds_and_reports():
    ap = Autopilot()
    ap.arm()
    ap.set_offboard_setpoint(30.0, 0.0)
    ap.set_mode(Mode.OFFBOARD)
    ap.step(5.0)
    ap.pop_events()
    ap.failsafe("offboard setpoints lost for 1.0 s")
    events = ap.pop_events()
    assert [e.kind for e in events] == ["failsafe", "mode_changed"]
    assert events[0].severity == "critical" and "offboard setpoints lost" in events[0].text
    assert ap.status().mode is Mode.HOLD and ap.status().armed


def test_disarm_stops_the_thrusters():
    ap = Autopilot()
    ap.arm()
    ap.reposition(20.0, 0.0)
    ap.step(5.0)
    assert ap.disarm().ok
    ap.step(2.0)
    s = ap.status()
    assert not s.armed and s.mode is Mode.HOLD and abs(s.thrust_left_n) < 0.5
    assert "disarmed" in kinds(ap)


def test_parameters_by_px4_name():
    ap = Autopilot()
    names = ap.param_names()
    for name in ("NAV_ACC_RAD", "GND_SPEED_TRIM", "GF_ACTION", "BAT_CAPACITY", "COM_OF_LOSS_T", "COM_DL_LOSS_T"):
        assert name in names
    assert ap.get_param("GND_SPEED_TRIM") == 0.5 and ap.get_param("BAT_CAPACITY") == 18000.0
    assert ap.set_param("NAV_ACC_RAD", 2.5).ok and ap.get_param("NAV_ACC_RAD") == 2.5
    assert ap.params.nav_acc_rad_m == 2.5
    assert "out of range" in ap.set_param("NAV_ACC_RAD", -1.0).reason
    assert "integer" in ap.set_param("GF_ACTION", 1.5).reason
    assert "unknown parameter" in ap.set_param("NOPE", 1.0).reason
    assert not ap.set_param("GF_ACTION", True).ok
    with pytest.raises(KeyError, match="NOPE"):
        ap.get_param("NOPE")
    assert all(isinstance(ap.get_param(n), float) for n in names)


def test_cruise_speed_parameter_sets_the_speed_between_goals():
    ap = Autopilot(params=AutopilotParams(cruise_speed_mps=1.0))
    ap.arm()
    ap.reposition(100.0, 0.0)
    ap.step(30.0)
    assert ap.status().vx_mps == pytest.approx(1.0, abs=0.05)


def test_fence_warning_only_and_off():
    for action, expected in ((1, 1), (0, 0)):
        ap = Autopilot()
        ap.set_param("GF_ACTION", action)
        ap.upload_fence([FenceCircle(10.0, 0.0, 1.0)])
        ap.arm()
        ap.reposition(20.0, 0.0)
        ap.step(60.0)
        events = [e for e in ap.pop_events() if e.kind == "fence_breach_predicted"]
        assert len(events) == expected
        assert ap.status().goal_reached  # it went through: only GF_ACTION 2 holds
    assert "radius_m positive" in ap.upload_fence([FenceCircle(0.0, 0.0, 0.0)]).reason
    ap.clear_fence()
    assert ap.fence == ()


def test_battery_low_is_reported_once():
    ap = Autopilot(battery=BatteryParams(initial_soc=0.16))
    ap.arm()
    ap.reposition(0.0, 0.0)
    ap.set_param("BAT_CAPACITY", 1000.0)  # the estimate falls fast with a small capacity
    ap.step(400.0)
    lows = [e for e in ap.pop_events() if e.kind == "battery_low"]
    assert [e.severity for e in lows] == ["warning", "critical"]


def test_status_and_energy_bookkeeping():
    ap = Autopilot()
    ap.arm()
    ap.reposition(0.0, -20.0)
    ap.step(10.0)
    s = ap.status()
    assert -math.pi <= s.heading_rad < math.pi and s.heading_rad == pytest.approx(-math.pi / 2, abs=0.1)
    assert s.vy_mps < -0.4 and s.energy_used_wh > 0.0 and 0.99 < s.battery_remaining < 1.0
    assert 14.0 < s.battery_voltage_v < 16.8 and s.battery_current_a > 1.0
    assert ap.state_of_charge == pytest.approx(s.battery_remaining, abs=1e-9)


def _run(chunks: list[float]) -> np.ndarray:
    ap = Autopilot(current_fn=lambda t, x, y: (-1.0 + 0.01 * x, 0.3 * math.sin(0.1 * t)))
    ap.arm()
    ap.reposition(20.0, 15.0)
    for dt in chunks:
        ap.step(dt)
    s = ap.status()
    return np.array([s.time_s, s.x_m, s.y_m, s.heading_rad, s.vx_mps, s.energy_used_wh])


def test_stepping_is_deterministic_and_independent_of_chunking():
    whole = _run([30.0])
    assert np.array_equal(whole, _run([30.0]))
    assert np.array_equal(whole, _run([0.01] * 3000))
    assert np.array_equal(whole, _run([0.013] * 2307 + [0.009]))  # remainders are carried over
    assert whole[0] == 30.0


def test_rates_are_validated():
    with pytest.raises(ValueError, match="whole multiple"):
        Autopilot(physics_rate_hz=100.0, guidance_rate_hz=30.0)
    with pytest.raises(ValueError, match="start"):
        Autopilot(start=(0.0, 0.0))
    with pytest.raises(TypeError, match="current_fn"):
        Autopilot(current_fn=(1.0, 0.0))


def test_thrust_to_command_inverts_the_autopilot_thrust_model():
    fac, db = 0.5, 0.075
    for fraction in np.linspace(0.01, 1.0, 50):
        c = gd.thrust_to_command(fraction * 50.0, 50.0, 40.0, fac, db)
        ce = (c - db) / (1 - db)
        assert fac * ce * ce + (1 - fac) * ce == pytest.approx(fraction)
        assert gd.thrust_to_command(-fraction * 40.0, 50.0, 40.0, fac, db) == pytest.approx(-c)
    assert gd.thrust_to_command(0.0, 50.0, 40.0, fac, db) == 0.0
    assert gd.thrust_to_command(500.0, 50.0, 40.0, fac, db) == pytest.approx(1.0)


def test_wrap_angle_matches_numpy():
    a = np.linspace(-20.0, 20.0, 401)
    expected = np.angle(np.exp(1j * a))
    got = np.array([gd.wrap_angle(v) for v in a])
    np.testing.assert_allclose(np.where(np.isclose(got, -np.pi), np.pi, got), expected, atol=1e-12)


def test_fence_check_against_sampling_the_path():
    """The kernel's answer equals brute force: sample the leg within the look-ahead for points inside."""
    rng = np.random.default_rng(11)
    fence = np.array([[10.0, 0.0, 2.0], [0.0, 12.0, 3.0]])
    margin, predict = 1.0, 2.0
    for _ in range(400):
        x, y = rng.uniform(-15, 25, 2)
        bx, by = rng.uniform(-15, 25, 2)
        dist = math.hypot(bx - x, by - y)
        inside_now = [math.hypot(x - c[0], y - c[1]) <= c[2] + margin for c in fence]
        if any(inside_now) or dist < 1e-6:
            continue
        look = 0.5 * predict
        ts = np.linspace(0.0, min(dist, look), 2001)
        px, py = x + ts * (bx - x) / dist, y + ts * (by - y) / dist
        hits = [i for i, c in enumerate(fence) if np.any(np.hypot(px - c[0], py - c[1]) < c[2] + margin)]
        got = gd.fence_check(x, y, 0.0, 0.0, bx, by, 0.5, fence, margin, predict)
        if hits:
            assert got in hits
        else:
            assert got == -1
