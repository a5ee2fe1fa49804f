"""Missions that adapt: a plan flown in the simulator, re-planned in flight when events happen.

- :mod:`.events`: the events file (FORMATS.md, swarmpath.events/1), loaded and validated.
"""
