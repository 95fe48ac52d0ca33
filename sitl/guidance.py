"""The autopilot's inner loops, one guidance tick at a time, in numba.

Per tick (``guidance_rate_hz``):

1. **Guidance** gives a desired ground velocity. Tracking a leg A -> B, it is pure pursuit:
   aim at a carrot ``l1_distance_m`` ahead of the hull's projection on the leg (B itself near
   the end) at the commanded speed. Keeping station at B, it is proportional to the distance
   (``hold_gain``), capped at ``hold_speed_mps``.
2. **Velocity control** in the ENU frame: a force demand F = feedforward (still-water drag at
   the desired speed) + P and I on the ground-velocity error. The integral learns the current:
   in a 1.5 m/s river it holds tens of newtons against the water.
3. **Heading and surge**: a differential-thrust hull can push only along its bow, so the bow is
   turned towards F (a boat held in a current points into it and crabs across). A small force
   behind the bow (braking) is met with reverse thrust instead of turning round; a force below
   ``force_min_n`` keeps the last heading. Surge thrust is F's component along the bow.
4. **Yaw**: P on heading gives a yaw-rate setpoint, P plus damping feedforward on yaw rate a
   yaw moment.
5. **Mixing**: moment and surge onto the two thrusters with yaw first (surge is cut when both
   do not fit) and the inverse of the autopilot's own T200 model (deadband, THR_MDL_FAC-style
   curve, maximum thrust scaled with the pack voltage) to normalised commands.
6. **Fence prediction** while tracking: the rest of the leg, and the hull's position
   ``gf_predict_s`` ahead at its present velocity, are checked against every exclusion circle
   grown by ``gf_margin_m``; the kernel reports the first circle the hull would enter within
   its look-ahead distance.
"""

from __future__ import annotations

import math

from numba import njit

from vehicle_model.boat import PSI, VOLTS, R, U, V, X, Y, plant_kernel

# Navigation target (nav array).
NAV_KIND, NAV_AX, NAV_AY, NAV_BX, NAV_BY, NAV_SPEED = range(6)
NAV_SIZE = 6
NAV_IDLE, NAV_STATION, NAV_TRACK = 0.0, 1.0, 2.0

# Controller memory (ctl array).
CTL_FI_X, CTL_FI_Y, CTL_PSI_SP, CTL_HAVE_PSI_SP = range(4)
CTL_SIZE = 4

# Packed gains (gains array), filled by AutopilotParams.gains().
(G_L1, G_HOLD_P, G_HOLD_SPEED, G_VEL_P, G_VEL_I, G_VEL_IMAX, G_FF_LIN, G_FF_QUAD, G_F_MIN, G_REV_FMAX,
 G_HDG_P, G_YAWR_MAX, G_YAWR_P, G_YAW_FF_LIN, G_YAW_FF_QUAD, G_THR_FWD, G_THR_REV, G_THR_FAC, G_THR_DB,
 G_ARM, G_GF_ON, G_GF_MARGIN, G_GF_PRED) = range(23)
GAINS_SIZE = 23

REVERSE_ANGLE_RAD = math.radians(100.0)  # a force further behind the bow than this may be met astern
THRUST_VOLTAGE_EXPONENT = 1.2  # T200 maximum thrust ~ V^1.2 (fit to the published 12-18 V curves)
THRUST_REFERENCE_V = 16.0


@njit(cache=True)
def wrap_angle(a: float) -> float:
    """a wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(cache=True)
def thrust_to_command(thrust: float, max_forward: float, max_reverse: float, fac: float, deadband: float) -> float:
    """Invert the autopilot's thruster model T/T_max = fac c_e^2 + (1 - fac) c_e,
    c = deadband + (1 - deadband) c_e, separately forward and reverse."""
    if thrust == 0.0:
        return 0.0
    f = min(1.0, thrust / max_forward) if thrust > 0.0 else min(1.0, -thrust / max_reverse)
    if fac > 1e-9:
        ce = (-(1.0 - fac) + math.sqrt((1.0 - fac) * (1.0 - fac) + 4.0 * fac * f)) / (2.0 * fac)
    else:
        ce = f
    c = deadband + (1.0 - deadband) * ce
    return c if thrust > 0.0 else -c


@njit(cache=True)
def fence_check(x, y, vx, vy, bx, by, speed_cmd, fence, margin, predict_s):
    """Index of the first exclusion circle the hull would enter going to (bx, by), or -1."""
    dgx = bx - x
    dgy = by - y
    dg = math.sqrt(dgx * dgx + dgy * dgy)
    if dg > 1e-9:
        dx = dgx / dg
        dy = dgy / dg
    else:
        dx = 0.0
        dy = 0.0
    speed = math.sqrt(vx * vx + vy * vy)
    look = max(speed, speed_cmd) * predict_s
    for i in range(fence.shape[0]):
        fx = x - fence[i, 0]
        fy = y - fence[i, 1]
        rr = fence[i, 2] + margin
        cq = fx * fx + fy * fy - rr * rr
        bq = fx * dx + fy * dy
        if cq <= 0.0:
            if bq < 0.0 or vx * fx + vy * fy < 0.0:  # inside the margin and heading further in
                return i
            continue
        disc = bq * bq - cq
        if disc > 0.0 and dg > 1e-9:
            t_in = -bq - math.sqrt(disc)
            if 0.0 <= t_in <= min(dg, look):
                return i
        qx = fx + vx * predict_s
        qy = fy + vy * predict_s
        if qx * qx + qy * qy < rr * rr and vx * fx + vy * fy < 0.0:
            return i
    return -1


@njit(cache=True)
def guidance_kernel(s, nav, ctl, g, fence, dt_s):
    """One guidance tick: returns (command_left, command_right, fence index or -1); updates ctl."""
    kind = nav[NAV_KIND]
    if kind == NAV_IDLE:
        ctl[CTL_FI_X] = 0.0
        ctl[CTL_FI_Y] = 0.0
        ctl[CTL_HAVE_PSI_SP] = 0.0
        return 0.0, 0.0, -1
    x, y, psi = s[X], s[Y], s[PSI]
    cp = math.cos(psi)
    sp = math.sin(psi)
    vx = cp * s[U] - sp * s[V]
    vy = sp * s[U] + cp * s[V]
    bx, by = nav[NAV_BX], nav[NAV_BY]

    # 1. desired ground velocity
    hit = -1
    if kind == NAV_STATION:
        dx = bx - x
        dy = by - y
        d = math.sqrt(dx * dx + dy * dy)
        speed = min(g[G_HOLD_SPEED], g[G_HOLD_P] * d)
    else:
        ax, ay = nav[NAV_AX], nav[NAV_AY]
        lx = bx - ax
        ly = by - ay
        leg = math.sqrt(lx * lx + ly * ly)
        cx, cy = bx, by
        if leg > 1e-9:
            along = max(0.0, (x - ax) * lx / leg + (y - ay) * ly / leg) + g[G_L1]
            if along < leg:
                cx = ax + along * lx / leg
                cy = ay + along * ly / leg
        dx = cx - x
        dy = cy - y
        d = math.sqrt(dx * dx + dy * dy)
        speed = nav[NAV_SPEED]
        if g[G_GF_ON] > 0.0:
            hit = fence_check(x, y, vx, vy, bx, by, speed, fence, g[G_GF_MARGIN], g[G_GF_PRED])
    if d > 1e-9:
        vdx = speed * dx / d
        vdy = speed * dy / d
    else:
        vdx = 0.0
        vdy = 0.0

    # 2. velocity control -> force demand (ENU)
    ex = vdx - vx
    ey = vdy - vy
    ff = g[G_FF_LIN] * speed + g[G_FF_QUAD] * speed * speed
    fx = g[G_VEL_P] * ex + ctl[CTL_FI_X]
    fy = g[G_VEL_P] * ey + ctl[CTL_FI_Y]
    if speed > 1e-9:
        fx += ff * vdx / speed
        fy += ff * vdy / speed
    force = math.sqrt(fx * fx + fy * fy)

    # 3. heading setpoint and surge force
    if ctl[CTL_HAVE_PSI_SP] == 0.0:
        ctl[CTL_PSI_SP] = psi
        ctl[CTL_HAVE_PSI_SP] = 1.0
    if force > g[G_F_MIN]:
        heading_f = math.atan2(fy, fx)
        behind = abs(wrap_angle(heading_f - psi)) > REVERSE_ANGLE_RAD
        if not (behind and force < g[G_REV_FMAX]):
            ctl[CTL_PSI_SP] = heading_f
    surge = fx * cp + fy * sp

    # 4. yaw
    r = s[R]
    rate_sp = g[G_HDG_P] * wrap_angle(ctl[CTL_PSI_SP] - psi)
    rate_sp = min(g[G_YAWR_MAX], max(-g[G_YAWR_MAX], rate_sp))
    moment = g[G_YAWR_P] * (rate_sp - r) + g[G_YAW_FF_LIN] * rate_sp + g[G_YAW_FF_QUAD] * abs(rate_sp) * rate_sp

    # 5. mixing, yaw first
    scale = (max(s[VOLTS], 1.0) / THRUST_REFERENCE_V) ** THRUST_VOLTAGE_EXPONENT
    t_fwd = g[G_THR_FWD] * scale
    t_rev = g[G_THR_REV] * scale
    half_span = 0.5 * (t_fwd + t_rev)
    diff = min(half_span, max(-half_span, moment / (2.0 * g[G_ARM])))
    common = 0.5 * surge
    lo = -t_rev + abs(diff)
    hi = t_fwd - abs(diff)
    saturated = common < lo or common > hi
    common = min(hi, max(lo, common))
    left = common - diff
    right = common + diff

    # integral with anti-windup: hold it while the thrusters are saturated
    if not saturated:
        ix = ctl[CTL_FI_X] + g[G_VEL_I] * ex * dt_s
        iy = ctl[CTL_FI_Y] + g[G_VEL_I] * ey * dt_s
        im = math.sqrt(ix * ix + iy * iy)
        if im > g[G_VEL_IMAX]:
            ix *= g[G_VEL_IMAX] / im
            iy *= g[G_VEL_IMAX] / im
        ctl[CTL_FI_X] = ix
        ctl[CTL_FI_Y] = iy

    fac, db = g[G_THR_FAC], g[G_THR_DB]
    return (thrust_to_command(left, t_fwd, t_rev, fac, db), thrust_to_command(right, t_fwd, t_rev, fac, db), hit)


@njit(cache=True)
def autopilot_kernel(s, cmd, nav, ctl, g, fence, hull_c, thruster_c, battery_c,
                     current_east_mps, current_north_mps, guidance_dt_s, physics_dt_s, n_physics, run_guidance):
    """Optionally one guidance tick (new commands into ``cmd``), then ``n_physics`` plant steps.
    Returns the fence index the guidance reported, or -1."""
    hit = -1
    if run_guidance:
        cl, cr, hit = guidance_kernel(s, nav, ctl, g, fence, guidance_dt_s)
        cmd[0] = cl
        cmd[1] = cr
    plant_kernel(s, hull_c, thruster_c, battery_c, cmd[0], cmd[1], current_east_mps, current_north_mps,
                 physics_dt_s, n_physics)
    return hit
