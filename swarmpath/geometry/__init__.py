"""Exact geometry: closed forms, the feasibility checker, shortest paths."""
