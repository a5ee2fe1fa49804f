"""The timing profiles' names (:mod:`swarmpath.timing.parametrise` says what each does),
importable without SciPy (the command line's choices are built from them at every start)."""

import enum


class Profile(str, enum.Enum):
    CONSTANT = "constant"
    STOP = "stop"
    SMOOTH = "smooth"
    BLEND = "blend"
    SNAP = "snap"


PROFILES = tuple(p.value for p in Profile)
