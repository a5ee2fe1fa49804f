"""RotorPy's SE(3) controller given the whole reference, and integral action for wind.

RotorPy's ``SE3Control`` (Lee, Leok and McClamroch, CDC 2010) uses the reference's position,
velocity and acceleration only: its desired body rate is the yaw rate alone ("this is
oversimplified", says its source), so every turn of the thrust direction is resisted by the
rate damping (``kd_att`` 57 1/s), and it does not know the rotor drag, which at airspeed v
pulls the crazyflie back by about 3.7 cm per m/s (``4 k_d w_hover v / (m kp_pos)``). Here
the controller is RotorPy's own, subclassed, not forked; what changes is what it is fed:

- ``feedforward``: the rotor and frame drag at the *reference* velocity (the controller
  believes the air is calm; it cannot see the wind) is added to the reference
  acceleration; the body rate and angular acceleration that the reference's jerk and snap
  demand of the thrust direction (differential flatness, Mellinger and Kumar, ICRA 2011)
  are passed as the desired rates by shifting the measured rate the base law sees:
  ``w_err = w - w_ff - alpha_ff / kd_att``, so its rate term ``-kd_att w_err`` carries
  ``kd_att w_ff + alpha_ff``. The gyroscopic term ``w x I w`` is then evaluated at the
  shifted rate: below 1e-7 N m for the crazyflie at the rates these plans demand.
- ``integral`` (:class:`Integral`): the position error's integral, per axis, enters the
  reference acceleration as ``-ki * integral``; anti-windup by clamping the integral so
  that this term stays within ``limit`` m/s^2 (conditional integration: it does not grow
  past the clamp), and by not integrating while the error exceeds ``window`` m (a start
  error or a lost MAV is a transient, not a steady force). With RotorPy's gains
  ``kp = (6.5, 6.5, 15)``, ``kd = (4, 4, 9)`` the closed loop ``s^3 + kd s^2 + kp s + ki``
  is stable for ``ki < kd kp``; the default ``ki = (3, 3, 9)`` leaves steady forces
  (constant wind, a mass error) a decay time of about 2 s.

Imported only by :mod:`swarmpath.simulation.rotorpy_adapter` (it imports RotorPy, and for
:func:`batched_controller` torch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rotorpy.controllers.quadrotor_control import SE3Control
from scipy.spatial.transform import Rotation

G = 9.81


@dataclass(frozen=True)
class Integral:
    """Integral action of :class:`TrackingControl`.

    ki (3,), 1/s^3 per axis (x, y, z); limit, m/s^2, largest acceleration the integral
    may command per axis (anti-windup clamp); window, m, no integration while the
    position error is larger.
    """

    ki: tuple[float, float, float] = (3.0, 3.0, 9.0)
    limit: float = 3.0
    window: float = 0.5


def thrust_rates(acc: np.ndarray, jerk: np.ndarray, snap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame angular velocity and acceleration (..., 3) that turn the thrust direction
    along a reference with acceleration, jerk and snap (..., 3) (m/s^2, m/s^3, m/s^4).

    The mass-normalised thrust is ``a = acc + g e3 = c z``; then ``c' = z.j``,
    ``z' = (j - c' z) / c``, ``c'' = z.s + c |z'|^2``, ``z'' = (s - c'' z - 2 c' z') / c``,
    and (no yaw motion) ``w = z x z'``, ``alpha = z x z''``.

    >>> w, alpha = thrust_rates(np.zeros(3), np.array([9.81, 0.0, 0.0]), np.zeros(3))
    >>> np.round(w, 6).tolist()  # pitching forwards at 1 rad/s
    [0.0, 1.0, 0.0]
    """
    a = acc + np.array([0.0, 0.0, G])
    c = np.linalg.norm(a, axis=-1, keepdims=True)
    z = a / c
    c1 = (z * jerk).sum(-1, keepdims=True)
    z1 = (jerk - c1 * z) / c
    c2 = (z * snap).sum(-1, keepdims=True) + c * (z1 * z1).sum(-1, keepdims=True)
    z2 = (snap - c2 * z - 2 * c1 * z1) / c
    return np.cross(z, z1), np.cross(z, z2)


class TrackingControl(SE3Control):
    """RotorPy's ``SE3Control`` with drag and jerk/snap feed-forward and optional integral action.

    Parameters
    ----------
    quad_params : RotorPy's vehicle parameter dict (the nominal vehicle)
    feedforward : bool, feed drag, body rates and angular accelerations (module docstring)
    integral : Integral or None

    One instance per MAV-flight: the integral is state (``update`` must be called with
    increasing t).
    """

    def __init__(self, quad_params: dict, *, feedforward: bool = True, integral: Integral | None = None):
        super().__init__(quad_params)
        self.feedforward, self.integral = feedforward, integral
        self.rotor_drag = np.array([self.k_d, self.k_d, self.k_z])
        self.frame_drag = np.array([self.c_Dx, self.c_Dy, self.c_Dz])
        self._sum = np.zeros(3)
        self._t = None

    def update(self, t, state, flat_output):
        ref = dict(flat_output)
        acc = np.array(flat_output["x_ddot"], dtype=float)
        if self.integral is not None:
            acc = acc - self._integrate(t, state["x"] - flat_output["x"])
        if self.feedforward:
            R = Rotation.from_quat(state["q"]).as_matrix()
            v = R.T @ flat_output["x_dot"]  # reference airspeed in the body frame, calm air
            drag = np.sum(state["rotor_speeds"]) * self.rotor_drag * v + np.linalg.norm(v) * self.frame_drag * v
            acc = acc + R @ drag / self.mass
            w, alpha = thrust_rates(flat_output["x_ddot"], flat_output["x_dddot"], flat_output["x_ddddot"])
            state = dict(state, w=state["w"] - R.T @ (w + alpha / self.kd_att))
        ref["x_ddot"] = acc
        return super().update(t, state, ref)

    def _integrate(self, t, error: np.ndarray) -> np.ndarray:
        """The integral's acceleration (3,), m/s^2, after the step from the last call to t."""
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        I = self.integral
        ki = np.asarray(I.ki, dtype=float)
        if np.abs(error).max() <= I.window:
            self._sum = np.clip(self._sum + error * dt, -I.limit / ki, I.limit / ki)
        return ki * self._sum


def batched_controller(nominal_params, B: int, device, *, feedforward: bool = True, integral: Integral | None = None):
    """The batched (torch) counterpart of :class:`TrackingControl`: a ``BatchedSE3Control``
    subclass instance for B MAV-flights, the same feed-forward and integral laws."""
    import torch
    import roma
    from rotorpy.controllers.quadrotor_control import BatchedSE3Control

    class BatchedTrackingControl(BatchedSE3Control):
        def __init__(self):
            super().__init__(nominal_params, B, device)
            p = nominal_params
            self.rotor_drag = torch.stack([p.rotor_drag_matrix[:, 0, 0], p.rotor_drag_matrix[:, 1, 1],
                                           p.rotor_drag_matrix[:, 2, 2]], dim=-1).double()
            self.frame_drag = torch.stack([p.drag_matrix[:, 0, 0], p.drag_matrix[:, 1, 1],
                                           p.drag_matrix[:, 2, 2]], dim=-1).double()
            self._sum = torch.zeros(B, 3, dtype=torch.double)
            self._t = None
            if integral is not None:
                self._ki = torch.tensor(integral.ki, dtype=torch.double)

        def update(self, t, states, flat_outputs, idxs=None):
            ref = dict(flat_outputs)
            acc = flat_outputs["x_ddot"].double()
            if integral is not None:
                error = states["x"].double() - flat_outputs["x"].double()
                dt = 0.0 if self._t is None else t - self._t
                self._t = t
                inside = (error.abs().max(dim=-1, keepdim=True).values <= integral.window).double()
                bound = integral.limit / self._ki
                self._sum = torch.clamp(self._sum + inside * error * dt, -bound, bound)
                acc = acc - self._ki * self._sum
            if feedforward:
                R = roma.unitquat_to_rotmat(states["q"]).double()
                v = (R.transpose(-1, -2) @ flat_outputs["x_dot"].double().unsqueeze(-1)).squeeze(-1)
                speeds = states["rotor_speeds"].double().sum(dim=-1, keepdim=True)
                drag = speeds * self.rotor_drag * v + v.norm(dim=-1, keepdim=True) * self.frame_drag * v
                acc = acc + (R @ drag.unsqueeze(-1)).squeeze(-1) / self.params.mass
                w, alpha = thrust_rates(flat_outputs["x_ddot"].numpy(), flat_outputs["x_dddot"].numpy(),
                                        flat_outputs["x_ddddot"].numpy())
                shift = torch.from_numpy(w) + torch.from_numpy(alpha) / self.kd_att
                body = (R.transpose(-1, -2) @ shift.unsqueeze(-1)).squeeze(-1)
                states = dict(states, w=states["w"].double() - body)
            ref["x_ddot"] = acc
            return super().update(t, states, ref, idxs)

    return BatchedTrackingControl()
