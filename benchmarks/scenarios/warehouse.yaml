# A 40 x 25 m warehouse: a dock on the left, two blocks of six rows of double-deep racks
# (2.4 m), aisles 1.6 m wide where the team needs 2 * (min_separation + mav_radius) = 1.3 m,
# a cross aisle between the blocks, a wider lane along the top wall and an open strip along
# the far wall. One goal area lies in an aisle of the far block, one at the bottom of the open
# strip. Made by swarmpath.scenario.generate.warehouse_scenario(default_rng(5), team=...,
# goals=2, aisle=1.6, shelf_depth=2.4, block=15.0), the second goal area moved by hand.
format: swarmpath.scenario/1
name: warehouse
world:
  bounds: [0, 0, 40, 25]
  obstacles:
  - [[3.2, 0], [3.2, 2.4], [18.582, 2.4], [18.582, 0]]
  - [[3.2, 4], [3.2, 6.4], [18.582, 6.4], [18.582, 4]]
  - [[3.2, 8], [3.2, 10.4], [18.582, 10.4], [18.582, 8]]
  - [[3.2, 12], [3.2, 14.4], [18.582, 14.4], [18.582, 12]]
  - [[3.2, 16], [3.2, 18.4], [18.582, 18.4], [18.582, 16]]
  - [[3.2, 20], [3.2, 22.4], [18.582, 22.4], [18.582, 20]]
  - [[20.23, 0], [20.23, 2.4], [35.612, 2.4], [35.612, 0]]
  - [[20.23, 4], [20.23, 6.4], [35.612, 6.4], [35.612, 4]]
  - [[20.23, 8], [20.23, 10.4], [35.612, 10.4], [35.612, 8]]
  - [[20.23, 12], [20.23, 14.4], [35.612, 14.4], [35.612, 12]]
  - [[20.23, 16], [20.23, 18.4], [35.612, 18.4], [35.612, 16]]
  - [[20.23, 20], [20.23, 22.4], [35.612, 22.4], [35.612, 20]]
  goal_areas:
  - [[36.5, 1.5], [39.5, 1.5], [39.5, 3.7], [36.5, 3.7]]
  - [[28.132, 10.4], [28.132, 12], [34.432, 12], [34.432, 10.4]]
team:
  start: [[0.688, 19.979], [1.416, 19.985], [2.194, 19.964], [0.66, 20.778], [1.453, 20.732], [2.196, 20.777]]
  mav_radius: 0.15
constraints: {min_separation: 0.5, max_range: 4.0, localization: connected, min_neighbors: 1, line_of_sight: true}
camera:
  footprint: [1.0, 1.0]
motion: {max_speed: 2.0, max_acceleration: 1.0, altitude: 2.0}
