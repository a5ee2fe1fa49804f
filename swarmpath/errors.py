"""The one exception type users see: a one-line message naming file and key."""

from __future__ import annotations


class SwarmpathError(Exception):
    """Bad input (scenario, plan, arguments) or an outcome the user must act on.

    The message is a single line such as
    ``forest.yaml: constraints.max_range must be > min_separation (got 0.4 <= 0.5)``;
    the command line prints it without a traceback. ``key`` names the API argument (or a
    tuple of the arguments) the message is about (``routes``, ``profile``, ...), so the
    command line can name its flags instead; stage code names keys, never flags.
    """

    def __init__(self, message: str, *, key: str | tuple[str, ...] | None = None):
        super().__init__(message)
        self.key = key

    @property
    def keys(self) -> tuple[str, ...]:
        """The API arguments the message names, in order (none, one or several)."""
        return () if self.key is None else (self.key,) if isinstance(self.key, str) else tuple(self.key)
