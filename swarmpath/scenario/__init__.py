"""Scenario model and files."""
