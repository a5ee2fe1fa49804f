"""Batch experiments: SQLite store, runners (local or Dask), reports."""
