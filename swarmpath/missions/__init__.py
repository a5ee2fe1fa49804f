"""Missions that adapt: a plan flown in the simulator, re-planned in flight when events happen.

- :mod:`.events`: the events file (FORMATS.md, swarmpath.events/1), loaded and validated;
- :mod:`.world`: what is in force over time (MAVs flying, obstacles, goals, wind);
- :mod:`.reference`: the plans spliced into the reference the controllers track;
- :mod:`.replan`: keep, brake, reuse, detour, plan afresh, join a split team again;
- :mod:`.loop`: the mission loop (:class:`~.loop.MissionRun`, :func:`~.loop.fly_missions`);
- :mod:`.verdict`: the mission judged (:class:`~.verdict.MissionResult`);
- :mod:`.files`: ``mission.json``, the plans, the flight, the figures;
- :mod:`.campaign`: many missions, random events, statistics (``benchmarks/bench_mission.py``).

The API's :func:`swarmpath.mission` flies one (``swarmpath mission``).
"""
