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

#: One line per profile, for help texts (docs/formats.md has the table).
PROFILE_HELP = {
    "constant": "the thesis's constant speed, stopping dead at each waypoint",
    "stop": "time-optimal rest to rest along each segment",
    "smooth": "minimum-jerk rest to rest, continuous acceleration",
    "blend": "through the waypoints without stopping, every corner certified",
    "snap": "blend smoothed to continuous snap, corners included, certified: the one to fly",
}
assert set(PROFILE_HELP) == set(PROFILES)


def profiles_help(default: str | None = None) -> str:
    """The help text of a ``--profile`` option: every profile and what it does (argparse's %% escaped)."""
    text = "; ".join(f"{p} ({PROFILE_HELP[p]})" for p in PROFILES)
    return text + (f"; default {default}" if default else "")
