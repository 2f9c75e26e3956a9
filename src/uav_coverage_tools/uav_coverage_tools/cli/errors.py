"""The one error type a subcommand raises for bad input: ``main`` prints its message on one
line (``uav-coverage <command>: error: ...``) and exits with status 2, without a traceback."""


class CliError(Exception):
    """Bad input the user can fix (a missing file, a bad scenario, a bad flag value)."""
