"""The simulation's option names, importable without SciPy's integrators or RotorPy (the
command line's choices are built from them at every start)."""

VEHICLES = ("crazyflie", "hummingbird")
ENGINES = ("auto", "compiled", "per-mav", "batched")
#: plain: RotorPy's SE3Control fed position, velocity and acceleration (RotorPy's own use);
#: feedforward: also drag, and body rates and angular accelerations from jerk and snap;
#: integral: feedforward plus integral action with anti-windup (the default).
CONTROLLERS = ("plain", "feedforward", "integral")
