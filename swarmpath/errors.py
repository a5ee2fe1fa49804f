"""The one exception type users see: a one-line message naming file and key."""


class SwarmpathError(Exception):
    """Bad input (scenario, plan, arguments) or an outcome the user must act on.

    The message is a single line such as
    ``forest.yaml: constraints.max_range must be > min_separation (got 0.4 <= 0.5)``;
    the command line prints it without a traceback.
    """
