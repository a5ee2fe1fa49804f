"""The module that imports RotorPy (and torch; with control.py, which it imports lazily): vehicles, winds, engines.

Every engine flies RotorPy's quadrotor model (``Multirotor``: rigid body, first-order motor
lag, rotor drag and induced inflow, aerodynamic drag) with RotorPy's geometric SE(3)
controller (Lee, Leok and McClamroch, CDC 2010), commanding motor speeds. They differ in
how the work is laid out:

- ``per-mav``: one ``Multirotor`` and one ``SE3Control`` per MAV, each stepped by its
  own loop (MAVs do not interact, so each flies its whole mission in turn). RotorPy's
  default integrator (``solve_ivp`` RK45) costs 8 evaluations of the dynamics per step;
  a classic fourth-order Runge-Kutta step, handed to ``solve_ivp`` through RotorPy's
  ``integrator_kwargs`` as a one-step ``OdeSolver``, costs 4 and tracks the tight
  RK45 solution within 1e-7 m for the crazyflie at 100 Hz. The reference: RotorPy's own
  code runs every step.
- ``batched``: one ``BatchedMultirotor`` and one ``BatchedSE3Control`` for every MAV of
  every Monte Carlo run at once (torch on the CPU, RotorPy's ``rk4`` integrator, the
  same classic RK4 step), so both engines solve the same discrete system and agree to
  round-off.
- ``compiled`` (``auto``): the same equations and the same RK4 step compiled with Numba
  (:mod:`swarmpath.simulation.kernels`), every constant read off RotorPy's ``Multirotor``
  and ``SE3Control`` here; it agrees with ``per-mav`` to round-off (1e-14 m) at about
  1 us per MAV-step, some 10 to 50 times less than the batched engine's best (thousands of
  MAV-flights per batch) and 500 times less than ``per-mav`` (benchmarks/bench_robust.py).
  Resumable as the others (:class:`CompiledStepper`, one kernel for whole flights and
  chunks), so missions step in it too.

The controller (``CONTROLLERS``: RotorPy's ``SE3Control`` as it is, ``plain``, or fed the
whole reference, ``feedforward``, plus integral action, ``integral``; see
:mod:`swarmpath.simulation.control`) always gets the nominal vehicle parameters; the
vehicle model gets the true (disturbed) mass. The control is held over a simulation step (100 Hz, RotorPy's
default rate); the hummingbird's motors (5 ms time constant) need two RK4 sub-steps per
control step to be integrated accurately (6e-5 m from tight RK45 instead of 4e-3 m).
"""

from __future__ import annotations

import contextlib
import copy
import importlib
import importlib.util
import sys
from dataclasses import dataclass

import numpy as np
from scipy.integrate import OdeSolver

from swarmpath.errors import SwarmpathError
from swarmpath.simulation.options import CONTROLLERS, ENGINES, VEHICLES

#: RK4 sub-steps per control step, by vehicle (see the module docstring).
SUBSTEPS = {"crazyflie": 1, "hummingbird": 2}
DEFAULT_CONTROLLER = "integral"
#: RotorPy declares a vehicle out of control beyond these (simulate.py's safety exits).
MAX_SPEED = 100.0  # m/s
MAX_POSITION_ERROR = 20.0  # m
#: torch intra-op threads for the batched engine: its tensors are small (B x 3), so a
#: second thread costs more in synchronisation than it gains (measured), and leaves
#: the other core to a second worker.
BATCH_THREADS = 1

_INSTALL = "pip install 'swarmpath[simulation]' (rotorpy==3.0.0)"
_INSTALL_BATCHED = "pip install 'swarmpath[simulation-batched]' (torch==2.13.0, torchdiffeq==0.2.5, roma==1.8.0)"


#: RotorPy's modules used here; each imports torch (in a ``try``) when it is installed
_ROTORPY = ("rotorpy.controllers.quadrotor_control", "rotorpy.vehicles.multirotor", "rotorpy.wind.default_winds")
_TORCH = ("torch", "torchdiffeq", "roma")


def require_rotorpy(*, batched: bool = False):
    """RotorPy's modules used here, or a SwarmpathError telling how to install it.

    Importing torch costs a process 2.6 s alone and 17 s under load (measured at load 15,
    against 2.6 s for RotorPy without it), and only the batched engine uses it: RotorPy's
    modules are imported with torch hidden unless it is already there, and imported again
    with it for the batched engine (``batched``), which fills in the names they lacked.
    """
    try:
        if batched:
            for name in _ROTORPY:
                if name in sys.modules and "torch" not in vars(sys.modules[name]):
                    importlib.reload(sys.modules[name])
        with _hidden(_TORCH if "torch" not in sys.modules and not batched else ()):
            from rotorpy.controllers.quadrotor_control import SE3Control
            from rotorpy.vehicles.multirotor import Multirotor
            from rotorpy.wind.default_winds import ConstantWind, SinusoidWind
    except ImportError as exc:
        raise SwarmpathError(f"simulation needs RotorPy ({exc.name or exc} is missing): {_INSTALL}") from None
    return Multirotor, SE3Control, ConstantWind, SinusoidWind


@contextlib.contextmanager
def _hidden(names: tuple[str, ...]):
    """Within: ``import`` of these modules fails (they are not installed, as far as it knows)."""
    for name in names:
        sys.modules[name] = None
    try:
        yield
    finally:
        for name in names:
            del sys.modules[name]


def has_batched() -> bool:
    """Whether the batched engine's extras (torch, torchdiffeq, roma) are installed."""
    return all(importlib.util.find_spec(m) is not None for m in ("torch", "torchdiffeq", "roma"))


def choose_engine(engine: str) -> str:
    """The engine that ``engine`` ('auto', 'compiled', 'per-mav', 'batched') means: 'auto' is 'compiled'."""
    if engine not in ENGINES:
        raise SwarmpathError(f"engine must be one of {', '.join(ENGINES)} (got {engine!r})")
    if engine == "batched" and not has_batched():
        raise SwarmpathError(f"the batched engine needs torch, torchdiffeq and roma: {_INSTALL_BATCHED}")
    return "compiled" if engine == "auto" else engine


def vehicle_params(vehicle: str) -> dict:
    """A deep copy of RotorPy's parameter dict for ``vehicle`` ('crazyflie' | 'hummingbird')."""
    require_rotorpy()
    if vehicle == "crazyflie":
        from rotorpy.vehicles.crazyflie_params import quad_params
    elif vehicle == "hummingbird":
        from rotorpy.vehicles.hummingbird_params import quad_params
    else:
        raise SwarmpathError(f"vehicle must be one of {', '.join(VEHICLES)} (got {vehicle!r})")
    return copy.deepcopy(quad_params)


def wind_series(disturbance, t: np.ndarray, phases: np.ndarray) -> np.ndarray:
    """The wind (m, k, 3), m/s, at times t (m,) for k MAVs with gust phases (k,) s.

    RotorPy's ConstantWind plus one SinusoidWind per MAV (its own phase). These winds
    depend on time only, so each is evaluated once over the whole time grid (their
    ``update`` broadcasts over an array of times) and handed to both engines.
    """
    _, _, ConstantWind, SinusoidWind = require_rotorpy()
    wx, wy = disturbance.wind
    constant = np.asarray(ConstantWind(wx, wy, 0.0).update(0.0, None), dtype=float)
    ax, ay = disturbance.gust
    f = disturbance.gust_frequency
    out = np.empty((t.shape[0], len(phases), 3))
    for i, p in enumerate(phases):
        gust = SinusoidWind(amplitudes=np.array([ax, ay, 0.0]), frequencies=np.array([f, f, f]),
                            phase=np.array([p, p, p]))
        out[:, i] = np.asarray(gust.update(t, None), dtype=float).T + constant
    return out


class RK4Step(OdeSolver):
    """One classic fourth-order Runge-Kutta step over the whole interval ``solve_ivp`` asks for.

    Passed as ``integrator_kwargs={'method': RK4Step}`` to RotorPy's ``Multirotor``, so
    ``Multirotor.step(state, control, h)`` advances RotorPy's own dynamics by one RK4 step
    of size h, as ``BatchedMultirotor(integrator='rk4')`` does.
    """

    def __init__(self, fun, t0, y0, t_bound, vectorized=False, **extraneous):
        super().__init__(fun, t0, y0, t_bound, vectorized)

    def _step_impl(self):
        t, y, f = self.t, self.y, self.fun
        h = self.t_bound - t
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        self.y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.t = t + h
        return True, None

    # No dense output: RotorPy's step asks solve_ivp for the end point only.


@dataclass(frozen=True)
class Mission:
    """What the engines fly: B = R * n MAV-flights (row b is MAV ``b % n`` of run ``b // n``).

    t (m,) s, shared time grid, dt apart; flat: dict of (m, n, 3) flat outputs x, x_dot,
    x_ddot, x_dddot, x_ddddot (m, m/s, ...; yaw held at 0); start (B, 3) m, true start
    positions; mass_factor (B,), true over nominal mass; wind (m, B, 3) m/s; vehicle name;
    controller, one of ``CONTROLLERS``; rates, :func:`feedforward_rates` of flat when
    known (the compiled engine's feed-forward; made when None).
    """

    t: np.ndarray
    flat: dict
    start: np.ndarray
    mass_factor: np.ndarray
    wind: np.ndarray
    vehicle: str
    controller: str = DEFAULT_CONTROLLER
    rates: tuple | None = None

    @property
    def n(self) -> int:
        return int(self.flat["x"].shape[1])

    @property
    def B(self) -> int:
        return int(self.start.shape[0])

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


@dataclass(frozen=True)
class Flown:
    """Engine output: positions and velocities (m, B, 3) at the mission's times, and the
    time each MAV-flight lost control (B,), inf where it never did (its state is held
    at the last sample before that)."""

    positions: np.ndarray
    velocities: np.ndarray
    lost_at: np.ndarray


FLAT_KEYS = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")


def _initial_state(params: dict, x0: np.ndarray) -> dict:
    hover = np.sqrt(params["mass"] * 9.81 / (params["num_rotors"] * params["k_eta"]))
    return {
        "x": np.array(x0, dtype=float),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(params["num_rotors"], hover),
    }


def check_controller(controller: str) -> str:
    if controller not in CONTROLLERS:
        raise SwarmpathError(f"controller must be one of {', '.join(CONTROLLERS)} (got {controller!r})")
    return controller


def make_controller(controller: str, nominal: dict):
    """A fresh controller of kind ``controller`` for one MAV-flight (the integral is state)."""
    require_rotorpy()
    from swarmpath.simulation.control import Integral, TrackingControl

    check_controller(controller)
    return TrackingControl(nominal, feedforward=controller != "plain",
                           integral=Integral() if controller == "integral" else None)


def fly_per_mav(mission: Mission, *, mavs: np.ndarray | None = None) -> Flown:
    """Fly the MAV-flights ``mavs`` (default all B) one after another; see the module docstring."""
    mavs = np.arange(mission.B) if mavs is None else np.asarray(mavs)
    stepper = PerMAVStepper(mission.vehicle, mission.controller, mission.start[mavs], mission.mass_factor[mavs],
                            dt=mission.dt)
    X, V = stepper.advance(mission.t, mission.flat, mission.wind[:, mavs], columns=mavs % mission.n)
    start = mission.start[mavs]
    return Flown(np.concatenate([start[None], X]), np.concatenate([np.zeros_like(start)[None], V]), stepper.lost_at)


class PerMAVStepper:
    """B MAV-flights of RotorPy's ``Multirotor``, each stepped by its own Python loop, that can
    be flown on chunk by chunk (a mission re-plans between chunks): every MAV's vehicle and
    controller state is kept between calls of :meth:`advance`.

    vehicle, controller: as :class:`Mission`; start (B, 3) m; mass_factor (B,); dt, the step, s
    (the chunks' times are its multiples). ``lost_at``
    (B,) s: when each left the safe envelope (inf while in control); a lost MAV is no
    longer stepped, its state held.
    """

    def __init__(self, vehicle: str, controller: str, start: np.ndarray, mass_factor: np.ndarray, *, dt: float):
        Multirotor, SE3Control, _, _ = require_rotorpy()
        self.dt = float(dt)
        self.nominal = vehicle_params(vehicle)
        self.substeps = SUBSTEPS[vehicle]
        plain = SE3Control(self.nominal) if controller == "plain" else None  # stateless: serves every MAV
        self.vehicles, self.states, self.controllers = [], [], []
        for b in range(len(start)):
            params = copy.deepcopy(self.nominal)
            params["mass"] = self.nominal["mass"] * float(mass_factor[b])
            state = _initial_state(params, start[b])
            self.vehicles.append(Multirotor(params, state, control_abstraction="cmd_motor_speeds", aero=True,
                                            integrator_kwargs={"method": RK4Step}))
            self.states.append(state)
            self.controllers.append(plain or make_controller(controller, self.nominal))
        self.lost_at = np.full(len(start), np.inf)

    @property
    def B(self) -> int:
        return len(self.states)

    def advance(self, t: np.ndarray, flat: dict, wind: np.ndarray,
                columns: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Fly from t[0] to t[-1] (k + 1 times, dt apart): flat outputs (k + 1, B, 3) at t (or
        (k + 1, n, 3), MAV-flight b following column ``columns[b]``), winds (k, B, 3) over each
        step; returns positions and velocities (k, B, 3) at t[1:]."""
        columns = np.arange(self.B) if columns is None else np.asarray(columns)
        k = t.shape[0] - 1
        h = self.dt / self.substeps
        X = np.empty((k, self.B, 3))
        V = np.empty((k, self.B, 3))
        yaw = {"yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}
        for b in range(self.B):
            state, vehicle, controller = self.states[b], self.vehicles[b], self.controllers[b]
            flats = [flat[key][:, columns[b]] for key in FLAT_KEYS]
            x, v = state["x"], state["v"]
            for j in range(k):
                if np.isfinite(self.lost_at[b]):
                    X[j:, b], V[j:, b] = x, 0.0
                    break
                ref = dict(zip(FLAT_KEYS, (a[j] for a in flats)), **yaw)
                try:
                    control = controller.update(t[j], state, ref)
                    state["wind"] = wind[j, b]
                    for _ in range(self.substeps):
                        state = vehicle.step(state, control, h)
                    ok = _in_control(state["x"], state["v"], flats[0][j + 1])
                except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                    ok = False
                if not ok:
                    self.lost_at[b] = t[j + 1]
                    X[j:, b], V[j:, b] = x, 0.0
                    break
                x, v = state["x"], state["v"]
                X[j, b], V[j, b] = x, v
            self.states[b] = state if np.isinf(self.lost_at[b]) else {**state, "x": x, "v": np.zeros(3)}
        return X, V


def _in_control(x, v, planned) -> bool:
    return bool(np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.abs(v).max() <= MAX_SPEED
                and np.abs(x - planned).max() <= MAX_POSITION_ERROR)


def fly_per_mav_parallel(mission: Mission, workers: int) -> Flown:
    """:func:`fly_per_mav` with the MAV-flights split over ``workers`` processes.

    The processes are forked, so they inherit the mission instead of receiving a pickled
    copy (tens of MB for 50 MAVs); only the flown arrays travel back.
    """
    if workers <= 1 or mission.B == 1:
        return fly_per_mav(mission)
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    chunks = [c for c in np.array_split(np.arange(mission.B), min(workers, mission.B)) if c.size]
    context = multiprocessing.get_context("fork")
    _FORKED["mission"] = mission
    try:
        with ProcessPoolExecutor(max_workers=len(chunks), mp_context=context) as pool:
            parts = list(pool.map(_fly_chunk, chunks))
    finally:
        _FORKED.clear()
    return Flown(np.concatenate([p.positions for p in parts], axis=1),
                 np.concatenate([p.velocities for p in parts], axis=1),
                 np.concatenate([p.lost_at for p in parts]))


#: Hand-over to forked workers only: set just before the fork, cleared right after.
_FORKED: dict = {}


def _fly_chunk(mavs: np.ndarray) -> Flown:
    return fly_per_mav(_FORKED["mission"], mavs=mavs)


def fly_batched(mission: Mission, *, threads: int | None = None) -> Flown:
    """Fly all B MAV-flights at once with RotorPy's BatchedMultirotor and BatchedSE3Control.

    threads: torch intra-op threads for this call (restored after); default BATCH_THREADS.
    """
    stepper = BatchedStepper(mission.vehicle, mission.controller, mission.start, mission.mass_factor, dt=mission.dt,
                             threads=threads)
    X, V = stepper.advance(mission.t, mission.flat, mission.wind,
                           columns=np.tile(np.arange(mission.n), mission.B // mission.n))
    return Flown(np.concatenate([mission.start[None], X]),
                 np.concatenate([np.zeros_like(mission.start)[None], V]), stepper.lost_at)


class BatchedStepper:
    """B MAV-flights in one RotorPy ``BatchedMultirotor`` and ``BatchedSE3Control`` (torch on the
    CPU), resumable as :class:`PerMAVStepper` (same arguments and ``advance``); ``threads``:
    torch intra-op threads while stepping (restored after), default BATCH_THREADS."""

    def __init__(self, vehicle: str, controller: str, start: np.ndarray, mass_factor: np.ndarray, *, dt: float,
                 threads: int | None = None):
        self.dt = float(dt)
        choose_engine("batched")  # a clear error when the extras are missing
        require_rotorpy(batched=True)
        import torch
        from rotorpy.controllers.quadrotor_control import BatchedSE3Control
        from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams

        self.torch, self.threads = torch, threads or BATCH_THREADS
        B = len(start)
        device = torch.device("cpu")
        nominal = vehicle_params(vehicle)
        true = []
        for b in range(B):
            p = copy.deepcopy(nominal)
            p["mass"] = nominal["mass"] * float(mass_factor[b])
            true.append(p)
        with self._threads(), torch.inference_mode():
            true_params = BatchedMultirotorParams(true, B, device)
            nominal_params = BatchedMultirotorParams([nominal] * B, B, device)  # what the controller believes
            states = [_initial_state(p, x0) for p, x0 in zip(true, start)]
            self.state = {k: torch.from_numpy(np.stack([s[k] for s in states])).double() for k in states[0]}
            self.vehicle = BatchedMultirotor(true_params, B, self.state, device, control_abstraction="cmd_motor_speeds",
                                             aero=True, integrator="rk4")
            if controller == "plain":
                self.controller = BatchedSE3Control(nominal_params, B, device)
            else:
                from swarmpath.simulation.control import Integral, batched_controller

                self.controller = batched_controller(nominal_params, B, device,
                                                     integral=Integral() if controller == "integral" else None)
            # RotorPy indexes every parameter with ``idxs`` many times per step; given none it makes
            # a Python list of all B, which torch converts to a tensor at each use. One index tensor
            # selects the same rows (same numbers) at half the cost per step for 100 flights.
            self.every = torch.arange(B)
            self.zeros = torch.zeros(B, dtype=torch.double)
        self.substeps = SUBSTEPS[vehicle]
        self.lost_at = np.full(B, np.inf)
        self._held = np.asarray(start, dtype=float).copy()

    @property
    def B(self) -> int:
        return int(self.lost_at.shape[0])

    def _threads(self):
        import contextlib

        torch = self.torch

        @contextlib.contextmanager
        def scope():
            previous = torch.get_num_threads()
            torch.set_num_threads(self.threads)
            try:
                yield
            finally:
                torch.set_num_threads(previous)

        return scope()

    def advance(self, t: np.ndarray, flat: dict, wind: np.ndarray,
                columns: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`PerMAVStepper.advance`."""
        torch = self.torch
        columns = np.arange(self.B) if columns is None else np.asarray(columns)
        k = t.shape[0] - 1
        h = self.dt / self.substeps
        X = np.empty((k, self.B, 3))
        V = np.empty((k, self.B, 3))
        with self._threads(), torch.inference_mode():  # no autograd bookkeeping per operation (same numbers)
            wind = torch.from_numpy(np.ascontiguousarray(wind))  # (k, B, 3)
            flats = [flat[key] for key in FLAT_KEYS]
            state = self.state
            for j in range(k):
                ref = {key: torch.from_numpy(a[j][columns]) for key, a in zip(FLAT_KEYS, flats)}
                ref.update(yaw=self.zeros, yaw_dot=self.zeros, yaw_ddot=self.zeros)
                control = self.controller.update(t[j], state, ref, self.every)
                state["wind"] = wind[j]
                for _ in range(self.substeps):
                    state = self.vehicle.step(state, control, h, self.every)
                X[j], V[j] = state["x"].numpy(), state["v"].numpy()
            self.state = state
        return self._hold_lost(X, V, t, flat["x"][:, columns])

    def _hold_lost(self, X: np.ndarray, V: np.ndarray, t: np.ndarray, planned: np.ndarray):
        """Find the first sample out of control per MAV-flight and hold the state before it."""
        flown = _hold_lost(np.concatenate([self._held[None], X]), np.concatenate([np.zeros_like(X[:1]), V]), t,
                           planned, self.lost_at)
        self.lost_at = flown.lost_at
        self._held = flown.positions[-1].copy()
        return flown.positions[1:], flown.velocities[1:]


def feedforward_rates(flat: dict) -> tuple[np.ndarray, np.ndarray]:
    """The world-frame body rates and angular accelerations (m, n, 3) the flat outputs'
    jerk and snap demand (``control.thrust_rates``), which the controllers feed forward."""
    require_rotorpy()
    from swarmpath.simulation.control import thrust_rates

    return thrust_rates(flat["x_ddot"], flat["x_dddot"], flat["x_ddddot"])


def fly_compiled(mission: Mission) -> Flown:
    """Fly all B MAV-flights with the compiled engine (:mod:`swarmpath.simulation.kernels`) in one go."""
    stepper = CompiledStepper(mission.vehicle, mission.controller, mission.start, mission.mass_factor, dt=mission.dt)
    X, V = stepper.advance(mission.t, mission.flat, mission.wind[:-1], columns=np.arange(mission.B) % mission.n,
                           rates=mission.rates)
    return Flown(np.concatenate([mission.start[None], X]),
                 np.concatenate([np.zeros_like(mission.start)[None], V]), stepper.lost_at)


class CompiledStepper:
    """B MAV-flights in the compiled engine (:func:`swarmpath.simulation.kernels.advance`:
    RotorPy's model and controller, each constant read off RotorPy's own objects here),
    resumable as :class:`PerMAVStepper` (same arguments and ``advance``): every MAV-flight's
    vehicle state (B, 20), its controller's integral and last call's time are kept between
    calls."""

    def __init__(self, vehicle: str, controller: str, start: np.ndarray, mass_factor: np.ndarray, *, dt: float):
        Multirotor, SE3Control, _, _ = require_rotorpy()
        from swarmpath.simulation import kernels
        from swarmpath.simulation.control import Integral

        nominal = vehicle_params(vehicle)
        self.dt = float(dt)
        self.substeps = SUBSTEPS[vehicle]
        if nominal.get("motor_noise_std", 0.0) != 0.0:  # RotorPy draws it from NumPy's global state
            raise SwarmpathError(f"the compiled engine flies noiseless motors; {vehicle} has motor noise")
        check_controller(controller)
        body = Multirotor(nominal, _initial_state(nominal, np.zeros(3)), control_abstraction="cmd_motor_speeds",
                          aero=True)
        law = SE3Control(nominal)
        integral = Integral()
        vp = np.array([getattr(body, name) for name in kernels.VEHICLE], dtype=float)
        cp = np.array([*law.kp_pos, *law.kd_pos, law.kp_att, law.kd_att, law.g, law.k_d, law.k_z, law.c_Dx, law.c_Dy,
                       law.c_Dz, law.k_eta, *integral.ki, integral.limit, integral.window], dtype=float)
        self.mode = {"plain": kernels.PLAIN, "feedforward": kernels.FEEDFORWARD, "integral": kernels.INTEGRAL}[controller]
        self.mass = nominal["mass"] * np.asarray(mass_factor, dtype=float)
        #: the kernel's constants after the wind: nominal mass, vp, cp, inertia, its inverse,
        #: rotor positions and directions, TM_to_f, the motors' speed range
        self._constants = (float(law.mass), vp, cp, body.inertia.astype(float), body.inv_inertia.astype(float),
                           body.rotor_geometry.astype(float), np.asarray(body.rotor_dir, float),
                           law.TM_to_f.astype(float), np.array([body.rotor_speed_min, body.rotor_speed_max], float))
        B = len(start)
        # the start of every engine (_initial_state): at rest, level, the rotors at the true hover speed
        self.state = np.zeros((B, 20))
        self.state[:, kernels._X:kernels._X + 3] = start
        self.state[:, kernels._Q + 3] = 1.0
        self.state[:, kernels._ROT:kernels._ROT + 4] = np.sqrt(self.mass * vp[kernels.G] / (4.0 * vp[kernels.K_ETA]))[:, None]
        self.integral = np.zeros((B, 3))
        self.last_t = np.full(B, np.nan)
        self.lost_at = np.full(B, np.inf)
        self._kernels = kernels

    @property
    def B(self) -> int:
        return int(self.lost_at.shape[0])

    def advance(self, t: np.ndarray, flat: dict, wind: np.ndarray, columns: np.ndarray | None = None,
                rates: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
        """As :meth:`PerMAVStepper.advance`; rates: :func:`feedforward_rates` of flat when
        known (made when None and the controller feeds them forward)."""
        columns = np.arange(self.B) if columns is None else np.asarray(columns)
        k = t.shape[0] - 1
        ref = np.ascontiguousarray(np.stack([flat[key] for key in FLAT_KEYS]), dtype=float)
        if rates is None:
            rates = feedforward_rates(flat) if self.mode != self._kernels.PLAIN else (np.zeros(ref.shape[1:]),) * 2
        wff, aff = (np.ascontiguousarray(r, dtype=float) for r in rates)
        X, V = np.empty((k, self.B, 3)), np.empty((k, self.B, 3))
        nominal_mass, vp, cp, inertia, inv_inertia, rotor_pos, rotor_dir, TM_to_f, speeds = self._constants
        self._kernels.advance(np.asarray(t, dtype=float), ref, wff, aff, columns.astype(np.int64), self.state, self.integral,
                      self.last_t, self.mass, np.ascontiguousarray(wind[:k], dtype=float), nominal_mass, vp, cp, inertia,
                      inv_inertia, rotor_pos, rotor_dir, TM_to_f, speeds, self.mode, self.dt / self.substeps,
                      self.substeps, MAX_SPEED, MAX_POSITION_ERROR, X, V, self.lost_at)
        return X, V


def _hold_lost(X: np.ndarray, V: np.ndarray, t: np.ndarray, planned: np.ndarray,
               lost: np.ndarray | None = None) -> Flown:
    """Find the first sample out of control per MAV-flight and hold the state before it
    (``lost`` (B,): times already lost, held from the first sample on)."""
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(X).all(-1) | ~np.isfinite(V).all(-1) | (np.abs(V).max(-1) > MAX_SPEED) \
            | (np.abs(X - planned).max(-1) > MAX_POSITION_ERROR)
    lost = np.full(X.shape[1], np.inf) if lost is None else lost.copy()
    for b in np.flatnonzero(np.isfinite(lost)):
        X[1:, b], V[:, b] = X[0, b], 0.0
    bad[:, np.isfinite(lost)] = False
    for b in np.flatnonzero(bad.any(axis=0)):
        k = int(np.argmax(bad[:, b]))
        lost[b] = t[k]
        X[k:, b], V[k:, b] = X[k - 1, b], 0.0
    return Flown(X, V, lost)
