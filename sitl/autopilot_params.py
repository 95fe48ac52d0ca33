"""The autopilot's parameters: one frozen dataclass, each field under its PX4 name (ASV_* where
PX4 has none), with unit, meaning and bounds in its metadata, validated on construction.

Where PX4 documents a range (its parameter reference: ``@min``/``@max``), the bounds are PX4's,
so a ground station's PARAM_SET is refused here exactly where PX4 refuses it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from sitl import guidance as gd
from vehicle_model.environment import spec


def pspec(px4: str, doc: str, unit: str = "", **bounds: float) -> dict:
    """Field metadata of an autopilot parameter: its PX4-style name, description, unit, bounds."""
    return {**spec(doc, unit, **bounds), "px4": px4}


GF_ACTIONS = {0: "none", 1: "warning", 2: "hold"}


@dataclass(frozen=True)
class AutopilotParams:
    """The autopilot's parameters, each under a PX4 name where PX4 has one (ASV_* otherwise).

    The controller gains were tuned on the default hull in currents up to 1.5 m/s.
    """

    nav_acc_rad_m: float = field(default=1.0, metadata=pspec("NAV_ACC_RAD", "acceptance radius of goals", "m",
                                                                              min=0.05, max=200.0))
    cruise_speed_mps: float = field(
        default=0.5, metadata=pspec("GND_SPEED_TRIM", "ground speed between goals (the paper: 0.5 m/s)", "m/s", gt=0,
                                     max=40.0)
    )
    max_speed_mps: float = field(default=2.0, metadata=pspec("GND_SPEED_MAX", "highest commandable speed", "m/s", gt=0,
                                                                              max=40.0))
    l1_distance_m: float = field(default=3.0, metadata=pspec("GND_L1_DIST", "pure-pursuit look-ahead", "m", gt=0))
    hold_gain: float = field(
        default=0.5, metadata=pspec("ASV_HOLD_P", "station keeping: speed per metre off the point", "1/s", gt=0)
    )
    hold_speed_mps: float = field(
        default=0.5, metadata=pspec("ASV_HOLD_SPD", "station keeping: fastest return to the point", "m/s", gt=0)
    )
    vel_p: float = field(default=40.0, metadata=pspec("ASV_VEL_P", "velocity loop P", "N/(m/s)", min=0))
    vel_i: float = field(default=20.0, metadata=pspec("ASV_VEL_I", "velocity loop I", "N/(m/s)/s", min=0))
    vel_i_max_n: float = field(
        default=110.0, metadata=pspec("ASV_VEL_IMAX", "velocity loop integral limit", "N", min=0)
    )
    ff_lin: float = field(
        default=10.0, metadata=pspec("ASV_FF_LIN", "drag feedforward, linear term", "N/(m/s)", min=0)
    )
    ff_quad: float = field(
        default=18.0, metadata=pspec("ASV_FF_QUAD", "drag feedforward, quadratic term", "N/(m/s)^2", min=0)
    )
    force_min_n: float = field(
        default=2.0, metadata=pspec("ASV_F_MIN", "below this force demand the heading is kept", "N", min=0)
    )
    reverse_force_max_n: float = field(
        default=15.0, metadata=pspec("ASV_REV_FMAX", "largest demand behind the bow met astern", "N", min=0)
    )
    heading_p: float = field(default=2.5, metadata=pspec("ASV_HDG_P", "heading loop P", "1/s", gt=0))
    yaw_rate_max_radps: float = field(
        default=1.0, metadata=pspec("ASV_YAWR_MAX", "yaw-rate setpoint limit", "rad/s", gt=0)
    )
    yaw_rate_p: float = field(default=20.0, metadata=pspec("ASV_YAWR_P", "yaw-rate loop P", "N m/(rad/s)", min=0))
    yaw_ff_lin: float = field(
        default=2.2, metadata=pspec("ASV_YAWR_FF", "yaw damping feedforward, linear", "N m/(rad/s)", min=0)
    )
    yaw_ff_quad: float = field(
        default=10.0, metadata=pspec("ASV_YAWR_FF2", "yaw damping feedforward, quadratic", "N m/(rad/s)^2", min=0)
    )
    thrust_forward_max_n: float = field(
        default=51.5, metadata=pspec("ASV_THR_FWD", "T200 full forward thrust at 16 V (Blue Robotics)", "N", gt=0)
    )
    thrust_reverse_max_n: float = field(
        default=39.9, metadata=pspec("ASV_THR_REV", "T200 full reverse thrust at 16 V (Blue Robotics)", "N", gt=0)
    )
    thrust_model_factor: float = field(
        default=0.5, metadata=pspec("THR_MDL_FAC", "quadratic share of the thrust curve", "", min=0, max=1)
    )
    thrust_deadband: float = field(
        default=0.075, metadata=pspec("ASV_THR_DB", "ESC deadband as a fraction of the command", "", min=0, max=0.5)
    )
    gf_action: int = field(
        default=2, metadata=pspec("GF_ACTION", "on a predicted fence breach: 0 none, 1 warning, 2 hold", "",
                                  min=0, max=2)
    )
    gf_margin_m: float = field(
        default=0.5, metadata=pspec("ASV_GF_MARGIN", "circles are grown by this for prediction (the hull's "
                                    "radius; keep it below the autonomy's routing margin, 1 m)", "m", min=0)
    )
    gf_predict_s: float = field(
        default=3.0, metadata=pspec("ASV_GF_PRED_T", "fence look-ahead time at the present speed", "s", min=0)
    )
    battery_capacity_mah: float = field(
        default=18000.0, metadata=pspec("BAT_CAPACITY", "pack capacity for the remaining estimate", "mAh", gt=0,
                                                                                max=100000.0)
    )
    battery_low_threshold: float = field(
        default=0.15, metadata=pspec("BAT_LOW_THR", "remaining fraction that raises battery_low", "", min=0, max=1)
    )
    battery_critical_threshold: float = field(
        default=0.07, metadata=pspec("BAT_CRIT_THR", "remaining fraction below which arming is denied", "",
                                     min=0, max=1)
    )
    offboard_loss_timeout_s: float = field(
        default=1.0, metadata=pspec("COM_OF_LOSS_T", "offboard setpoint loss timeout (front-ends apply it on "
                                    "the wall clock and call failsafe)", "s", gt=0, max=60.0)
    )
    datalink_loss_timeout_s: float = field(
        default=10.0, metadata=pspec("COM_DL_LOSS_T", "ground-link loss timeout (front-ends apply it in sim "
                                     "time, at least 3 s of wall time, and call failsafe)", "s", min=5.0, max=300.0)
    )

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            name = f.metadata["px4"]
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ValueError(f"{name}: expected a finite number, got {value!r}")
            if f.name in INTEGER_FIELDS and value != int(value):
                raise ValueError(f"{name}: expected an integer, got {value!r}")
            m = f.metadata
            low = ("min" in m and value < m["min"]) or ("gt" in m and value <= m["gt"])
            if low or ("max" in m and value > m["max"]):
                bounds = ", ".join(f"{k} {m[k]}" for k in ("min", "max", "gt") if k in m)
                raise ValueError(f"{name}: {value!r} is out of range ({bounds})")
        if self.cruise_speed_mps > self.max_speed_mps:
            raise ValueError("GND_SPEED_TRIM must not exceed GND_SPEED_MAX")

    @classmethod
    def names(cls) -> dict[str, str]:
        """PX4-style name -> field name."""
        return {f.metadata["px4"]: f.name for f in dataclasses.fields(cls)}

    def gains(self, thruster_offset_m: float) -> np.ndarray:
        """The packed form the guidance kernel takes (``sitl.guidance.G_*``)."""
        g = np.zeros(gd.GAINS_SIZE)
        g[gd.G_L1] = self.l1_distance_m
        g[gd.G_HOLD_P] = self.hold_gain
        g[gd.G_HOLD_SPEED] = self.hold_speed_mps
        g[gd.G_VEL_P] = self.vel_p
        g[gd.G_VEL_I] = self.vel_i
        g[gd.G_VEL_IMAX] = self.vel_i_max_n
        g[gd.G_FF_LIN] = self.ff_lin
        g[gd.G_FF_QUAD] = self.ff_quad
        g[gd.G_F_MIN] = self.force_min_n
        g[gd.G_REV_FMAX] = self.reverse_force_max_n
        g[gd.G_HDG_P] = self.heading_p
        g[gd.G_YAWR_MAX] = self.yaw_rate_max_radps
        g[gd.G_YAWR_P] = self.yaw_rate_p
        g[gd.G_YAW_FF_LIN] = self.yaw_ff_lin
        g[gd.G_YAW_FF_QUAD] = self.yaw_ff_quad
        g[gd.G_THR_FWD] = self.thrust_forward_max_n
        g[gd.G_THR_REV] = self.thrust_reverse_max_n
        g[gd.G_THR_FAC] = self.thrust_model_factor
        g[gd.G_THR_DB] = self.thrust_deadband
        g[gd.G_ARM] = thruster_offset_m
        g[gd.G_GF_ON] = 1.0 if self.gf_action > 0 else 0.0
        g[gd.G_GF_MARGIN] = self.gf_margin_m
        g[gd.G_GF_PRED] = self.gf_predict_s
        return g


INTEGER_FIELDS = {f.name for f in dataclasses.fields(AutopilotParams) if f.type in (int, "int")}
