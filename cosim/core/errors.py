"""Errors the CLI reports as one line, without a traceback."""


class TailsitterError(Exception):
    """Base of every error meant for the user: the message says what and where."""


class SystemDescriptionError(TailsitterError):
    """A system description (components, connections, parameters) is wrong."""


class FmuError(TailsitterError):
    """An FMU refused a call (bad parameter, failed initialization or step)."""
