"""3-DOF (surge, sway, yaw) model of the 0.8 m x 0.6 m twin-thruster hull, in Fossen's form.

State ``[x_m, y_m, psi_rad, u_mps, v_mps, r_radps]``: position in the local ENU frame, heading
(ENU yaw: 0 facing east, counter-clockwise positive) and the body-frame ground velocity (x
forward, y to port, r counter-clockwise). The kinematics are eta_dot = R(psi) nu. The kinetics
use the velocity relative to the water, nu_r = nu - nu_c, where nu_c is the current in the body
frame:

    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau,    M = M_RB + M_A,  C = C_RB + C_A,

with diagonal M (symmetric hull, centre of gravity at the origin), linear plus quadratic damping
D and the left thruster ``thruster_offset_m`` to port, the right one as far to starboard:
tau_X = T_left + T_right and tau_N = offset (T_right - T_left). For a current that is uniform and steady over the hull,
nu_c_dot = [r v_c, -r u_c, 0] (the body frame turns under it), so nu_dot = nu_r_dot + nu_c_dot;
with this parametrisation of C_RB that is exactly Fossen's equation of motion in a current.
Written out, with m11 = m - X_udot, m22 = m - Y_vdot, m33 = I_z - N_rdot:

    m11 u_r_dot = tau_X + m22 r v_r - (d_u + d_uu |u_r|) u_r
    m22 v_r_dot =       - m11 r u_r - (d_v + d_vv |v_r|) v_r
    m33 r_dot   = tau_N - (m22 - m11) u_r v_r - (d_r + d_rr |r|) r

The last Coriolis term is the Munk moment, which turns a crabbing hull broadside. The model is
pure: thrust and current come in, no controller lives here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from vehicle_model.environment import spec

# Indices into the packed coefficients (HullParams.coefficients()).
M11, M22, M33, DU, DUU, DV, DVV, DR, DRR, ARM = range(10)


@dataclass(frozen=True)
class HullParams:
    """Rigid-body, added-mass and damping terms of the boat; damping coefficients are positive.

    Sources (``docs/vehicle.md``): start values for this hull from the ratios of Fossen's Otter USV
    (PythonVehicleSimulator, ``otter.py``), scaled to the paper's 0.8 m x 0.6 m hull, and two
    calibrations: the surge damping gives 2.0 m/s at full T200 thrust at the 4S nominal 14.8 V
    (2 x 47.2 N = 10 * 2 + 18.6 * 2^2) and a cruise drag of about 9.7 N at 0.5 m/s, which with
    the hotel load puts the endurance at cruise in the paper's 6-8 h.
    """

    length_m: float = field(default=0.8, metadata=spec("hull length (the paper: 0.8 m)", "m", gt=0))
    beam_m: float = field(default=0.6, metadata=spec("hull beam (the paper: 0.6 m)", "m", gt=0))
    mass_kg: float = field(
        default=10.0, metadata=spec("mass incl. pack, thrusters, electronics (estimate; research s3)", "kg", gt=0)
    )
    yaw_inertia_kgm2: float = field(
        default=0.8, metadata=spec("I_z about the centre, m (L^2 + B^2) / 12 for this box", "kg m^2", gt=0)
    )
    added_mass_surge_kg: float = field(
        default=1.0, metadata=spec("-X_udot, 0.1 m (Otter ratio)", "kg", min=0)
    )
    added_mass_sway_kg: float = field(
        default=15.0, metadata=spec("-Y_vdot, 1.5 m (Otter ratio)", "kg", min=0)
    )
    added_inertia_yaw_kgm2: float = field(
        default=1.4, metadata=spec("-N_rdot, 1.7 I_z (Otter ratio)", "kg m^2", min=0)
    )
    surge_linear_damping: float = field(
        default=10.0, metadata=spec("-X_u (calibrated: cruise drag and top speed)", "N s/m", min=0)
    )
    surge_quadratic_damping: float = field(
        default=18.6, metadata=spec("-X_|u|u (calibrated: 2.0 m/s at full thrust at 14.8 V)", "N s^2/m^2", min=0)
    )
    sway_linear_damping: float = field(
        default=25.0, metadata=spec("-Y_v (research s3 start value)", "N s/m", min=0)
    )
    sway_quadratic_damping: float = field(
        default=40.0, metadata=spec("-Y_|v|v (research s3 start value)", "N s^2/m^2", min=0)
    )
    yaw_linear_damping: float = field(
        default=2.2, metadata=spec("-N_r (research s3 start value)", "N m s/rad", min=0)
    )
    yaw_quadratic_damping: float = field(
        default=10.0, metadata=spec("-N_|r|r (research s3: 5..20)", "N m s^2/rad^2", min=0)
    )
    thruster_offset_m: float = field(
        default=0.2, metadata=spec("lateral offset of each thruster from the centreline (research s3)", "m", gt=0)
    )

    @property
    def radius_m(self) -> float:
        """Radius of the circle around the hull's footprint (half its diagonal)."""
        return 0.5 * math.hypot(self.length_m, self.beam_m)

    def coefficients(self) -> np.ndarray:
        """The packed form the kernels take (indices M11 ... ARM)."""
        return np.array([
            self.mass_kg + self.added_mass_surge_kg,
            self.mass_kg + self.added_mass_sway_kg,
            self.yaw_inertia_kgm2 + self.added_inertia_yaw_kgm2,
            self.surge_linear_damping, self.surge_quadratic_damping,
            self.sway_linear_damping, self.sway_quadratic_damping,
            self.yaw_linear_damping, self.yaw_quadratic_damping,
            self.thruster_offset_m,
        ])


@njit(cache=True)
def _derivatives(c, psi, u, v, r, thrust_left_n, thrust_right_n, current_east_mps, current_north_mps):
    cos_psi = math.cos(psi)
    sin_psi = math.sin(psi)
    uc = cos_psi * current_east_mps + sin_psi * current_north_mps
    vc = -sin_psi * current_east_mps + cos_psi * current_north_mps
    ur = u - uc
    vr = v - vc
    tau_x = thrust_left_n + thrust_right_n
    tau_n = c[ARM] * (thrust_right_n - thrust_left_n)
    ur_dot = (tau_x + c[M22] * r * vr - (c[DU] + c[DUU] * abs(ur)) * ur) / c[M11]
    vr_dot = (-c[M11] * r * ur - (c[DV] + c[DVV] * abs(vr)) * vr) / c[M22]
    r_dot = (tau_n - (c[M22] - c[M11]) * ur * vr - (c[DR] + c[DRR] * abs(r)) * r) / c[M33]
    return (cos_psi * u - sin_psi * v, sin_psi * u + cos_psi * v, r,
            ur_dot + r * vc, vr_dot - r * uc, r_dot)


@njit(cache=True)
def rk4_kernel(c, s, thrust_left_n, thrust_right_n, current_east_mps, current_north_mps, dt_s):
    """One classical Runge-Kutta step of ``s[0:6]`` in place, thrust and current held over the step."""
    x, y, psi, u, v, r = s[0], s[1], s[2], s[3], s[4], s[5]
    tl, tr, ce, cn = thrust_left_n, thrust_right_n, current_east_mps, current_north_mps
    h = 0.5 * dt_s
    k1 = _derivatives(c, psi, u, v, r, tl, tr, ce, cn)
    k2 = _derivatives(c, psi + h * k1[2], u + h * k1[3], v + h * k1[4], r + h * k1[5], tl, tr, ce, cn)
    k3 = _derivatives(c, psi + h * k2[2], u + h * k2[3], v + h * k2[4], r + h * k2[5], tl, tr, ce, cn)
    k4 = _derivatives(c, psi + dt_s * k3[2], u + dt_s * k3[3], v + dt_s * k3[4], r + dt_s * k3[5],
                      tl, tr, ce, cn)
    w = dt_s / 6.0
    s[0] = x + w * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    s[1] = y + w * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    s[2] = psi + w * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    s[3] = u + w * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
    s[4] = v + w * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    s[5] = r + w * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5])


def _vector(value, n: int, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {arr.shape}")
    return arr


def derivatives(params: HullParams, state, thrust_n, current_mps) -> np.ndarray:
    """state_dot for ``state`` = [x, y, psi, u, v, r], ``thrust_n`` = (left, right) and the
    current ``current_mps`` = (east, north) at the hull (the water's velocity, ENU)."""
    s = _vector(state, 6, "state")
    t = _vector(thrust_n, 2, "thrust_n")
    w = _vector(current_mps, 2, "current_mps")
    return np.array(_derivatives(params.coefficients(), s[2], s[3], s[4], s[5], t[0], t[1], w[0], w[1]))


def rk4_step(params: HullParams, state, thrust_n, current_mps, dt_s: float) -> np.ndarray:
    """The state after ``dt_s`` by one fixed RK4 step (thrust and current held constant)."""
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")
    s = _vector(state, 6, "state").copy()
    t = _vector(thrust_n, 2, "thrust_n")
    w = _vector(current_mps, 2, "current_mps")
    rk4_kernel(params.coefficients(), s, t[0], t[1], w[0], w[1], dt_s)
    return s
