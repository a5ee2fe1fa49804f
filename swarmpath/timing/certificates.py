"""The one door from timing and missions to the checker's certificates of polynomial pieces.

Pieces (durations (J,) s, coefficients (J, d + 1, n, 2) ascending in local time) are
certified at every instant against rules 1 to 4 by :mod:`swarmpath.geometry.curves`;
code that builds new pieces (a moving start's brake, a mission's re-plans) asks here,
so that where the certificates live can change in one place.
"""

from __future__ import annotations

from swarmpath.geometry.curves import piece_violations as _violations
from swarmpath.geometry.curves import pieces_certified as _certified


def pieces_certified(durations, coefs, checker):
    """(J,) bool: each piece certified at every instant by ``checker``."""
    return _certified(durations, coefs, checker)


def piece_violations(durations, coefs, checker) -> list:
    """The records of every piece that is not certified (empty: all certified)."""
    return _violations(durations, coefs, checker)
