"""The project's exceptions: every user mistake is one of these, with a one-line message."""

import sys


class BeexpError(ValueError):
    """Bad input to beexp: the message names the bad value and what is allowed."""


class MapError(BeexpError):
    """A map file or ground-truth grid that cannot be used."""


def report(message, program: str = "beexp") -> int:
    """Print ``<program>: error: <message>`` as one line on stderr; returns exit status 2."""
    print(f"{program}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2
