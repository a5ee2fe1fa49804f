"""Time parametrisation: synchronized speed profiles and trajectory objects."""
