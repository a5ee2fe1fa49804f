"""Replays of plans and flights: an MCAP file for Foxglove and ROS 2 tools
(:mod:`swarmpath.replay.mcap`, needs ``foxglove-sdk``) and a self-contained HTML page
(:mod:`swarmpath.replay.html`); both draw :func:`swarmpath.replay.frames.make_replay`."""
