"""``python -m cosim.cli``: the ``tailsitter`` command."""

from . import entry

entry()
