"""Success rates from flights: the Wilson interval, and a sequential rule that confirms one.

A plan's flights are Bernoulli trials of its success rate p. :func:`wilson` is the score
interval of a batch (Wilson 1927). :class:`Confirmation` is the rule that ``robust`` flies
a round by, judging each flight as it lands (in draw order), and its error rates:

- **confirmed** at the first n whose successes put the Wilson lower bound at level z at or
  above the target: n >= ``boundary[f]`` with f failures so far;
- **out of reach** as soon as the failures f leave no n <= max_flights at which the bound
  could reach the target (f >= ``len(boundary)``).

Looking after every flight is a sequential test, and a bound checked at every n confirms
more often than a fixed batch would: at z = 1.96 (the 95 % interval, 2.5 % beyond each
end) a plan whose success rate is exactly the target is confirmed with probability 3.5 %
for 0.99 within 600 flights (2.2 % for 381 flights at once), 8.3 % for 0.97, 9.4 % for 0.9
within 200. So z is raised to the least value (never below 1.96) at which the probability
of confirming a plan of success rate ``target`` is at most ``alpha`` (default 5 %: 95 %
confidence that the rate is at least the target), computed exactly (:func:`operating`: the
rule's boundary on the lattice of flights and failures, a dynamic programme over every
path); a lower success rate is confirmed less often still (the rule confirms on
successes). At 0.99 within 600 flights 1.96 keeps it (3.5 %): 381 flights without a
failure, or 563 with one; at 0.97, z = 2.13 (147 flights without a failure, 209 with one).
The descriptive 95 % Wilson interval of a round's flights is reported beside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: z of the two-sided 95 % interval
Z95 = 1.959963984540054


def wilson(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate (scipy's ``binomtest``); (0, 1) when n = 0.

    >>> [round(x, 4) for x in wilson(190, 200)]
    [0.9104, 0.9726]
    """
    if n == 0:
        return (0.0, 1.0)
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return (float(ci.low), float(ci.high))


def reaches(successes, n, target: float, z: float) -> np.ndarray:
    """Whether the Wilson lower bound at z of ``successes`` in ``n`` (arrays, n >= 1) is at
    least ``target``: the score test at p = target rejects from above (the interval is that
    test inverted), ``s/n >= target`` and ``(s - n target)^2 >= z^2 n target (1 - target)``.

    >>> bool(reaches(381, 381, 0.99, Z95)), bool(reaches(380, 380, 0.99, Z95))
    (True, False)
    """
    s, n = np.asarray(successes, dtype=float), np.asarray(n, dtype=float)
    excess = s - n * target
    return (excess >= 0) & (excess * excess >= z * z * n * target * (1.0 - target))


def boundary(target: float, max_flights: int, z: float) -> np.ndarray:
    """``boundary[f]``: the least n <= max_flights at which f failures still let the Wilson
    lower bound at z reach ``target`` (the bound rises with n at fixed failures), for
    f = 0, 1, ... while one exists.

    >>> boundary(0.99, 600, Z95).tolist(), boundary(0.97, 200, Z95).tolist()
    ([381, 563], [125, 185])
    """
    n = np.arange(1, max_flights + 1)
    out = []
    while True:
        f = len(out)
        ok = np.flatnonzero(reaches(n - f, n, target, z) & (n > f))
        if ok.size == 0:
            return np.array(out, dtype=int)
        out.append(int(n[ok[0]]))


def operating(bounds: Sequence[int], p: float, max_flights: int, calibration: int = 0) -> tuple[float, float, float]:
    """The rule's operating characteristic at success rate p, exactly: (P(confirmed),
    P(out of reach), expected flights). A dynamic programme over (flights, failures):
    every path of outcomes stops at the first n where the rule decides; out of reach stops
    at ``calibration`` flights at the earliest (the deviations' sample of ``robust``).

    >>> [round(x, 4) for x in operating([381, 563], 0.99, 600)][:2]
    [0.0352, 0.9648]
    """
    F = len(bounds)
    mass = np.zeros(F + 1)  # probability of standing at n flights with f failures (f = F: out of reach), undecided
    mass[0] = 1.0
    confirm = reach_out = flights = 0.0
    stop_at = np.full(F, -1)
    stop_at[:] = bounds
    for n in range(1, max_flights + 1):
        new = np.zeros(F + 1)
        new[:F] += mass[:F] * p
        new[1:] += mass[:F] * (1.0 - p)
        new[F] += mass[F]
        mass = new
        hit = stop_at == n
        confirm += mass[:F][hit].sum()
        flights += n * mass[:F][hit].sum()
        mass[:F][hit] = 0.0
        if n >= calibration:
            reach_out += mass[F]
            flights += n * mass[F]
            mass[F] = 0.0
    return float(confirm), float(reach_out), float(flights)


@dataclass(frozen=True)
class Confirmation:
    """The sequential rule for one target (module docstring): z, its boundary, and ``error``,
    the exact probability that it confirms a plan whose success rate is the target."""

    target: float
    max_flights: int
    alpha: float
    z: float
    boundary: tuple[int, ...]
    error: float

    @classmethod
    def design(cls, target: float, max_flights: int, alpha: float = 0.05) -> "Confirmation":
        """The least z >= 1.96 (to 1e-6) whose rule confirms a plan of success rate ``target``
        with probability at most ``alpha``; the error falls as z grows (the boundary moves out)."""
        def error(z: float) -> float:
            return operating(boundary(target, max_flights, z), target, max_flights)[0]

        lo, hi = Z95, Z95
        if error(lo) > alpha:
            while error(hi) > alpha:
                lo, hi = hi, hi + 1.0
            while hi - lo > 1e-6:
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if error(mid) <= alpha else (mid, hi)
        bounds = boundary(target, max_flights, hi)
        return cls(target, max_flights, alpha, hi, tuple(int(b) for b in bounds), error(hi))

    @property
    def confidence(self) -> float:
        """The two-sided level whose Wilson bound the rule checks (0.95 or more)."""
        return math.erf(self.z / math.sqrt(2.0))

    def decide(self, outcomes: Sequence[bool], calibration: int = 0) -> tuple[str, int]:
        """The rule on a round's flights in draw order: ('confirmed', n) or ('grow', n) at the
        first n where it decides (out of reach: 'grow', not before ``calibration`` flights),
        or ('fly', N), N the least number of flights at which it may decide."""
        failures = 0
        for n, ok in enumerate(outcomes, start=1):
            failures += not ok
            if failures < len(self.boundary) and n >= self.boundary[failures]:
                return "confirmed", n
            if failures >= len(self.boundary) and n >= calibration:
                return "grow", n
        n = len(outcomes)
        if failures < len(self.boundary):
            return "fly", max(self.boundary[failures], n + 1)
        return "fly", max(calibration, n + 1)
