"""What the air and the hardware do to a team: wind, gusts, start errors, mass errors.

A :class:`Disturbance` is plain data (no RotorPy objects), so it can be stored with a
run, sent to a worker and drawn at random for Monte Carlo. Each field has a default
(calm air, perfect hardware) and a range; values outside the range are rejected with a
message naming the field. Both RotorPy vehicles fly through the ends of every range at
once with RotorPy's SE(3) controller without losing control (a test flies 10 m/s wind,
5 m/s gusts at 2 Hz, 0.5 m start errors and 1.6 times the nominal mass); tracking
errors there reach 0.5 m (crazyflie) and 1.1 m (hummingbird).

==================  =========  ====================  =====================================
field               default    range                 meaning
==================  =========  ====================  =====================================
wind                (0, 0)     speed 0 to 10 m/s     constant horizontal wind (wx, wy),
                                                     RotorPy's ``ConstantWind``
gust                (0, 0)     each 0 to 5 m/s       sinusoidal wind amplitudes (ax, ay),
                                                     RotorPy's ``SinusoidWind``
gust_frequency      0.2        0.01 to 2 Hz          frequency of the sinusoid
gust_spread         0.0        0 to 1                each MAV's gust phase is shifted by a
                                                     random fraction of a period drawn
                                                     uniformly in [0, gust_spread]
start_offset        0.0        0 to 0.5 m            std of each MAV's random start error
                                                     per horizontal axis
mass_error          0.0        -0.3 to 0.3           true mass = nominal * (1 + mass_error)
                                                     for every MAV; the controller keeps
                                                     the nominal mass
mass_spread         0.0        0 to 0.3              plus a per-MAV error drawn uniformly
                                                     in [-mass_spread, mass_spread]
==================  =========  ====================  =====================================

The constant wind is one field for the whole team (the MAVs fly in the same air). RotorPy's
rotor drag is linear in airspeed, so a uniform wind shifts identical MAVs alike: it eats
obstacle and bounds margins (about 0.037 m per m/s for the crazyflie), hardly the
separations. Gusts that reach the MAVs at different times (``gust_spread`` > 0: a
spatially varying gust, one RotorPy ``SinusoidWind`` per MAV with its own phase) move them
against each other and threaten separation. Start offsets, per-MAV mass errors and gust
phases are drawn from the ``rng`` given to the simulation, so a disturbance plus a seed
is a reproducible flight.

Monte Carlo draws come from named levels (:data:`LEVELS`, ``--level``): ``calm``; ``light``
(wind up to 1.5 m/s, gusts 0.5 m/s, start errors 3 cm, mass +-5 %); ``moderate`` (3 m/s,
1 m/s, 5 cm, +-10 %); ``strong`` (severity 1: 6 m/s, 2 m/s, 20 cm, +-20 %). The expert
``severity`` s in [0, 1] scales the strong level linearly.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np

from swarmpath.errors import SwarmpathError

#: Largest constant wind speed, m/s (a moderate breeze, Beaufort 4 ends at 7.9 m/s).
MAX_WIND = 10.0
#: Largest gust amplitude per axis, m/s.
MAX_GUST = 5.0
#: Gust frequencies allowed, Hz.
GUST_FREQUENCY_RANGE = (0.01, 2.0)
#: Largest standard deviation of a start error, m.
MAX_START_OFFSET = 0.5
#: Largest systematic and per-MAV mass errors, as fractions of the nominal mass.
MAX_MASS_ERROR = 0.3
MAX_MASS_SPREAD = 0.3

#: What severity 1 means for :meth:`Disturbance.draw` (severity scales each linearly).
DRAW_AT_SEVERITY_1 = {
    "wind": 6.0,  # speed, m/s, direction uniform
    "gust": 2.0,  # amplitude along a uniform direction, m/s
    "gust_spread": 1.0,
    "start_offset": 0.2,  # m
    "mass_error": 0.2,  # drawn uniformly in [-0.2, 0.2]
    "mass_spread": 0.1,
}

#: Named disturbance levels for :meth:`Disturbance.draw_level` (``--level``): the bounds of
#: each draw, as :data:`DRAW_AT_SEVERITY_1`. Wind speed up to ``wind`` m/s, gust amplitude up
#: to ``gust`` m/s, start errors of std ``start_offset`` m, a systematic mass error up to
#: +-``mass_error`` plus a per-MAV one up to +-``mass_spread``; gust phases spread by
#: ``gust_spread`` of a period. ``strong`` is severity 1; ``calm`` is still air and exact
#: hardware (every draw the same).
LEVELS = {
    "calm": None,
    "light": {"wind": 1.5, "gust": 0.5, "gust_spread": 0.25, "start_offset": 0.03, "mass_error": 0.05, "mass_spread": 0.025},
    "moderate": {"wind": 3.0, "gust": 1.0, "gust_spread": 0.5, "start_offset": 0.05, "mass_error": 0.1, "mass_spread": 0.05},
    "strong": DRAW_AT_SEVERITY_1,
}
#: The level ``run`` plans for unless told otherwise: light air (wind up to 1.5 m/s, gusts
#: 0.5 m/s, start errors 3 cm, mass +-5 %), indoors or a calm day outdoors.
DEFAULT_LEVEL = "light"


@dataclass(frozen=True)
class Disturbance:
    """One draw of the world's and the hardware's imperfections (see the module table).

    Parameters
    ----------
    wind : (wx, wy), m/s, constant horizontal wind
    gust : (ax, ay), m/s, amplitudes of ``a sin(2 pi f t)`` added to the wind
    gust_frequency : f, Hz
    gust_spread : fraction of a gust period, in [0, 1], by which MAVs' gusts may differ in phase
    start_offset : m, standard deviation of each MAV's start error per axis
    mass_error : fraction, systematic error of every MAV's mass
    mass_spread : fraction, half-width of a uniform per-MAV mass error

    Examples
    --------
    >>> Disturbance(wind=(3.0, 0.0)).wind_speed
    3.0
    >>> Disturbance(mass_error=0.5)
    Traceback (most recent call last):
    ...
    swarmpath.errors.SwarmpathError: disturbance.mass_error must be in [-0.3, 0.3] (got 0.5)
    """

    wind: tuple[float, float] = (0.0, 0.0)
    gust: tuple[float, float] = (0.0, 0.0)
    gust_frequency: float = 0.2
    gust_spread: float = 0.0
    start_offset: float = 0.0
    mass_error: float = 0.0
    mass_spread: float = 0.0

    def __post_init__(self):
        for name in ("wind", "gust"):
            value = getattr(self, name)
            try:
                pair = tuple(float(v) for v in value)
            except (TypeError, ValueError):
                raise _bad(name, f"must be a pair of numbers (got {value!r})") from None
            if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
                raise _bad(name, f"must be a pair of finite numbers (got {value!r})")
            object.__setattr__(self, name, pair)
        for name in ("gust_frequency", "gust_spread", "start_offset", "mass_error", "mass_spread"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) or not math.isfinite(value):
                raise _bad(name, f"must be a finite number (got {value!r})")
            object.__setattr__(self, name, float(value))
        if self.wind_speed > MAX_WIND:
            raise _bad("wind", f"speed must be at most {MAX_WIND:g} m/s (got {self.wind_speed:g})")
        if max(abs(a) for a in self.gust) > MAX_GUST:
            raise _bad("gust", f"amplitudes must be within [-{MAX_GUST:g}, {MAX_GUST:g}] m/s (got {self.gust})")
        lo, hi = GUST_FREQUENCY_RANGE
        if not lo <= self.gust_frequency <= hi:
            raise _bad("gust_frequency", f"must be in [{lo:g}, {hi:g}] Hz (got {self.gust_frequency:g})")
        _check_range("gust_spread", self.gust_spread, 0.0, 1.0)
        _check_range("start_offset", self.start_offset, 0.0, MAX_START_OFFSET)
        _check_range("mass_error", self.mass_error, -MAX_MASS_ERROR, MAX_MASS_ERROR)
        _check_range("mass_spread", self.mass_spread, 0.0, MAX_MASS_SPREAD)

    @property
    def wind_speed(self) -> float:
        """Speed of the constant wind, m/s."""
        return float(math.hypot(*self.wind))

    @property
    def is_calm(self) -> bool:
        """No wind and no gust."""
        return self.wind == (0.0, 0.0) and self.gust == (0.0, 0.0)

    @classmethod
    def draw(cls, rng: np.random.Generator, severity: float = 1.0) -> "Disturbance":
        """A random disturbance for Monte Carlo runs.

        Severity s in [0, 1] scales :data:`DRAW_AT_SEVERITY_1`: wind speed uniform in
        [0, 6 s] m/s from a uniform direction, a gust of amplitude uniform in [0, 2 s] m/s
        along a uniform direction at a frequency log-uniform in [0.05, 1] Hz and phase
        spread s, start
        offsets of std 0.2 s m, a systematic mass error uniform in [-0.2 s, 0.2 s] and a
        per-MAV spread of 0.1 s. Severity 0 is calm air and perfect hardware.

        >>> d = Disturbance.draw(np.random.default_rng(0), 0.5)
        >>> d.wind_speed <= 3.0 and abs(d.mass_error) <= 0.1
        True
        """
        if not 0.0 <= severity <= 1.0:
            raise SwarmpathError(f"severity must be in [0, 1] (got {severity:g})")
        return cls._draw(rng, {k: v * severity for k, v in DRAW_AT_SEVERITY_1.items()})

    @classmethod
    def draw_level(cls, rng: np.random.Generator, level: str) -> "Disturbance":
        """A random disturbance of a named level (:data:`LEVELS`): calm, light, moderate, strong.

        >>> d = Disturbance.draw_level(np.random.default_rng(0), "light")
        >>> d.wind_speed <= 1.5 and d.start_offset == 0.03
        True
        >>> Disturbance.draw_level(np.random.default_rng(0), "calm") == Disturbance()
        True
        """
        if level not in LEVELS:
            raise SwarmpathError(f"level must be one of {', '.join(LEVELS)} (got {level!r})")
        top = LEVELS[level]
        return cls() if top is None else cls._draw(rng, top)

    @classmethod
    def _draw(cls, rng: np.random.Generator, top: Mapping[str, float]) -> "Disturbance":
        """Each field uniform within the bounds ``top`` (keys of :data:`DRAW_AT_SEVERITY_1`)."""
        heading, gust_heading = rng.uniform(0.0, 2 * np.pi, 2)
        speed = rng.uniform(0.0, top["wind"])
        amplitude = rng.uniform(0.0, top["gust"])
        frequency = float(np.exp(rng.uniform(np.log(0.05), np.log(1.0))))
        return cls(
            wind=(speed * np.cos(heading), speed * np.sin(heading)),
            gust=(amplitude * np.cos(gust_heading), amplitude * np.sin(gust_heading)),
            gust_frequency=frequency,
            gust_spread=top["gust_spread"],
            start_offset=top["start_offset"],
            mass_error=rng.uniform(-1.0, 1.0) * top["mass_error"],
            mass_spread=top["mass_spread"],
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able values (lists for the pairs)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Disturbance":
        """Inverse of :meth:`to_dict`; unknown keys are rejected by name."""
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise SwarmpathError(f"disturbance.{key} is not a known key; known keys: {', '.join(sorted(known))}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})

    # ------------------------------------------------------------ per-MAV realisation

    def start_offsets(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Each MAV's start error (n, 2), m, drawn from ``rng`` (zeros when start_offset = 0)."""
        if self.start_offset == 0.0:
            return np.zeros((n, 2))
        return rng.normal(0.0, self.start_offset, (n, 2))

    def mass_factors(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """True mass over nominal mass for each MAV, (n,), drawn from ``rng``."""
        spread = rng.uniform(-self.mass_spread, self.mass_spread, n) if self.mass_spread else np.zeros(n)
        return 1.0 + self.mass_error + spread

    def gust_phases(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """Each MAV's gust phase (n,), s (RotorPy's ``SinusoidWind`` phase), drawn from ``rng``."""
        if self.gust_spread == 0.0:
            return np.zeros(n)
        return rng.uniform(0.0, self.gust_spread, n) / self.gust_frequency

    def wind_at(self, t: np.ndarray, phase: float = 0.0) -> np.ndarray:
        """Wind velocity (..., 3), m/s, at times t s for a gust phase (s), without RotorPy."""
        t = np.asarray(t, dtype=float)
        out = np.zeros(t.shape + (3,))
        s = np.sin(2 * np.pi * self.gust_frequency * (t + phase))
        out[..., :2] = np.asarray(self.wind) + np.asarray(self.gust) * s[..., None]
        return out


def _bad(name: str, problem: str) -> SwarmpathError:
    return SwarmpathError(f"disturbance.{name} {problem}")


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if not lo <= value <= hi:
        raise _bad(name, f"must be in [{lo:g}, {hi:g}] (got {value:g})")
