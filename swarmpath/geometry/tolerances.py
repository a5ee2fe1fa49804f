"""Numerical tolerances shared by every feasibility rule (docs/formats.md)."""

#: Slack on every distance rule, in metres: a value within SLACK of its limit is allowed.
SLACK = 1e-6

#: Two configurations closer than this (per coordinate, m) are the same configuration.
SAME_POINT = 1e-6
