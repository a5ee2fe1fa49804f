"""The compiled engine's inner loop (Numba): RotorPy's quadrotor and controllers, step by step.

RotorPy's batched (torch) engine spends its time in the overhead of a few hundred small
tensor operations per step, and its per-MAV engine in Python calls: at best (thousands of
MAV-flights in one batch) a MAV-step costs the batched engine tens of microseconds on this
machine, against about one here (benchmarks/bench_robust.py), and ``robust`` flies
hundreds of missions of thousands of steps. So the same equations are written out once
more, loop by loop, and checked against RotorPy's per-MAV engine, which stays the
reference (tests/simulation/test_compiled.py: the same flights to 1e-9 m):

- the vehicle is ``rotorpy.vehicles.multirotor.Multirotor._s_dot_fn`` and
  ``compute_body_wrench`` (rigid body, first-order motors, rotor drag and induced inflow,
  translational lift, flapping moment, frame drag), commanded motor speeds clipped to the
  motors' range, one classic RK4 step per sub-step (as
  :class:`~swarmpath.simulation.rotorpy_adapter.RK4Step`), the quaternion renormalised
  after each step, the rotor speeds clipped;
- the controller is ``rotorpy.controllers.quadrotor_control.SE3Control.update`` with what
  :class:`~swarmpath.simulation.control.TrackingControl` feeds it (drag at the reference
  velocity, the body rates and angular accelerations of the reference's jerk and snap,
  integral action with its clamp and window).

Every constant comes from RotorPy's own objects (the adapter reads them off a
``Multirotor`` and an ``SE3Control``); nothing here knows a vehicle. The MAV-flights do
not interact, so each flies the stretch asked for in turn (its state stays in cache), and a
batch of B draws x n MAVs costs B n times one. :func:`advance` goes on from the state each
holds, so a whole flight is one call and a mission (re-planned between chunks) one call per
chunk, in the same loop. Compiled on first use and cached on disk.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)

#: controller modes of :func:`advance` (swarmpath.simulation.options.CONTROLLERS, in order)
PLAIN, FEEDFORWARD, INTEGRAL = 0, 1, 2
#: state vector layout, as RotorPy's ``Multirotor._pack_state``: x, v, q (i, j, k, w), w, wind, rotor speeds
_X, _V, _Q, _W, _WIND, _ROT = 0, 3, 6, 10, 13, 16
#: the vehicle's constants ``vp`` (RotorPy's ``Multirotor`` attributes of the same names;
#: C_D the three frame drag coefficients c_Dx, c_Dy, c_Dz)
VEHICLE = ("g", "k_eta", "k_m", "k_d", "k_z", "k_h", "k_flap", "tau_m", "c_Dx", "c_Dy", "c_Dz")
G, K_ETA, K_M, K_D, K_Z, K_H, K_FLAP, TAU_M, C_D = 0, 1, 2, 3, 4, 5, 6, 7, 8
#: the controller's constants ``cp``: SE3Control's gains kp_pos (3), kd_pos (3), kp_att,
#: kd_att and its g, k_d, k_z, c_D (3), k_eta; then Integral's ki (3), limit, window
KP_POS, KD_POS, KP_ATT, KD_ATT, CG, CK_D, CK_Z, CC_D, CK_ETA, KI, LIMIT, WINDOW = 0, 3, 6, 7, 8, 9, 10, 11, 14, 15, 18, 19


@_jit
def _rotation(q0, q1, q2, q3, R):
    """R (3, 3) of the quaternion (i, j, k, w), normalised first (as scipy's ``Rotation.from_quat``)."""
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    x, y, z, w = q0 / norm, q1 / norm, q2 / norm, q3 / norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    R[0, 0] = x2 - y2 - z2 + w2
    R[1, 0] = 2.0 * (xy + zw)
    R[2, 0] = 2.0 * (xz - yw)
    R[0, 1] = 2.0 * (xy - zw)
    R[1, 1] = -x2 + y2 - z2 + w2
    R[2, 1] = 2.0 * (yz + xw)
    R[0, 2] = 2.0 * (xz + yw)
    R[1, 2] = 2.0 * (yz - xw)
    R[2, 2] = -x2 - y2 + z2 + w2


@_jit
def _s_dot(s, cmd, mass, vp, inertia, inv_inertia, rotor_pos, rotor_dir, R, out):
    """``Multirotor._s_dot_fn``: the derivative of the state s (20,) at constant motor
    commands cmd (4,), rad/s, into out (20,); vp, the :data:`VEHICLE` constants; R, scratch (3, 3)."""
    g, k_eta, k_m, k_d, k_z, k_h, k_flap, tau_m = vp[G], vp[K_ETA], vp[K_M], vp[K_D], vp[K_Z], vp[K_H], vp[K_FLAP], vp[TAU_M]
    cdx, cdy, cdz = vp[C_D], vp[C_D + 1], vp[C_D + 2]
    q0, q1, q2, q3 = s[_Q], s[_Q + 1], s[_Q + 2], s[_Q + 3]
    wx, wy, wz = s[_W], s[_W + 1], s[_W + 2]
    _rotation(q0, q1, q2, q3, R)
    # airspeed in the body frame, R^T (v - wind)
    ax, ay, az = s[_V] - s[_WIND], s[_V + 1] - s[_WIND + 1], s[_V + 2] - s[_WIND + 2]
    bx = R[0, 0] * ax + R[1, 0] * ay + R[2, 0] * az
    by = R[0, 1] * ax + R[1, 1] * ay + R[2, 1] * az
    bz = R[0, 2] * ax + R[1, 2] * ay + R[2, 2] * az
    speed = math.sqrt(bx * bx + by * by + bz * bz)
    # body wrench (compute_body_wrench): thrust, rotor drag (H force), lift, flapping, yaw moments
    fx, fy, fz = -speed * cdx * bx, -speed * cdy * by, -speed * cdz * bz  # frame drag D
    mx = my = mz = 0.0
    for r in range(4):
        px, py, pz = rotor_pos[r, 0], rotor_pos[r, 1], rotor_pos[r, 2]
        om = s[_ROT + r]
        lx = bx + (wy * pz - wz * py)  # local airspeed: body airspeed + w x p
        ly = by + (wz * px - wx * pz)
        lz = bz + (wx * py - wy * px)
        tx = -om * k_d * lx
        ty = -om * k_d * ly
        tz = k_eta * om * om + k_h * (lx * lx + ly * ly) - om * k_z * lz
        fx += tx
        fy += ty
        fz += tz
        mx += py * tz - pz * ty - k_flap * om * ly  # p x (T + H), then the flapping moment
        my += pz * tx - px * tz + k_flap * om * lx
        mz += px * ty - py * tx + rotor_dir[r] * k_m * om * om
    out[_X], out[_X + 1], out[_X + 2] = s[_V], s[_V + 1], s[_V + 2]
    out[_V] = (R[0, 0] * fx + R[0, 1] * fy + R[0, 2] * fz) / mass
    out[_V + 1] = (R[1, 0] * fx + R[1, 1] * fy + R[1, 2] * fz) / mass
    out[_V + 2] = (-mass * g + R[2, 0] * fx + R[2, 1] * fy + R[2, 2] * fz) / mass
    # quat_dot: 0.5 G^T w, no penalty term (RotorPy renormalises after the step)
    out[_Q] = 0.5 * (q3 * wx - q2 * wy + q1 * wz)
    out[_Q + 1] = 0.5 * (q2 * wx + q3 * wy - q0 * wz)
    out[_Q + 2] = 0.5 * (-q1 * wx + q0 * wy + q3 * wz)
    out[_Q + 3] = 0.5 * (-q0 * wx - q1 * wy - q2 * wz)
    # w_dot = I^-1 (M - w x I w)
    Iwx = inertia[0, 0] * wx + inertia[0, 1] * wy + inertia[0, 2] * wz
    Iwy = inertia[1, 0] * wx + inertia[1, 1] * wy + inertia[1, 2] * wz
    Iwz = inertia[2, 0] * wx + inertia[2, 1] * wy + inertia[2, 2] * wz
    ex = mx - (wy * Iwz - wz * Iwy)
    ey = my - (wz * Iwx - wx * Iwz)
    ez = mz - (wx * Iwy - wy * Iwx)
    for i in range(3):
        out[_W + i] = inv_inertia[i, 0] * ex + inv_inertia[i, 1] * ey + inv_inertia[i, 2] * ez
        out[_WIND + i] = 0.0
    for r in range(4):
        out[_ROT + r] = (cmd[r] - s[_ROT + r]) / tau_m


@_jit
def _control(t_k, s, ref, wff, aff, mass, cp, inertia, TM_to_f, mode, integ, last_t, R, Rd, cmd):
    """``SE3Control.update`` fed as ``TrackingControl`` feeds it: motor commands into cmd (4,).

    ref (5, 3): the reference's x, x_dot, x_ddot, x_dddot, x_ddddot at t_k; wff, aff (3,):
    its body rates and angular accelerations (world frame, ``control.thrust_rates``);
    mass, the nominal mass; cp, the controller's constants (:data:`KP_POS`, ...); integ (3,) the integral (updated),
    last_t (1,) the time of the last call (nan before the first). Yaw is held at 0.
    """
    x0, x1, x2 = s[_X] - ref[0, 0], s[_X + 1] - ref[0, 1], s[_X + 2] - ref[0, 2]
    acc0, acc1, acc2 = ref[2, 0], ref[2, 1], ref[2, 2]
    if mode == INTEGRAL:
        dt = 0.0 if math.isnan(last_t[0]) else t_k - last_t[0]
        last_t[0] = t_k
        if max(abs(x0), abs(x1), abs(x2)) <= cp[WINDOW]:  # anti-windup: no integration far off
            for a, e in enumerate((x0, x1, x2)):
                bound = cp[LIMIT] / cp[KI + a]
                integ[a] = min(max(integ[a] + e * dt, -bound), bound)
        acc0 -= cp[KI] * integ[0]
        acc1 -= cp[KI + 1] * integ[1]
        acc2 -= cp[KI + 2] * integ[2]
    _rotation(s[_Q], s[_Q + 1], s[_Q + 2], s[_Q + 3], R)
    wx, wy, wz = s[_W], s[_W + 1], s[_W + 2]
    kd_att = cp[KD_ATT]
    if mode != PLAIN:
        # drag at the reference airspeed (calm air), in the body frame, fed forward
        vx = R[0, 0] * ref[1, 0] + R[1, 0] * ref[1, 1] + R[2, 0] * ref[1, 2]
        vy = R[0, 1] * ref[1, 0] + R[1, 1] * ref[1, 1] + R[2, 1] * ref[1, 2]
        vz = R[0, 2] * ref[1, 0] + R[1, 2] * ref[1, 1] + R[2, 2] * ref[1, 2]
        speeds = s[_ROT] + s[_ROT + 1] + s[_ROT + 2] + s[_ROT + 3]
        vn = math.sqrt(vx * vx + vy * vy + vz * vz)
        dx = speeds * cp[CK_D] * vx + vn * cp[CC_D] * vx
        dy = speeds * cp[CK_D] * vy + vn * cp[CC_D + 1] * vy
        dz = speeds * cp[CK_Z] * vz + vn * cp[CC_D + 2] * vz
        acc0 += (R[0, 0] * dx + R[0, 1] * dy + R[0, 2] * dz) / mass
        acc1 += (R[1, 0] * dx + R[1, 1] * dy + R[1, 2] * dz) / mass
        acc2 += (R[2, 0] * dx + R[2, 1] * dy + R[2, 2] * dz) / mass
        # the rates the reference demands, passed by shifting the measured rate: w - R^T (w_ff + a_ff / kd_att)
        sx, sy, sz = wff[0] + aff[0] / kd_att, wff[1] + aff[1] / kd_att, wff[2] + aff[2] / kd_att
        wx -= R[0, 0] * sx + R[1, 0] * sy + R[2, 0] * sz
        wy -= R[0, 1] * sx + R[1, 1] * sy + R[2, 1] * sz
        wz -= R[0, 2] * sx + R[1, 2] * sy + R[2, 2] * sz
    F0 = mass * (-cp[KP_POS] * x0 - cp[KD_POS] * (s[_V] - ref[1, 0]) + acc0)
    F1 = mass * (-cp[KP_POS + 1] * x1 - cp[KD_POS + 1] * (s[_V + 1] - ref[1, 1]) + acc1)
    F2 = mass * (-cp[KP_POS + 2] * x2 - cp[KD_POS + 2] * (s[_V + 2] - ref[1, 2]) + acc2 + cp[CG])
    u1 = F0 * R[0, 2] + F1 * R[1, 2] + F2 * R[2, 2]
    fn = math.sqrt(F0 * F0 + F1 * F1 + F2 * F2)
    b30, b31, b32 = F0 / fn, F1 / fn, F2 / fn
    # b2 = normalize(b3 x c1), c1 = (1, 0, 0) at yaw 0
    c0, c1, c2 = 0.0, b32, -b31
    cn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    b20, b21, b22 = c0 / cn, c1 / cn, c2 / cn
    Rd[0, 0], Rd[1, 0], Rd[2, 0] = b21 * b32 - b22 * b31, b22 * b30 - b20 * b32, b20 * b31 - b21 * b30
    Rd[0, 1], Rd[1, 1], Rd[2, 1] = b20, b21, b22
    Rd[0, 2], Rd[1, 2], Rd[2, 2] = b30, b31, b32
    # S = 0.5 (Rd^T R - R^T Rd); att_err = (-S[1, 2], S[0, 2], -S[0, 1])
    s12 = s02 = s01 = 0.0
    for a in range(3):
        s12 += Rd[a, 1] * R[a, 2] - R[a, 1] * Rd[a, 2]
        s02 += Rd[a, 0] * R[a, 2] - R[a, 0] * Rd[a, 2]
        s01 += Rd[a, 0] * R[a, 1] - R[a, 0] * Rd[a, 1]
    e0, e1, e2 = -0.5 * s12, 0.5 * s02, -0.5 * s01
    kp_att = cp[KP_ATT]
    m0, m1, m2 = -kp_att * e0 - kd_att * wx, -kp_att * e1 - kd_att * wy, -kp_att * e2 - kd_att * wz
    Iwx = inertia[0, 0] * wx + inertia[0, 1] * wy + inertia[0, 2] * wz
    Iwy = inertia[1, 0] * wx + inertia[1, 1] * wy + inertia[1, 2] * wz
    Iwz = inertia[2, 0] * wx + inertia[2, 1] * wy + inertia[2, 2] * wz
    u20 = inertia[0, 0] * m0 + inertia[0, 1] * m1 + inertia[0, 2] * m2 + (wy * Iwz - wz * Iwy)
    u21 = inertia[1, 0] * m0 + inertia[1, 1] * m1 + inertia[1, 2] * m2 + (wz * Iwx - wx * Iwz)
    u22 = inertia[2, 0] * m0 + inertia[2, 1] * m1 + inertia[2, 2] * m2 + (wx * Iwy - wy * Iwx)
    k_eta = cp[CK_ETA]
    for r in range(4):
        f = (TM_to_f[r, 0] * u1 + TM_to_f[r, 1] * u20 + TM_to_f[r, 2] * u21 + TM_to_f[r, 3] * u22) / k_eta
        cmd[r] = math.copysign(math.sqrt(abs(f)), f) if f != 0.0 else 0.0


@_jit
def advance(t, flat, wff, aff, mav_of, state, integ, last_t, mass, wind, nominal_mass, vp, cp, inertia, inv_inertia,
            rotor_pos, rotor_dir, TM_to_f, speed_range, mode, h, substeps, max_speed, max_error, X, V, lost):
    """Fly B MAV-flights on from t[0] to t[-1], each from the state it holds; positions X and
    velocities V (m - 1, B, 3) at t[1:] filled in place, and the state updated.

    t (m,) s; flat (5, m, n, 3): the references' x, x_dot, x_ddot, x_dddot, x_ddddot;
    wff, aff (m, n, 3): their body rates and angular accelerations; mav_of (B,): the column
    row b flies; state (B, 20): each MAV-flight's vehicle state (:data:`_X`, ...), integ (B, 3)
    and last_t (B,): its controller's integral and the time of its last call (nan before the
    first); mass (B,) kg, true; wind (m - 1, B, 3) m/s over each step; nominal_mass kg, what
    the controller believes; vp, cp: see :func:`_s_dot`, :func:`_control`; speed_range (2,)
    rad/s, the motors'; mode: PLAIN, FEEDFORWARD or INTEGRAL; h s, the RK4 step; substeps: RK4
    steps per control step. A MAV-flight faster than max_speed m/s, or max_error m off its
    reference, or non-finite, is lost (RotorPy's safety exits): lost (B,), inf while in
    control, gets the time, and its state is held where it was (at rest) from then on.
    """
    m, B = t.shape[0], state.shape[0]
    lo, hi = speed_range[0], speed_range[1]
    s = np.empty(20)
    y = np.empty(20)
    k1, k2, k3, k4 = np.empty(20), np.empty(20), np.empty(20), np.empty(20)
    cmd = np.empty(4)
    ref = np.empty((5, 3))
    R, Rd = np.empty((3, 3)), np.empty((3, 3))
    held = np.empty(3)
    for b in range(B):
        i = mav_of[b]
        s[:] = state[b]
        k = 0
        while k < m - 1 and not math.isfinite(lost[b]):
            for d in range(5):
                ref[d] = flat[d, k, i]
            for e in range(3):
                held[e] = s[_X + e]
            _control(t[k], s, ref, wff[k, i], aff[k, i], nominal_mass, cp, inertia, TM_to_f, mode, integ[b],
                     last_t[b:b + 1], R, Rd, cmd)
            for r in range(4):
                cmd[r] = min(max(cmd[r], lo), hi)
            s[_WIND:_WIND + 3] = wind[k, b]
            for _ in range(substeps):
                _s_dot(s, cmd, mass[b], vp, inertia, inv_inertia, rotor_pos, rotor_dir, R, k1)
                for e in range(20):
                    y[e] = s[e] + 0.5 * h * k1[e]
                _s_dot(y, cmd, mass[b], vp, inertia, inv_inertia, rotor_pos, rotor_dir, R, k2)
                for e in range(20):
                    y[e] = s[e] + 0.5 * h * k2[e]
                _s_dot(y, cmd, mass[b], vp, inertia, inv_inertia, rotor_pos, rotor_dir, R, k3)
                for e in range(20):
                    y[e] = s[e] + h * k3[e]
                _s_dot(y, cmd, mass[b], vp, inertia, inv_inertia, rotor_pos, rotor_dir, R, k4)
                for e in range(20):
                    s[e] = s[e] + h / 6.0 * (k1[e] + 2.0 * k2[e] + 2.0 * k3[e] + k4[e])
                qn = math.sqrt(s[_Q] ** 2 + s[_Q + 1] ** 2 + s[_Q + 2] ** 2 + s[_Q + 3] ** 2)
                for e in range(4):
                    s[_Q + e] /= qn
                    s[_ROT + e] = min(max(s[_ROT + e], lo), hi)
            ok = True
            for e in range(3):
                xe, ve = s[_X + e], s[_V + e]
                if not (math.isfinite(xe) and math.isfinite(ve) and abs(ve) <= max_speed
                        and abs(xe - flat[0, k + 1, i, e]) <= max_error):
                    ok = False
            if not ok:  # held where it was before the step, at rest
                lost[b] = t[k + 1]
                s[_X:_X + 3] = held
                s[_V:_V + 3] = 0.0
                break
            X[k, b] = s[_X:_X + 3]
            V[k, b] = s[_V:_V + 3]
            k += 1
        for j in range(k, m - 1):  # lost: held
            X[j, b] = s[_X:_X + 3]
            V[j, b] = 0.0
        state[b] = s
